# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
housing:
  mass: 13.2318
  com: [0.0000, 0.0000, 75.0000]
  inertia: [36642, 36642, 23664.7, 0, 0, 0]
spindle:
  mass: 2.25823
  com: [0.0000, 0.0000, 240.0000]
  inertia: [24532.5, 24532.5, 287.202, 0, 0, 0]
top_plate:
  mass: 1.22517
  com: [0.0000, 0.0000, 430.0000]
  inertia: [801.664, 801.664, 1521.65, 0, 0, 0]
