# Mass properties as the CAD's mass tool reports them (kg, mm, kg*mm^2),
# COM in the CAD origin, inertia about the COM in CAD axes.
floor:
  mass: 216
  com: [0.0000, 0.0000, -10.0000]
  inertia: [7.20072e+07, 7.20072e+07, 1.44e+08, 0, 0, 0]
cart:
  mass: 162
  com: [0.0000, 0.0000, 125.0000]
  inertia: [3.00375e+06, 5.70375e+06, 7.02e+06, 0, 0, 0]
mast:
  mass: 9.48139
  com: [100.0000, 0.0000, 875.0000]
  inertia: [1.23668e+06, 1.23668e+06, 4239.3, 0, 0, 1.03282e-12]
head:
  mass: 3.456
  com: [150.0000, 0.0000, 1540.0000]
  inertia: [4723.2, 9216, 10252.8, 0, 0, 0]
