"""Mass properties of rigidly joined parts."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cad2sim.ground.transforms import Array


def combine(
    masses: Sequence[float], coms: Sequence[Array], inertias: Sequence[Array]
) -> tuple[float, Array, Array]:
    """Total mass, COM and inertia about it of parts given with their inertias about their own
    COMs (same axes), by the parallel-axis theorem."""
    total = float(sum(masses))
    com = sum(m * np.asarray(c) for m, c in zip(masses, coms, strict=True)) / total
    inertia = np.zeros((3, 3))
    for m, c, I in zip(masses, coms, inertias, strict=True):
        d = np.asarray(c) - com
        inertia += I + m * (d @ d * np.eye(3) - np.outer(d, d))
    return total, np.asarray(com), inertia
