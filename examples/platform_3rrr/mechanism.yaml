# 3-RRR planar parallel platform: base pivots on a 300 mm circle, legs 200 + 200 mm, platform
# pivots on an 80 mm circle. Three closed loops through the platform; the three base joints drive.
name: platform_3rrr
units: {length: mm, angle: deg, mass: kg}
links: {1: base, 2: proximal1, 3: proximal2, 4: proximal3, 5: distal1, 6: distal2, 7: distal3,
        8: platform}
joints:
  1-2: {type: revolute, limits: [-30, 30]}
  1-3: {type: revolute, limits: [-30, 30]}
  1-4: {type: revolute, limits: [-30, 30]}
  2-5: {type: revolute}
  3-6: {type: revolute}
  4-7: {type: revolute}
  5-8: {type: revolute}
  6-8: {type: revolute}
  7-8: {type: revolute}
tree: [1-2, 1-3, 1-4, 2-5, 3-6, 4-7, 5-8]   # 6-8 and 7-8 are cut joints
substructures:
  - name: platform
    joints: [1-2, 1-3, 1-4, 2-5, 3-6, 4-7, 5-8, 6-8, 7-8]
    inputs: [q_1_2, q_1_3, q_1_4]
    solver: auto
