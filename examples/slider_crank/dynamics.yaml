# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
block:
  mass: 7.536
  com: [0.0000, 0.0000, -60.0000]
  inertia: [26124.8, 10048, 34163.2, 0, 0, 0]
crank:
  mass: 0.275663
  com: [-20.0000, 12.5000, 21.6506]
  inertia: [72.8364, 62.3307, 41.3192, 0, 0, -18.1965]
rod:
  mass: 0.282279
  com: [0.0000, 12.5000, 132.4290]
  inertia: [766.64, 752.024, 23.5905, 0, 0, 104.211]
piston:
  mass: 0.892009
  com: [0.0000, 0.0000, 231.5567]
  inertia: [658.459, 658.459, 781.713, 0, 0, 0]
