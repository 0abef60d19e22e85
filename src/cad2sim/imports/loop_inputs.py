"""The inputs a draft proposes for each closed loop: as many as the loop's mobility.

A FreeCAD assembly does not say which joints are driven.  Each substructure gets the inputs
its closure equations at the saved pose need (:mod:`cad2sim.kinematics.loops.mobility`):
in the order the joint type table ranks them (pins first, nearest the ground: a crank turns
fully; then slides, then cylinders); what is left
(a rod between two balls spins about itself) becomes idle, one ball angle held at zero.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from cad2sim.ground.transforms import Array
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.mobility import Choice, choose_inputs
from cad2sim.model.joints import JOINT_TYPES
from cad2sim.validation import build_model


def propose_inputs(
    spec: Mapping[str, Any],
    frames: Mapping[str, Array],
    prefer: Mapping[str, Sequence[str]] | None = None,
) -> dict[str, Choice]:
    """Substructure name -> its proposed inputs and idle variables, for a draft's spec (its
    substructures with any inputs) and frames (spec units); ``prefer`` names variables to take
    first where they fit (the joints a robot file actuates), so the rest are completed, not
    replaced."""
    model = build_model(spec, frames, resolve_loops=False)
    out = {}
    for sub in model.substructures:
        closure = LoopClosure(model, sub, check=False)
        cut = set(sub.cut_joints)
        tree = [model.joint[k] for k in sub.joints if k not in cut]
        ranked = sorted(
            (j for j in tree if JOINT_TYPES[j.type].input_rank is not None),
            key=lambda j: (JOINT_TYPES[j.type].input_rank, j.key),
        )
        first = list((prefer or {}).get(sub.name, ()))
        candidates = first + [v.name for j in ranked for v in j.variables if v.name not in first]
        spare = [v.name for j in model.joints if j.key in sub.joints for v in j.variables]
        spare = [v for v in spare if v not in candidates]
        spare.sort(key=lambda v: v not in {w.name for j in tree for w in j.variables})
        out[sub.name] = choose_inputs(closure, candidates, spare, model.tolerances.angle)
    return out
