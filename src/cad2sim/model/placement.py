"""How well a joint's two frames agree at the zero configuration: the quantity every placement
check, table and report speaks of."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cad2sim.ground.transforms import Array, angle_between, invert
from cad2sim.model.naming import JointKey


@dataclass(frozen=True)
class PairDeviation:
    """How well a joint's two frames agree at the zero configuration (SI)."""

    joint: JointKey
    distance: float  # m between the origins
    axis_angle: float  # rad between the z axes
    offset: float  # rad: the constant rotation D_ij about z


def pair_deviation(joint: JointKey, T_world_a: Array, T_world_b: Array) -> PairDeviation:
    """Deviation of frame b (``F_i_j_j``) from frame a (``F_i_j_i``)."""
    D = invert(T_world_a) @ T_world_b
    return PairDeviation(
        joint=joint,
        distance=float((D[:3, 3] ** 2).sum() ** 0.5),
        axis_angle=float(angle_between(T_world_a[:3, 2], T_world_b[:3, 2])),
        offset=float(np.arctan2(D[1, 0], D[0, 0])),
    )
