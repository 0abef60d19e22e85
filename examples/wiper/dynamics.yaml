# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
body:
  mass: 14.13
  com: [225.0000, 15.0000, -20.0000]
  inertia: [26964.7, 424371, 450394, 0, 0, 0]
motor_crank:
  mass: 0.0323631
  com: [30.0000, 0.0000, 0.0000]
  inertia: [1.02899, 10.2234, 10.2234, 0, 0, 0]
link:
  mass: 0.130464
  com: [273.4148, -26.0596, 10.0000]
  inertia: [31.849, 1981.88, 2011.4, 241.719, 0, 0]
arm:
  mass: 0.270178
  com: [450.0000, 280.0000, 25.0000]
  inertia: [5653.26, 28.8383, 5633.02, 0, 0, -337.466]
