"""Batched SE(3) helpers against scipy's rotations and plain linear algebra."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from cad2sim.ground import transforms as tf


def test_quaternions_round_trip(rng):
    rotations = Rotation.random(50, random_state=rng)
    xyzw = rotations.as_quat()
    wxyz = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    R = tf.quat_to_matrix(wxyz)
    np.testing.assert_allclose(R, rotations.as_matrix(), atol=1e-14)
    for n in range(50):
        q = tf.matrix_to_quat(R[n])
        expected = wxyz[n] if wxyz[n, 0] >= 0 else -wxyz[n]
        np.testing.assert_allclose(q, expected, atol=1e-12)


def test_invert(rng):
    T = tf.from_rt(Rotation.random(30, random_state=rng).as_matrix(), rng.normal(size=(30, 3)))
    np.testing.assert_allclose(tf.invert(T), np.linalg.inv(T), atol=1e-12)


def test_nearest_rotation_repairs_rounding(rng):
    R = Rotation.random(random_state=rng).as_matrix()
    rounded = np.round(R, 6)
    repaired = tf.nearest_rotation(rounded)
    np.testing.assert_allclose(repaired.T @ repaired, np.eye(3), atol=1e-14)
    assert np.abs(repaired - R).max() < 2e-6


def test_angles_are_accurate_near_zero():
    small = 1e-9
    R = Rotation.from_rotvec([0, small, 0]).as_matrix()
    assert abs(tf.rotation_angle(R) - small) < 1e-18
    assert abs(tf.angle_between([0, 0, 1], [small, 0, 1]) - small) < 1e-18
