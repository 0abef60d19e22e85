# A pinion (pitch radius 20 mm) meshes with a 50 mm gear and with a rack below it: the gear
# and the rack follow the pinion, so the mechanism has one coordinate.
name: gear_rack
units: {length: mm, angle: deg, mass: kg}
links:
  1: housing
  2: pinion
  3: gear
  4: rack
joints:
  1-2: {type: revolute, limits: [-180, 180], velocity: 360, effort: 5}
  1-3: {type: revolute}
  1-4: {type: prismatic}
couplings:
  - {follower: q_1_3, leader: q_1_2, radii: [20, 50]}   # meshing gears: -20/50
  - {follower: q_1_4, leader: q_1_2, pitch: 125.66370614359172}   # rack: 2 pi 20 mm a turn
