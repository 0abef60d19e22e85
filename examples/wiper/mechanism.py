"""Windscreen wiper drive: motor crank 60 mm, link 430 mm, wiper arm pivot 90 mm from the link.

The spec brings its own loop solver (the paper's plugin mechanism): WiperSolver is a closed form
written by the designer; cad2sim checks every answer it gives against the loop closure.
"""

import numpy as np

import cad2sim


class WiperSolver:
    """The rocker angle from the crank angle by intersecting two circles (the designer's own)."""

    name = "wiper_closed_form"

    def __init__(self, loop):
        anchor = {
            key: loop.frames[f"F_{key[0]}_{key[1]}_{key[1]}"][:2, 3]
            for key in [(1, 2), (2, 3), (3, 4), (1, 4)]
        }
        self.A, self.B0, self.C0, self.D = (anchor[k] for k in [(1, 2), (2, 3), (3, 4), (1, 4)])
        self.link = np.linalg.norm(self.C0 - self.B0)
        self.arm = np.linalg.norm(self.C0 - self.D)
        self.passive = loop.passive  # q_1_4, q_2_3, q_3_4

    def solve(self, inputs):
        crank = inputs[:, 0]
        c, s = np.cos(crank), np.sin(crank)
        r = self.B0 - self.A
        B = self.A + np.column_stack([c * r[0] - s * r[1], s * r[0] + c * r[1]])
        d_vec = self.D - B
        d = np.linalg.norm(d_vec, axis=1)
        along = (self.link**2 - self.arm**2 + d**2) / (2 * d)
        height = np.sqrt(self.link**2 - along**2)
        unit = d_vec / d[:, None]
        C = B + along[:, None] * unit - height[:, None] * np.column_stack([-unit[:, 1], unit[:, 0]])
        angle = lambda v: np.arctan2(v[..., 1], v[..., 0])  # noqa: E731
        rocker = angle(C - self.D) - angle(self.C0 - self.D)
        coupler = angle(C - B) - angle(self.C0 - self.B0)
        values = {"q_1_4": rocker, "q_2_3": coupler - crank, "q_3_4": rocker - coupler}
        return np.column_stack([values[name] for name in self.passive])


class Wiper(cad2sim.MechanismSpec):
    name = "wiper"
    units = {"length": "mm", "angle": "deg", "mass": "kg"}
    links = {1: "body", 2: "motor_crank", 3: "link", 4: "arm"}
    joints = {
        (1, 2): {"type": "revolute", "velocity": 270},
        (2, 3): {"type": "revolute"},
        (3, 4): {"type": "revolute"},
        (1, 4): {"type": "revolute"},
    }
    tree = [(1, 2), (2, 3), (1, 4)]
    substructures = [
        {
            "name": "drive",
            "joints": [(1, 2), (2, 3), (3, 4), (1, 4)],
            "inputs": ["q_1_2"],
            "solver": WiperSolver,
        },
    ]
