"""Robot descriptions (URDF, MJCF, SDFormat) read into one neutral record
(:mod:`cad2sim.io.robots.record`): a tree of links and joints at the file's reference pose, SI,
with what the file holds that a model folder cannot.  ``cad2sim.imports.robot`` plans every
record into a model folder by one rule."""
