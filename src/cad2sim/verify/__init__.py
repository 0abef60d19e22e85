"""Prove an export: load the written file in the engine that will use it and compare its forward
kinematics with cad2sim's at random configurations (every link and every frame of interest)."""

from __future__ import annotations

import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.errors import Cad2SimError
from cad2sim.export import export
from cad2sim.export.structure import Structure, build_structure
from cad2sim.transforms import Array, rotation_angle
from cad2sim.verify.engines import ENGINES, EnginePoses

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism


class EngineMissingError(Cad2SimError):
    """The engine that reads a format is not installed."""


@dataclass(frozen=True)
class Check:
    """The result of one format: worst errors over all configurations, links and frames."""

    format: str
    engine: str
    configurations: int
    position: float  # m
    rotation: float  # rad
    closure: float | None  # m, worst gap of a cut joint's two frames in the engine; None: no loops
    passed: bool


def sample_configurations(mech: Mechanism, n: int, rng: np.random.Generator) -> Array:
    """``n`` assemblable configurations within the limits (±π where a coordinate has none),
    shrinking the box towards the CAD pose where most of it cannot be assembled."""
    lower = np.where(np.isfinite(mech.limits[:, 0]), mech.limits[:, 0], -np.pi)
    upper = np.where(np.isfinite(mech.limits[:, 1]), mech.limits[:, 1], np.pi)
    for scale in (1.0, 0.5, 0.25, 0.1, 0.03):
        q = rng.uniform(lower * scale, upper * scale, size=(4 * n, mech.dof))
        ok = np.isfinite(mech.solve(q, on_failure="nan")).all(axis=1)
        if ok.sum() >= n:
            return q[ok][:n]
    raise Cad2SimError(
        f"{mech.name}: fewer than {n} of the sampled configurations can be "
        f"assembled, even close to the CAD pose"
    )


def verify(
    mech: Mechanism, formats: list[str], n: int = 200, tolerance: float = 1e-9, seed: int = 0
) -> list[Check]:
    """Export to a temporary folder and check every format in its engine."""
    q = sample_configurations(mech, n, np.random.default_rng(seed))
    full = mech.solve(q)
    structure = build_structure(mech)
    checks = []
    with tempfile.TemporaryDirectory(prefix="cad2sim-verify-") as tmp:
        for fmt in formats:
            if fmt not in ENGINES:
                raise Cad2SimError(f"no engine to verify {fmt}; verifiable: {', '.join(ENGINES)}")
            engine = ENGINES[fmt]
            if not engine.available():
                raise EngineMissingError(
                    f"verifying {fmt} needs {engine.name}: pip install 'cad2sim[verify]'"
                )
            result = export(mech, fmt, Path(tmp) / fmt)
            poses = engine.poses(result.main[fmt], structure, full, mech.variables)
            checks.append(_compare(mech, structure, fmt, engine.name, q, poses, tolerance))
    return checks


def _compare(
    mech: Mechanism,
    structure: Structure,
    fmt: str,
    engine: str,
    q: Array,
    poses: EnginePoses,
    tolerance: float,
) -> Check:
    reference = mech.fk(q)
    position = rotation = 0.0
    expected: dict[str, Array] = {}
    for body in structure.bodies:
        if body.link is None:
            continue
        key = mech.model.parent.get(body.link)
        expected[body.name] = (
            reference[mech.model.joint[key].frame(body.link)]
            if key
            else np.broadcast_to(np.eye(4), (len(q), 4, 4))
        )
    for frame in structure.frames:
        expected[frame.name] = reference[frame.name]
    for name, T in expected.items():
        got = poses.poses[name]
        position = max(position, float(np.abs(got[:, :3, 3] - T[:, :3, 3]).max()))
        R = np.swapaxes(got[:, :3, :3], 1, 2) @ T[:, :3, :3]
        rotation = max(rotation, float(rotation_angle(R).max()))
    closure = None
    if structure.cuts:
        closure = 0.0
        for cut in structure.cuts:
            a = poses.poses[cut.body_a] @ cut.T_a_frame
            b = poses.poses[cut.body_b] @ cut.T_b_frame
            closure = max(closure, float(np.linalg.norm(a[:, :3, 3] - b[:, :3, 3], axis=1).max()))
    passed = (
        position <= tolerance
        and rotation <= tolerance
        and (closure is None or closure <= tolerance)
    )
    return Check(fmt, engine, len(q), position, rotation, closure, passed)
