"""Batched rigid transforms on ``(..., 4, 4)`` float64 arrays.

Names follow the direction convention ``T_a_b``: the pose of frame b expressed in frame a, so
``T_a_c = T_a_b @ T_b_c``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]


def identity(batch: tuple[int, ...] = ()) -> Array:
    """Identity transforms of shape ``batch + (4, 4)``."""
    out = np.zeros((*batch, 4, 4))
    out[..., [0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    return out


def from_rt(R: ArrayLike, t: ArrayLike) -> Array:
    """Homogeneous transform(s) from rotation(s) ``(..., 3, 3)`` and translation(s) ``(..., 3)``."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    out = identity(np.broadcast_shapes(R.shape[:-2], t.shape[:-1]))
    out[..., :3, :3] = R
    out[..., :3, 3] = t
    return out


def invert(T: ArrayLike) -> Array:
    """Inverse of rigid transform(s), using R^T rather than a general matrix inverse."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    return from_rt(Rt, -np.einsum("...ij,...j->...i", Rt, T[..., :3, 3]))


def quat_to_matrix(q: ArrayLike) -> Array:
    """Rotation matrices from quaternions ``(..., 4)`` ordered (w, x, y, z); normalises first."""
    q = np.asarray(q, dtype=float)
    scale = np.abs(q).max(axis=-1, keepdims=True)  # scaled first: (1e300, 0, 0, 0) is fine
    q = q / np.where(scale > 0, scale, 1.0)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def matrix_to_quat(R: ArrayLike) -> Array:
    """The unit quaternion (w, x, y, z) of one rotation matrix (3, 3), signed so that its first
    component that is not round-off (w, else x, ...) is positive: q and -q are one rotation,
    and at w = 0 an eigenvector's sign would otherwise depend on the LAPACK build."""
    R = np.asarray(R, dtype=float)
    # The eigenvector of the symmetric 4x4 K matrix (Bar-Itzhack) is robust near every angle.
    K = np.array(
        [
            [R[0, 0] + R[1, 1] + R[2, 2], R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]],
            [R[2, 1] - R[1, 2], R[0, 0] - R[1, 1] - R[2, 2], R[0, 1] + R[1, 0], R[0, 2] + R[2, 0]],
            [R[0, 2] - R[2, 0], R[0, 1] + R[1, 0], R[1, 1] - R[0, 0] - R[2, 2], R[1, 2] + R[2, 1]],
            [R[1, 0] - R[0, 1], R[0, 2] + R[2, 0], R[1, 2] + R[2, 1], R[2, 2] - R[0, 0] - R[1, 1]],
        ]
    )
    q = np.linalg.eigh(K)[1][:, -1]
    leading = q[np.flatnonzero(np.abs(q) > 1e-12)[0]]
    return q if leading > 0 else -q


def nearest_rotation(M: ArrayLike) -> Array:
    """The rotation matrices closest to ``M`` (..., 3, 3) in the Frobenius norm (polar
    decomposition via SVD, the last singular direction flipped where that gives det = 1)."""
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=float))
    flip = np.where(np.linalg.det(U @ Vt) < 0, -1.0, 1.0)
    U = U.copy()
    U[..., :, 2] *= flip[..., None]
    return U @ Vt


def rotation_angle(R: ArrayLike) -> Array:
    """Angle (rad) of rotation(s) ``(..., 3, 3)``, accurate for small angles too."""
    R = np.asarray(R, dtype=float)
    skew = np.stack(
        [R[..., 2, 1] - R[..., 1, 2], R[..., 0, 2] - R[..., 2, 0], R[..., 1, 0] - R[..., 0, 1]], -1
    )
    trace = R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2]
    return np.arctan2(np.linalg.norm(skew, axis=-1) / 2.0, (trace - 1.0) / 2.0)


def angle_between(u: ArrayLike, v: ArrayLike) -> Array:
    """Angle (rad) between vectors ``(..., 3)``, accurate for nearly parallel ones."""
    u = np.asarray(u, dtype=float)
    v = np.asarray(v, dtype=float)
    return np.arctan2(np.linalg.norm(np.cross(u, v), axis=-1), np.sum(u * v, axis=-1))


def rpy(R: Array) -> tuple[float, float, float]:
    """Roll, pitch, yaw (fixed x-y-z axes, as URDF/SDF use: R = Rz(yaw) Ry(pitch) Rx(roll)).

    Exact to round-off at every pitch, ±90° included: near the singularity roll and yaw are each
    ill-determined (read from entries of size cos(pitch)), so yaw is read first and roll is taken
    from what remains, Rx(roll) = Ry(pitch)ᵀ Rz(yaw)ᵀ R, which absorbs any error in yaw.
    """
    pitch = float(np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0])))
    yaw = float(np.arctan2(R[1, 0], R[0, 0]))
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    Rz_Ry = np.array([[cy * cp, -sy, cy * sp], [sy * cp, cy, sy * sp], [-sp, 0.0, cp]])
    Rx = Rz_Ry.T @ R
    return float(np.arctan2(Rx[2, 1], Rx[1, 1])), pitch, yaw


def z_onto(axis: ArrayLike) -> Array:
    """The least rotation (3x3) taking z onto ``axis`` (180° about x for -z): turns a frame so
    that its z is ``axis``, given in the frame's own axes."""
    z = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    c = float(z[2])
    if c > 1 - 1e-12:
        return np.eye(3)
    if c < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    v = np.cross([0.0, 0.0, 1.0], z)
    skew = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + skew + skew @ skew / (1 + c)


def from_rpy(roll: float, pitch: float, yaw: float) -> Array:
    """The 4x4 rotation Rz(yaw) Ry(pitch) Rx(roll) (rad; the inverse of :func:`rpy`)."""
    return axis_rotation("z", yaw) @ axis_rotation("y", pitch) @ axis_rotation("x", roll)


def axis_rotation(axis: str, angle: float) -> Array:
    """The 4x4 rotation by ``angle`` (rad) about coordinate axis ``axis`` (``"x"``, ``"y"``
    or ``"z"``)."""
    a, b = {"x": (1, 2), "y": (2, 0), "z": (0, 1)}[axis]
    T = np.eye(4)
    c, s = np.cos(angle), np.sin(angle)
    T[a, a], T[a, b], T[b, a], T[b, b] = c, -s, s, c
    return T
