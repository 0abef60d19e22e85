# Screw jack: Tr32x6 spindle (lead 6 mm per turn), 60 mm of travel, swivel top plate.
name: screw_jack
units: {length: mm, angle: deg, mass: kg}
links:
  1: housing
  2: spindle
  3: top_plate
joints:
  1-2: {type: screw, lead: 6, limits: [0, 3600], velocity: 1800, effort: 25}
  2-3: {type: revolute}
