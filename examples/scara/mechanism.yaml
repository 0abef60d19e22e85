# SCARA, 325 mm + 225 mm arms, 200 mm quill stroke (positive = down), tool roll.
name: scara
units: {length: mm, angle: deg, mass: kg}
links:
  1: base
  2: arm1
  3: arm2
  4: quill
  5: tool
joints:
  1-2: {type: revolute, limits: [-132, 132], velocity: 420, effort: 80}
  2-3: {type: revolute, limits: [-150, 150], velocity: 720, effort: 40}
  3-4: {type: prismatic, limits: [0, 200], velocity: 1100, effort: 200}
  4-5: {type: revolute, limits: [-360, 360], velocity: 2000, effort: 5}
tree: [1-2, 2-3, 3-4, 4-5]
end_effectors: [F_5_tool]
