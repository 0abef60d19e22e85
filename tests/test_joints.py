"""Joint motions J(q) against method.md's table written with plain matrices."""

from __future__ import annotations

import numpy as np
import pytest

from cad2sim.model.joints import JOINT_TYPES, apply_motions, motion_matrix


def Rz(a):
    return np.array(
        [[np.cos(a), -np.sin(a), 0, 0], [np.sin(a), np.cos(a), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]
    )


def Ry(a):
    return np.array(
        [[np.cos(a), 0, np.sin(a), 0], [0, 1, 0, 0], [-np.sin(a), 0, np.cos(a), 0], [0, 0, 0, 1]]
    )


def Rx(a):
    return np.array(
        [[1, 0, 0, 0], [0, np.cos(a), -np.sin(a), 0], [0, np.sin(a), np.cos(a), 0], [0, 0, 0, 1]]
    )


def T(x=0.0, y=0.0, z=0.0):
    out = np.eye(4)
    out[:3, 3] = x, y, z
    return out


LEAD = 0.012
TABLE = {
    "fixed": lambda q: np.eye(4),
    "revolute": lambda q: Rz(q[0]),
    "prismatic": lambda q: T(z=q[0]),
    "screw": lambda q: Rz(q[0]) @ T(z=LEAD * q[0] / (2 * np.pi)),
    "cylindrical": lambda q: Rz(q[0]) @ T(z=q[1]),
    "spherical": lambda q: Rz(q[0]) @ Ry(q[1]) @ Rx(q[2]),
    "planar": lambda q: T(x=q[0]) @ T(y=q[1]) @ Rz(q[2]),
}


@pytest.mark.parametrize("name", sorted(JOINT_TYPES))
def test_motion_matches_method_table(name, rng):
    kind = JOINT_TYPES[name]
    motions = kind.motions({"lead": LEAD})
    q = rng.uniform(-3, 3, (20, kind.dof))
    J = motion_matrix(motions, q)
    for n in range(len(q)):
        np.testing.assert_allclose(J[n], TABLE[name](q[n]), atol=1e-14)
    B = rng.normal(size=(20, 4, 4))
    configuration_last = np.ascontiguousarray(B.transpose(1, 2, 0))
    moved = apply_motions(configuration_last, motions, q).transpose(2, 0, 1)
    np.testing.assert_allclose(moved, B @ J, atol=1e-12)


@pytest.mark.parametrize("name", sorted(JOINT_TYPES))
def test_each_types_twists_at_zero_are_its_motions_derivative(name, rng):
    """The twists a joint allows at its zero pose (what joints between the same parts are
    intersected with), against a central difference of T·J(q) in world coordinates."""
    from cad2sim.ground.transforms import from_rt, z_onto
    from cad2sim.model.joints import zero_twists

    kind = JOINT_TYPES[name]
    parameters = {p: 0.7 for p in kind.parameters}
    frame = from_rt(z_onto(rng.normal(size=3)), rng.normal(size=3))
    got = zero_twists(name, frame, parameters)
    assert got.shape == (6, kind.dof)
    h = 1e-6
    for k in range(kind.dof):
        step = np.zeros((1, kind.dof))
        step[0, k] = h
        motions = kind.motions(parameters)
        plus = frame @ motion_matrix(motions, step)[0]
        minus = frame @ motion_matrix(motions, -step)[0]
        V = (plus - minus) / (2 * h) @ np.linalg.inv(frame)  # the spatial twist, world axes
        omega = np.array([V[2, 1], V[0, 2], V[1, 0]])
        np.testing.assert_allclose(got[:, k], np.concatenate([omega, V[:3, 3]]), atol=1e-8)
