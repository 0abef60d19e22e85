"""The serial arms against Denavit-Hartenberg models computed separately (and pinocchio)."""

from __future__ import annotations

import numpy as np
import pytest

import cad2sim
from conftest import EXAMPLES, assert_poses_close

DEG = np.pi / 180


def rot(axis: int, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    R = np.eye(4)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


def tr(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = x, y, z
    return T


# arm_6r as its datasheet gives it: classic DH (theta at the CAD pose, d, a, alpha), m and rad,
# mounted on the pedestal at (1.2, -0.35, 0.6) m turned 30 deg, with an angled gripper.
DH_6R = [
    (0, 0.400, 0.025, -90),
    (-90, 0, 0.455, 0),
    (0, 0, 0.035, -90),
    (0, 0.420, 0, 90),
    (0, 0, 0, -90),
    (0, 0.080, 0, 0),
]
BASE_6R = tr(1.2, -0.35, 0.6) @ rot(2, 30 * DEG)
TOOL_6R = tr(0, 0.040, 0.160) @ rot(0, -20 * DEG) @ rot(2, 45 * DEG)


def fk_6r(q: np.ndarray) -> np.ndarray:
    T = BASE_6R
    for (theta0, d, a, alpha), qi in zip(DH_6R, q, strict=True):
        T = T @ rot(2, theta0 * DEG + qi) @ tr(0, 0, d) @ tr(a, 0, 0) @ rot(0, alpha * DEG)
    return T @ TOOL_6R


# arm_7dof: modified DH (alpha, a, theta at the CAD pose, d), flange 107 mm, tcp 103.4 mm further.
MDH_7 = [
    (0, 0, 0, 0.333),
    (-90, 0, 0, 0),
    (90, 0, 0, 0.316),
    (90, 0.0825, -90, 0),
    (-90, -0.0825, 0, 0.384),
    (90, 0, 90, 0),
    (90, 0.088, 45, 0),
]
TCP_7 = tr(0, 0, 0.107) @ rot(2, -45 * DEG) @ tr(0, 0, 0.1034)


def fk_7(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for (alpha, a, theta0, d), qi in zip(MDH_7, q, strict=True):
        T = T @ rot(0, alpha * DEG) @ tr(a, 0, 0) @ rot(2, theta0 * DEG + qi) @ tr(0, 0, d)
    return T @ TCP_7


def sample(mech: cad2sim.Mechanism, rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform(mech.limits[:, 0], mech.limits[:, 1], size=(n, mech.dof))


def test_arm_6r_tool_matches_classic_dh(rng):
    mech = cad2sim.load(EXAMPLES / "arm_6r")
    q = sample(mech, rng, 300)
    tool = mech.fk(q, frames=["F_7_tool"])["F_7_tool"]
    # the CAD export is rounded to 1e-9 mm and 1e-9 in rotation entries
    assert_poses_close(tool, np.array([fk_6r(qi) for qi in q]), position=1e-8, rotation=1e-8)


def test_arm_7dof_tcp_matches_modified_dh(rng):
    mech = cad2sim.load(EXAMPLES / "arm_7dof")
    q = sample(mech, rng, 300)
    tcp = mech.fk(q, frames=["F_8_tcp"])["F_8_tcp"]
    assert_poses_close(tcp, np.array([fk_7(qi) for qi in q]), position=1e-9, rotation=1e-9)


def test_arm_7dof_matches_pinocchio(rng):
    pin = pytest.importorskip("pinocchio")
    model = pin.Model()
    parent = 0
    for n, (alpha, a, theta0, d) in enumerate(MDH_7):
        placement = rot(0, alpha * DEG) @ tr(a, 0, 0) @ rot(2, theta0 * DEG) @ tr(0, 0, d)
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(placement), f"j{n + 1}")
    model.addFrame(pin.Frame("tcp", parent, 0, pin.SE3(TCP_7), pin.FrameType.OP_FRAME))
    data = model.createData()
    tcp_id = model.getFrameId("tcp")
    mech = cad2sim.load(EXAMPLES / "arm_7dof")
    q = sample(mech, rng, 100)
    ours = mech.fk(q, frames=["F_8_tcp"])["F_8_tcp"]
    for qi, T in zip(q, ours, strict=True):
        pin.framesForwardKinematics(model, data, qi)
        assert_poses_close(T, data.oMf[tcp_id].homogeneous, position=1e-9, rotation=1e-9)
