# Crank-rocker four-bar (Grashof: 100 + 400 <= 350 + 300), in the vertical x-z plane.
name: fourbar
units: {length: mm, angle: deg, mass: kg}
links: {1: ground, 2: crank, 3: coupler, 4: rocker}
joints:
  1-2: {type: revolute, velocity: 360, effort: 20}   # the crank turns fully
  2-3: {type: revolute}
  3-4: {type: revolute}
  1-4: {type: revolute}
tree: [1-2, 2-3, 1-4]      # 3-4 is the cut joint
substructures:
  - name: linkage
    joints: [1-2, 2-3, 3-4, 1-4]
    inputs: [q_1_2]
    solver: auto           # or: fourbar (the closed form)
