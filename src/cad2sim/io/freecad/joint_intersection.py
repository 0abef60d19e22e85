"""The motion two joints between the same two parts leave together, as one joint.

CAD users often hold a part by two joints (a PCB on two parallel pins, a door on two hinges on
one axis): each alone allows more than both.  At the saved pose every joint allows a subspace
of relative twists (ω, v), v being the velocity of the point at the origin (mm); both together
allow the intersection, which is again a joint when it is nothing (fixed), one rotation (a
revolute about the axis it turns about), one translation (prismatic) or a rotation with the
translation along its axis (cylindrical).
"""

from __future__ import annotations

import numpy as np

from cad2sim.ground.transforms import Array, from_rt, z_onto
from cad2sim.model.joints import zero_twists

TOLERANCE = 1e-6  # relative: of the twist basis' singular values, and of pitches in mm/rad


def twists(kind: str, T: Array) -> Array:
    """The twists (6, k) a joint of ``kind`` with its frame ``T`` (z along its axis, mm)
    allows at the saved pose (the joint type table's own motions)."""
    return zero_twists(kind, T)


def common(kind_a: str, T_a: Array, kind_b: str, T_b: Array) -> tuple[str, Array] | None:
    """The one joint (its kind and frame, mm) that allows what both joints allow, or None
    when that is no joint cad2sim has (a screw motion, two rotations)."""
    A, B = twists(kind_a, T_a), twists(kind_b, T_b)
    if A.shape[1] == 0 or B.shape[1] == 0:
        return "fixed", T_a
    scale = max(float(np.linalg.norm(T_a[:3, 3])), float(np.linalg.norm(T_b[:3, 3])), 1.0)
    weights = np.array([scale] * 3 + [1.0] * 3)  # rotations weigh as much as lengths
    M = np.hstack([A, -B]) * weights[:, None]
    _, s, Vt = np.linalg.svd(M)
    rank = int((s > TOLERANCE * s[0]).sum()) if s.size else 0
    null = Vt[rank:].T  # (kA + kB, k): A x = B y
    W = A @ null[: A.shape[1]]  # the common twists
    if W.shape[1] == 0:
        return "fixed", T_a
    if W.shape[1] == 1:
        w, v = W[:3, 0], W[3:, 0]
        if np.linalg.norm(w) < TOLERANCE * np.linalg.norm(v):
            return "prismatic", _frame(v, T_a[:3, 3])
        pitch = float(w @ v) / float(w @ w)
        if abs(pitch) > TOLERANCE * scale:
            return None  # a screw motion
        return "revolute", _frame(w, _on_axis(w, v, T_a[:3, 3]))
    if W.shape[1] == 2:
        slides = W @ _null(W[:3])  # the common twists without rotation
        if slides.shape[1] == 1:
            d = slides[3:, 0]
            rotating = W[:, np.argmax(np.linalg.norm(W[:3], axis=0))]
            w, v = rotating[:3], rotating[3:]
            if np.linalg.norm(np.cross(w, d)) < TOLERANCE * np.linalg.norm(w) * np.linalg.norm(d):
                v = v - (v @ d) / (d @ d) * d  # the part of the velocity that is no slide
                return "cylindrical", _frame(w, _on_axis(w, v, T_a[:3, 3]))
    return None


def _frame(axis: Array, origin: Array) -> Array:
    return from_rt(z_onto(axis / np.linalg.norm(axis)), origin)


def _on_axis(w: Array, v: Array, near: Array) -> Array:
    """The point of the rotation axis of twist (w, v) nearest ``near``."""
    a = w / np.linalg.norm(w)
    point = np.cross(w, v) / float(w @ w)  # the axis' point nearest the origin
    return point + a * float((near - point) @ a)


def _null(M: Array) -> Array:
    _, s, Vt = np.linalg.svd(M)
    rank = int((s > TOLERANCE * max(s[0], 1e-300)).sum()) if s.size else 0
    return Vt[rank:].T
