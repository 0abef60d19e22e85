# Palletizing arm (4 axes, 2.9 m reach class). The upper arm is a parallelogram (upper bar 3-4-5,
# parallel rod 3-6-5): whatever the upper arm does, the wrist plate keeps the lower arm's attitude.
name: palletizer
units: {length: mm, angle: deg, mass: kg}
links: {1: base, 2: turret, 3: lower_arm, 4: upper_arm, 5: wrist, 6: rod, 7: flange}
joints:
  1-2: {type: revolute, limits: [-180, 180], velocity: 105, effort: 9000}
  2-3: {type: revolute, limits: [-40, 40], velocity: 107, effort: 9000}
  3-4: {type: revolute, limits: [-45, 45], velocity: 114, effort: 7000}
  3-6: {type: revolute}
  4-5: {type: revolute}
  5-6: {type: revolute}
  5-7: {type: revolute, limits: [-350, 350], velocity: 292, effort: 1200}
tree: [1-2, 2-3, 3-4, 3-6, 4-5, 5-7]
substructures:
  - name: upper_arm
    joints: [3-4, 4-5, 5-6, 3-6]
    inputs: [q_3_4]
    solver: parallelogram
end_effectors: [F_7_tool]
