# 6R industrial arm (6 kg class) on a 600 mm pedestal, rotated 30 deg in the cell.
name: arm_6r
units: {length: mm, angle: deg, mass: kg}
links: {1: pedestal, 2: turret, 3: lower_arm, 4: elbow, 5: forearm, 6: wrist, 7: flange}
joints:
  1-2: {type: revolute, limits: [-170, 170], velocity: 360, effort: 300}
  2-3: {type: revolute, limits: [-190, 45], velocity: 300, effort: 300}
  3-4: {type: revolute, limits: [-120, 156], velocity: 360, effort: 150}
  4-5: {type: revolute, limits: [-185, 185], velocity: 380, effort: 40}
  5-6: {type: revolute, limits: [-120, 120], velocity: 300, effort: 40}
  6-7: {type: revolute, limits: [-350, 350], velocity: 600, effort: 20}
tolerances: {position: 0.001, angle: 0.001}
end_effectors: [F_7_tool]
