"""Two joints between the same two parts, as the one joint they leave: against what each pair
of joint geometries allows, worked out by hand."""

from __future__ import annotations

import numpy as np
import pytest

from cad2sim.ground.transforms import from_rt, z_onto
from cad2sim.io.freecad.joint_intersection import common


def frame(axis, origin) -> np.ndarray:
    axis = np.asarray(axis, float)
    return from_rt(z_onto(axis / np.linalg.norm(axis)), np.asarray(origin, float))


Z = (0, 0, 1)


@pytest.mark.parametrize(
    ("a", "b", "kind", "axis", "point"),
    [
        # a door on two hinges of one axis turns about it
        (("revolute", Z, (5, 5, 0)), ("revolute", Z, (5, 5, 80)), "revolute", Z, (5, 5)),
        # two parallel pins on different axes lock the part
        (("revolute", Z, (0, 0, 0)), ("revolute", Z, (40, 0, 0)), "fixed", None, None),
        # a board on two parallel cylindrical pins can only slide along them
        (("cylindrical", Z, (0, 0, 0)), ("cylindrical", Z, (40, 10, 0)), "prismatic", Z, None),
        # two cylinders on one axis are one cylinder
        (("cylindrical", Z, (3, 4, 0)), ("cylindrical", Z, (3, 4, 50)), "cylindrical", Z, (3, 4)),
        # a pin inside a cylinder of the same axis: the pin
        (("cylindrical", Z, (3, 4, 0)), ("revolute", Z, (3, 4, 9)), "revolute", Z, (3, 4)),
        # a slide inside a cylinder of the same axis: the slide
        (("cylindrical", Z, (3, 4, 0)), ("prismatic", Z, (0, 0, 0)), "prismatic", Z, None),
        # a pin and a slide along its axis share no motion
        (("revolute", Z, (0, 0, 0)), ("prismatic", Z, (0, 0, 0)), "fixed", None, None),
        # a ball and a pin through its centre: the pin; a rod between two balls spins about
        # the line through their centres
        (("spherical", Z, (1, 2, 3)), ("revolute", (1, 1, 0), (1, 2, 3)), "revolute", (1, 1, 0),
         (1, 2, 3)),
        (("spherical", Z, (0, 0, 0)), ("spherical", Z, (30, 40, 0)), "revolute", (3, 4, 0),
         (0, 0)),
    ],
)  # fmt: skip
def test_two_joints_leave_the_motion_both_allow(a, b, kind, axis, point):
    found = common(a[0], frame(a[1], a[2]), b[0], frame(b[1], b[2]))
    assert found is not None and found[0] == kind
    T = found[1]
    if axis is not None:
        direction = np.asarray(axis, float) / np.linalg.norm(axis)
        assert abs(T[:3, 2] @ direction) == pytest.approx(1.0, abs=1e-12)
    if point is not None:  # the joint's origin lies on the axis through this point
        offset = T[:3, 3] - np.pad(np.asarray(point, float), (0, 3 - len(point)))
        assert np.linalg.norm(np.cross(offset, T[:3, 2])) == pytest.approx(0.0, abs=1e-9)


def test_joints_that_share_no_motion_leave_a_fixed_joint():
    # a ball allows no translation, a slide no rotation; two pins on crossing axes; a ball and
    # a pin whose axis misses its centre
    assert common("spherical", frame(Z, (0, 0, 0)), "prismatic", frame(Z, (0, 0, 0)))[0] == "fixed"
    assert common("revolute", frame(Z, (0, 0, 0)), "revolute", frame((1, 0, 0), (0, 0, 0)))[0] == (
        "fixed"
    )
    assert common("spherical", frame(Z, (0, 0, 0)), "revolute", frame(Z, (10, 0, 0)))[0] == "fixed"
