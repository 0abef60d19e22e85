"""Camera dolly: a cart rolling on the floor, a telescoping mast, a ball head."""

import cad2sim


class CameraRig(cad2sim.MechanismSpec):
    name = "camera_rig"
    units = {"length": "mm", "angle": "deg", "mass": "kg"}
    links = {1: "floor", 2: "cart", 3: "mast", 4: "head"}
    joints = {
        # cart on the floor: x, y in mm, heading in deg
        (1, 2): {"type": "planar", "limits": [(-3000, 3000), (-3000, 3000), None]},
        # mast: turns freely, telescopes 0..600 mm
        (2, 3): {"type": "cylindrical", "limits": [None, (0, 600)]},
        # ball head: pan, tilt, roll
        (3, 4): {"type": "spherical", "limits": [(-180, 180), (-60, 60), (-30, 30)]},
    }
