# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
proximal1:
  mass: 0.242724
  com: [83.5165, 245.0000, 0.0000]
  inertia: [259.484, 575.641, 817.761, 367.655, 0, 0]
distal1:
  mass: 0.168558
  com: [83.5165, 135.0000, 20.0000]
  inertia: [177.07, 397.351, 566.047, -256.162, 0, 0]
proximal2:
  mass: 0.242724
  com: [-253.9345, -50.1726, 0.0000]
  inertia: [815, 20.1251, 817.761, -46.9275, 0, 0]
distal2:
  mass: 0.168558
  com: [-158.6717, 4.8274, 20.0000]
  inertia: [120.438, 453.983, 566.047, 223.465, 0, 0]
proximal3:
  mass: 0.242724
  com: [170.4180, -194.8274, 0.0000]
  inertia: [178.203, 656.921, 817.761, -320.727, 0, 0]
distal3:
  mass: 0.168558
  com: [75.1552, -139.8274, 20.0000]
  inertia: [564.123, 10.2976, 566.047, 32.6965, 0, 0]
base:
  mass: 76.93
  com: [0.0000, 0.0000, -20.0000]
  inertia: [3.14387e+06, 3.14387e+06, 6.28262e+06, 0, 0, 0]
platform:
  mass: 0.760618
  com: [0.0000, 0.0000, 25.0000]
  inertia: [1711.49, 1711.49, 3410.31, 0, 0, 0]
