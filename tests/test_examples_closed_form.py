"""FK of the shipped examples against closed forms written out by hand."""

from __future__ import annotations

import numpy as np
import pytest

import cad2sim
from conftest import EXAMPLES

DEG = np.pi / 180


def random_q(mech: cad2sim.Mechanism, rng: np.random.Generator, n: int) -> np.ndarray:
    lower, upper = mech.limits.T
    lower = np.where(np.isfinite(lower), lower, -np.pi)
    upper = np.where(np.isfinite(upper), upper, np.pi)
    return rng.uniform(lower, upper, size=(n, mech.dof))


def test_planar_2r_matches_method_md_worked_check(rng):
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    q = random_q(mech, rng, 500)
    t1, t2 = q.T
    a, b = 0.300, 0.250
    tcp = mech.fk(q, frames=["F_3_tcp"])["F_3_tcp"]
    expected = np.stack(
        [
            a * np.cos(t1) + b * np.cos(t1 + t2),
            a * np.sin(t1) + b * np.sin(t1 + t2),
            np.full_like(t1, 0.080),
        ],
        -1,
    )
    np.testing.assert_allclose(tcp[:, :3, 3], expected, atol=1e-9)
    # the tool's x axis points along the forearm
    np.testing.assert_allclose(
        tcp[:, :2, 0], np.stack([np.cos(t1 + t2), np.sin(t1 + t2)], -1), atol=1e-6
    )


def test_scara_tool_pose(rng):
    mech = cad2sim.load(EXAMPLES / "scara")
    q = random_q(mech, rng, 500)
    t1, t2, d, t4 = q.T
    tool = mech.fk(q, frames=["F_5_tool"])["F_5_tool"]
    x = 0.325 * np.cos(t1) + 0.225 * np.cos(t1 + t2)
    y = 0.325 * np.sin(t1) + 0.225 * np.sin(t1 + t2)
    z = 0.150 - d  # quill strokes down from the 150 mm tool height
    np.testing.assert_allclose(tool[:, :3, 3], np.stack([x, y, z], -1), atol=2e-9)
    # tool z points down; its x axis turns with the arm and against the (downward) roll axis
    np.testing.assert_allclose(tool[:, :3, 2], np.tile([0, 0, -1], (len(q), 1)), atol=2e-6)
    yaw = t1 + t2 - t4
    np.testing.assert_allclose(tool[:, :2, 0], np.stack([np.cos(yaw), np.sin(yaw)], -1), atol=2e-6)


def test_screw_jack_lifts_one_lead_per_turn(rng):
    mech = cad2sim.load(EXAMPLES / "screw_jack")
    q = np.column_stack([rng.uniform(0, 20 * np.pi, 200), rng.uniform(-np.pi, np.pi, 200)])
    top = mech.fk(q, frames=["F_3_top"])["F_3_top"]
    np.testing.assert_allclose(top[:, 2, 3], 0.440 + 0.006 * q[:, 0] / (2 * np.pi), atol=1e-12)
    np.testing.assert_allclose(top[:, :2, 3], 0, atol=1e-12)
    turn = q[:, 0] + q[:, 1]
    np.testing.assert_allclose(top[:, :2, 0], np.stack([np.cos(turn), np.sin(turn)], -1), atol=1e-9)


def test_camera_rig_planar_cylindrical_spherical(rng):
    mech = cad2sim.load(EXAMPLES / "camera_rig")  # the mechanism.py example
    assert mech.coordinates == [
        "q_1_2_1",
        "q_1_2_2",
        "q_1_2_3",
        "q_2_3_1",
        "q_2_3_2",
        "q_3_4_1",
        "q_3_4_2",
        "q_3_4_3",
    ]
    q = random_q(mech, rng, 300)
    x, y, heading, mast_turn, lift, pan, tilt, roll = q.T
    camera = mech.fk(q, frames=["F_4_camera"])["F_4_camera"]

    def rz(a):
        c, s = np.cos(a), np.sin(a)
        return np.stack(
            [
                np.stack([c, -s, 0 * a], -1),
                np.stack([s, c, 0 * a], -1),
                np.stack([0 * a, 0 * a, 1 + 0 * a], -1),
            ],
            -2,
        )

    def ry(a):
        c, s = np.cos(a), np.sin(a)
        return np.stack(
            [
                np.stack([c, 0 * a, s], -1),
                np.stack([0 * a, 1 + 0 * a, 0 * a], -1),
                np.stack([-s, 0 * a, c], -1),
            ],
            -2,
        )

    def rx(a):
        c, s = np.cos(a), np.sin(a)
        return np.stack(
            [
                np.stack([1 + 0 * a, 0 * a, 0 * a], -1),
                np.stack([0 * a, c, -s], -1),
                np.stack([0 * a, s, c], -1),
            ],
            -2,
        )

    # The cart frame turns by heading; the mast frame is the cart's turned by 45 deg, then by
    # mast_turn; the head frame (no offset) carries the ball head's z-y-x rotation.
    R_cart = rz(heading)
    mast_base = np.stack([x, y, 0 * x], -1) + R_cart @ np.array([0.1, 0, 0.25])
    R_mast = R_cart @ rz(np.full_like(x, 45 * DEG)) @ rz(mast_turn)
    head_origin = mast_base + R_mast @ np.array([0, 0, 1.25]) + R_mast[:, :, 2] * lift[:, None]
    R_head = R_mast @ rz(np.full_like(x, -45 * DEG)) @ rz(pan) @ ry(tilt) @ rx(roll)
    cam_in_head = np.array([0.08, 0, 0.06])  # camera at (180, 0, 1560) vs head at (100, 0, 1500)
    np.testing.assert_allclose(camera[:, :3, 3], head_origin + R_head @ cam_in_head, atol=1e-9)
    R_cam0 = np.column_stack([[0, -1, 0], [0, 0, -1], [1, 0, 0]])  # z forward (x), x to -y
    np.testing.assert_allclose(camera[:, :3, :3], R_head @ R_cam0, atol=2e-6)


@pytest.mark.parametrize(
    "name", ["planar_2r", "scara", "arm_6r", "arm_7dof", "screw_jack", "camera_rig"]
)
def test_zero_configuration_reproduces_cad(name):
    mech = cad2sim.load(EXAMPLES / name)
    poses = mech.fk(np.zeros(mech.dof))
    for frame in mech.model.frames:
        np.testing.assert_allclose(poses[frame.name], frame.pose, atol=1e-12)
