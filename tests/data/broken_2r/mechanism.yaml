# The planar 2R arm of examples/planar_2r with three mistakes, for README's "check" example:
# limits upside down, a frame on a link that does not exist, a joint's frames 0.84 mm apart.
name: broken_2r
units: {length: mm, angle: deg, mass: kg}
links:
  1: base
  2: upper
  3: fore
joints:
  1-2: {type: revolute, limits: [160, -160], velocity: 180, effort: 30}
  2-3: {type: revolute, limits: [-150, 150], velocity: 240, effort: 12}
