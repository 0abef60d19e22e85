"""Prove an export: load the written file in the engine that will use it and compare its forward
kinematics with cad2sim's at random configurations (every link and every frame of interest)."""

from __future__ import annotations

import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from cad2sim.errors import Cad2SimError, InexpressibleError
from cad2sim.export import FORMATS, parse_formats, write_format
from cad2sim.export.plan import ExportPlan, build_plan
from cad2sim.export.structure import Structure
from cad2sim.model.graph import entering_frame
from cad2sim.staging import staged
from cad2sim.transforms import Array, rotation_angle
from cad2sim.verify.engines import ENGINES, EnginePoses

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism


Status = Literal["pass", "FAIL", "error", "skipped", "not expressible"]


@dataclass(frozen=True)
class Check:
    """The result of one format: worst errors over all configurations, links and frames, or why
    there are none.

    ``status``: ``pass``; ``FAIL`` (an error above the tolerance); ``error`` (the export or the
    engine failed, ``reason`` says how); ``skipped`` (the engine is not installed, ``reason``
    says how to install it); ``not expressible`` (the format cannot state part of the model,
    ``reason`` says what, so the comparison would be meaningless).
    """

    format: str
    engine: str
    status: Status
    configurations: int = 0
    position: float | None = None  # m
    rotation: float | None = None  # rad
    closure: float | None = None  # m, worst gap of a cut joint's two frames; None: no loops
    reason: str = ""

    @property
    def passed(self) -> bool:
        return self.status == "pass"

    @property
    def failed(self) -> bool:
        """A real mismatch or error (what makes ``cad2sim verify`` exit 1)."""
        return self.status in ("FAIL", "error")


def verify(
    mech: Mechanism,
    formats: str | Iterable[str] = "all",
    n: int = 200,
    tolerance: float = 1e-9,
    seed: int = 0,
) -> list[Check]:
    """Export to a temporary folder (one plan for every format) and check every format in its
    engine, one :class:`Check` per format whatever happens to the others.

    Raises:
        ExportError: an unknown format name.
        Cad2SimError: ``n`` is not positive, or too few configurations can be assembled.
    """
    names = parse_formats(formats)
    if n < 1:
        raise Cad2SimError(f"the number of configurations must be at least 1, found {n}")
    q = mech.sample(n, np.random.default_rng(seed))
    full = mech.solve(q)
    with staged(Path(tempfile.gettempdir()), "cad2sim-verify-") as folder:
        plan = build_plan(mech, folder)
        return [_check_format(plan, fmt, folder, q, full, tolerance) for fmt in names]


def _check_format(
    plan: ExportPlan, fmt: str, folder: Path, q: Array, full: Array, tolerance: float
) -> Check:
    engine = ENGINES[FORMATS[fmt].engine]
    if not engine.available():
        return Check(fmt, engine.name, "skipped", reason=engine.install)
    try:
        path, notes = write_format(plan, fmt, folder)
    except InexpressibleError as error:
        return Check(fmt, engine.name, "not expressible", reason=str(error))
    except Cad2SimError as error:
        return Check(fmt, engine.name, "error", reason=f"export: {error}")
    if notes.inexpressible:
        return Check(fmt, engine.name, "not expressible", reason="; ".join(notes.inexpressible))
    mech, structure = plan.mech, plan.structure
    try:
        poses = engine.poses(path, structure, full, mech.variables)
    except Exception as error:  # an engine refusing the file is a finding, not a crash
        message = str(error).strip().splitlines()
        return Check(
            fmt,
            engine.name,
            "error",
            reason=f"{engine.name} on {path.name}: {type(error).__name__}: "
            f"{message[0] if message else ''}",
        )
    return _compare(mech, structure, fmt, engine.name, q, poses, tolerance)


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
        frame = entering_frame(mech.model, body.link)
        expected[body.name] = (
            reference[frame] if frame else np.broadcast_to(np.eye(4), (len(q), 4, 4))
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
    return Check(
        fmt,
        engine,
        "pass" if passed else "FAIL",
        len(q),
        position,
        rotation,
        closure,
        "" if passed else f"above the tolerance {tolerance:g}",
    )
