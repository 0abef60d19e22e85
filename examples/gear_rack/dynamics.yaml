# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
housing:
  mass: 0.90432
  com: [35.0000, 0.0000, -12.0000]
  inertia: [1087.9, 1931.93, 3014.4, 0, 0, 0]
pinion:
  mass: 0.0980134
  com: [0.0000, 0.0000, 0.0000]
  inertia: [10.5553, 10.5553, 19.4771, 0, 0, 0]
gear:
  mass: 0.612584
  com: [70.0000, 0.0000, 0.0000]
  inertia: [385.517, 385.517, 760.825, 0, 0, 0]
rack:
  mass: 0.11304
  com: [0.0000, -26.0000, 0.0000]
  inertia: [2.29848, 136.59, 137.004, 0, 0, 0]
