# Single-cylinder engine: 50 mm crank throw, 180 mm connecting rod, vertical bore.
name: slider_crank
units: {length: mm, angle: deg, mass: kg}
links: {1: block, 2: crank, 3: rod, 4: piston}
joints:
  1-2: {type: revolute, velocity: 36000}
  2-3: {type: revolute}
  3-4: {type: revolute}
  1-4: {type: prismatic, limits: [-120, 20]}
tree: [1-2, 2-3, 1-4]
substructures:
  - {name: engine, joints: [1-2, 2-3, 3-4, 1-4], inputs: [q_1_2], solver: slider_crank}
