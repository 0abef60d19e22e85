# Planar 2R arm: upper arm 300 mm, forearm 250 mm, both axes vertical.
name: planar_2r
units: {length: mm, angle: deg, mass: kg}
links:
  1: base
  2: upper
  3: fore
joints:
  1-2: {type: revolute, limits: [-160, 160], velocity: 180, effort: 30}
  2-3: {type: revolute, limits: [-150, 150], velocity: 240, effort: 12}
