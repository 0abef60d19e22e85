# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
base:
  mass: 4.8384
  com: [0.0000, 0.0000, 35.0000]
  inertia: [12297.6, 12297.6, 20643.8, 0, 0, 0]
upper:
  mass: 1.58023
  com: [150.0000, 0.0000, 80.0000]
  inertia: [490.659, 12097.1, 12097.1, 0, 0, 0]
fore:
  mass: 0.68266
  com: [425.0000, 0.0000, 110.0000]
  inertia: [109.883, 3610.46, 3610.46, 0, 0, 0]
