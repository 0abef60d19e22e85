# 7-DoF collaborative arm (3 kg payload class), modified-DH proportions.
name: arm_7dof
units: {length: mm, angle: deg, mass: kg}
links: {1: base, 2: link1, 3: link2, 4: link3, 5: link4, 6: link5, 7: link6, 8: link7}
joints:
  1-2: {type: revolute, limits: [-166, 166], velocity: 150, effort: 87}
  2-3: {type: revolute, limits: [-101, 101], velocity: 150, effort: 87}
  3-4: {type: revolute, limits: [-166, 166], velocity: 150, effort: 87}
  4-5: {type: revolute, limits: [-86, 86], velocity: 150, effort: 87}
  5-6: {type: revolute, limits: [-166, 166], velocity: 180, effort: 12}
  6-7: {type: revolute, limits: [-91, 123], velocity: 180, effort: 12}
  7-8: {type: revolute, limits: [-166, 166], velocity: 180, effort: 12}
end_effectors: [F_8_tcp]
