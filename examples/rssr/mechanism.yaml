# Spatial RSSR linkage, a spatial crank-rocker: crank (40 mm, about z) -> rod (172 mm) with a
# ball joint at each end -> rocker (90 mm, about y, offset 40 mm). The rod could spin about its
# own axis without moving anything: that idle motion is the first ball joint's x rotation (its
# x axis lies along the rod), held at zero.
name: rssr
units: {length: mm, angle: deg, mass: kg}
links: {1: frame, 2: crank, 3: rod, 4: rocker}
joints:
  1-2: {type: revolute}
  2-3: {type: spherical}
  3-4: {type: spherical}
  1-4: {type: revolute}
tree: [1-2, 2-3, 1-4]
substructures:
  - name: rssr
    joints: [1-2, 2-3, 3-4, 1-4]
    inputs: [q_1_2]
    idle: [q_2_3_3]
    solver: auto
