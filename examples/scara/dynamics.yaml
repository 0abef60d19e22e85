# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
base:
  mass: 48.0266
  com: [0.0000, 0.0000, 200.0000]
  inertia: [698810, 698810, 116911, 0, -1.99636e-12, 0]
arm1:
  mass: 4.38251
  com: [162.5000, 0.0000, 405.0000]
  inertia: [3483.55, 40317, 40317, 0, 0, 0]
arm2:
  mass: 1.70665
  com: [437.5000, 0.0000, 435.0000]
  inertia: [763.074, 7581.47, 7581.47, 0, 0, 0]
quill:
  mass: 1.55253
  com: [550.0000, 0.0000, 420.0000]
  inertia: [25103, 25103, 111.066, 0, 0, 0]
tool:
  mass: 0.168558
  com: [550.0000, 0.0000, 175.0000]
  inertia: [51.8641, 51.8641, 33.4957, 0, 0, 0]
