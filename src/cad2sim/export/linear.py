"""Passive loop variables that are exact linear functions of an input (parallelograms).

Formats without loop constraints (URDF) or with mimic equations (OpenRAVE) can express those
exactly.  Found by sampling the solution over the input's range: a passive variable counts as
linear when a line through the zero configuration reproduces it to 1e-12 everywhere.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism


SAMPLES = 64
EXACT = 1e-12


def linear_followers(mech: Mechanism) -> dict[str, tuple[str, float]]:
    """Passive variable -> (its input, factor), for every one that is exactly ``factor · input``."""
    out: dict[str, tuple[str, float]] = {}
    for sub in mech.model.substructures:
        if len(sub.inputs) != 1:
            continue
        column = mech.coordinates.index(sub.inputs[0])
        lower, upper = mech.limits[column]
        lower = lower if np.isfinite(lower) else -np.pi / 2
        upper = upper if np.isfinite(upper) else np.pi / 2
        u = np.linspace(lower, upper, SAMPLES)
        q = np.zeros((SAMPLES, mech.dof))
        q[:, column] = u
        full = mech.solve(q, on_failure="nan")
        if not np.isfinite(full).all():
            continue
        nonzero = np.abs(u) > 1e-9
        for name in sub.passive:
            x = full[:, mech.variables.index(name)]
            factor = float(np.median(x[nonzero] / u[nonzero]))
            if np.abs(x - factor * u).max() < EXACT:
                out[name] = (
                    sub.inputs[0],
                    round(factor) if abs(factor - round(factor)) < EXACT else factor,
                )
    return out
