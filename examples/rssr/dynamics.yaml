# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
frame:
  mass: 7.3476
  com: [90.0000, 20.0000, -15.0000]
  inertia: [9368.19, 41942.5, 50208.6, 0, 0, 0]
crank:
  mass: 0.0980134
  com: [17.3205, 10.0000, 0.0000]
  inertia: [7.52773, 12.8446, 15.5031, -4.60457, 0, 0]
rod:
  mass: 0.151509
  com: [84.8205, 30.0000, 68.9711]
  inertia: [247.112, 368.783, 134.445, -25.25, -174.152, -34.7058]
rocker:
  mass: 0.267944
  com: [146.2500, 40.0000, 118.4567]
  inertia: [311.944, 412.331, 111.169, 0, 173.876, 0]
