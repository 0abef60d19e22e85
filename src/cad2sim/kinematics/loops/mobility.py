"""Choosing a loop's inputs from its closure equations at the CAD pose.

A substructure with mobility m (its variables minus the rank of its closure Jacobian) needs m
inputs or idle variables, chosen so that the remaining, passive variables are determined: the
Jacobian's columns of the passive variables keep the full rank.  Drafts of CAD assemblies use
this to propose inputs (a rhombus linkage with 3 degrees of freedom gets 3, a delta robot its
3 motors and, as idle, one ball angle per rod for the rod's spin about itself).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cad2sim.ground.transforms import Array
from cad2sim.kinematics.loops.closure import LoopClosure


@dataclass(frozen=True)
class Choice:
    inputs: list[str]
    idle: list[str]
    mobility: int  # what the loop needs; len(inputs) + len(idle) is less when undecidable


def choose_inputs(
    closure: LoopClosure,
    candidates: Sequence[str],
    spare: Sequence[str],
    relative_tolerance: float,
) -> Choice:
    """Inputs from ``candidates`` (in order of preference) and then idle variables from
    ``spare``, as many as the loop's mobility, each taken only if the passive variables left
    stay determined (greedy on the zero-pose Jacobian's rank); fewer when the candidates run
    out."""
    J = closure.zero_pose_jacobian()
    rank, free = _rank_and_mobility(J, relative_tolerance)
    scale = float(np.linalg.svd(J, compute_uv=False)[0]) if J.size else 1.0
    variables = list(closure.variables)

    def determined(taken: list[str]) -> bool:
        kept = [k for k, name in enumerate(variables) if name not in taken]
        columns = J[:, kept]
        if not columns.size:
            return rank == 0
        s = np.linalg.svd(columns, compute_uv=False)
        return int((s > relative_tolerance * scale).sum()) == rank

    def margin(taken: list[str]) -> float:
        """How far the passive variables left are from losing their determination: the
        smallest singular value of their columns, relative."""
        kept = [k for k, name in enumerate(variables) if name not in taken]
        s = np.linalg.svd(J[:, kept], compute_uv=False) if kept else np.zeros(0)
        return float(s[rank - 1]) / scale if rank and len(s) >= rank else 0.0

    inputs: list[str] = []
    for name in candidates:  # inputs in the order of preference
        if len(inputs) == free:
            break
        if name in variables and name not in inputs and determined([*inputs, name]):
            inputs.append(name)
    idle: list[str] = []
    while len(inputs) + len(idle) < free:
        # an idle motion (a rod's spin) is held by the spare variable that leaves the rest
        # best determined, not the first that merely keeps the rank: holding the Euler angle
        # nearest the spin loses assemblies a little away from the CAD pose
        fits = [
            name
            for name in spare
            if name in variables
            and name not in inputs + idle
            and determined([*inputs, *idle, name])
        ]
        if not fits:
            break
        idle.append(max(fits, key=lambda name: margin([*inputs, *idle, name])))
    return Choice(inputs, idle, free)


def _rank_and_mobility(J: Array, relative_tolerance: float) -> tuple[int, int]:
    s = np.linalg.svd(J, compute_uv=False) if J.size else np.zeros(0)
    rank = int((s > relative_tolerance * s[0]).sum()) if s.size and s[0] > 0 else 0
    return rank, J.shape[1] - rank
