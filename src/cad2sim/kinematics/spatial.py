"""Spatial vector algebra, batched: motions (v, ω) and forces (f, n) in one set of axes at one
point, as the dynamics and the loops' second derivatives use them."""

from __future__ import annotations

import numpy as np

from cad2sim.ground.transforms import Array


def skew(x: Array) -> Array:
    """[x]× for x (..., 3)."""
    out = np.zeros((*x.shape, 3))
    out[..., 0, 1], out[..., 0, 2] = -x[..., 2], x[..., 1]
    out[..., 1, 0], out[..., 1, 2] = x[..., 2], -x[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -x[..., 1], x[..., 0]
    return out


def motion_cross(V: Array, S: Array) -> Array:
    """V ×ₘ S for spatial motions (v, ω) (..., 6): the rate of change of S carried by V."""
    v, w = V[..., :3], V[..., 3:]
    sv, sw = S[..., :3], S[..., 3:]
    return np.concatenate([np.cross(w, sv) + np.cross(v, sw), np.cross(w, sw)], axis=-1)


def force_cross(V: Array, F: Array) -> Array:
    """V ×_f F for a spatial motion (v, ω) and a force (f, n) at the origin (..., 6)."""
    v, w = V[..., :3], V[..., 3:]
    f, moment = F[..., :3], F[..., 3:]
    return np.concatenate([np.cross(w, f), np.cross(v, f) + np.cross(w, moment)], axis=-1)
