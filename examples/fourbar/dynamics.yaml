# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
ground:
  mass: 11.304
  com: [300.0000, 0.0000, 100.0000]
  inertia: [4898.4, 340627, 342511, 0, 0, 0]
crank:
  mass: 0.121362
  com: [125.0000, 0.0000, 243.3013]
  inertia: [81.2774, 105.476, 32.8805, 0, -41.9129, 0]
coupler:
  mass: 0.294977
  com: [291.5372, 0.0000, 389.5211]
  inertia: [1053.61, 3018.55, 1979.59, 0, -1428.8, 0]
rocker:
  mass: 0.364085
  com: [466.5372, 0.0000, 346.2198]
  inertia: [2608.42, 2743.66, 161.294, 0, 590.983, 0]
