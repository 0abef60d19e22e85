"""Prove an export: load the written file in the engine that will use it and compare its forward
kinematics with cad2sim's at random configurations (every link and every frame of interest), and
its inertials through the dynamics: the engine's inverse dynamics and mass matrix of the
spanning tree against cad2sim's at random states (positions, rates, accelerations), relative to
their largest values.  A wrong inertial frame, a missing parallel-axis shift or a lost mass
fails there."""

from __future__ import annotations

import dataclasses
import tempfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from cad2sim.export import FORMATS, parse_formats, write_format
from cad2sim.export.plan import ExportPlan, build_plan
from cad2sim.export.structure import Structure
from cad2sim.ground.errors import Cad2SimError, InexpressibleError
from cad2sim.ground.staging import staged
from cad2sim.ground.transforms import Array, rotation_angle
from cad2sim.kinematics.dynamics import Dynamics
from cad2sim.model.graph import entering_frame
from cad2sim.verify.engines import ENGINES, Engine, EnginePoses, States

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
    dynamics: float | None = None  # worst relative error of forces and mass matrix; None: not run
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
    dynamics_tolerance: float = 1e-9,
) -> list[Check]:
    """Export to a temporary folder (one plan for every format) and check every format in its
    engine, one :class:`Check` per format whatever happens to the others.  ``tolerance``: m and
    rad for the poses; ``dynamics_tolerance``: relative, for forces and mass matrices (models
    with inertials).

    Raises:
        ExportError: an unknown format name.
        Cad2SimError: ``n`` is not positive, or too few configurations can be assembled.
    """
    names = parse_formats(formats)
    if n < 1:
        raise Cad2SimError(f"the number of configurations must be at least 1, found {n}")
    rng = np.random.default_rng(seed)
    q = mech.sample(n, rng)
    full = mech.solve(q)
    with staged(Path(tempfile.gettempdir()), "cad2sim-verify-") as folder:
        plan = build_plan(mech, folder)
        reference = _reference_dynamics(plan, full, rng) if mech.model.inertials else None
        return [
            _check_format(plan, fmt, folder, q, full, tolerance, reference, dynamics_tolerance)
            for fmt in names
        ]


@dataclass(frozen=True)
class _Reference:
    """cad2sim's tree dynamics at random states, and the same states as engine joints see
    them (through each joint's multiplier ``E``: engine value = E · variables)."""

    states: States
    E: Array  # (engine joints, variables)
    forces: Array  # (N, variables)
    mass: Array  # (N, variables, variables)
    covered: Array  # variables that some engine joint moves


def _reference_dynamics(plan: ExportPlan, full: Array, rng: np.random.Generator) -> _Reference:
    mech, structure = plan.mech, plan.structure
    variables = mech.variables
    joints = [j for j in structure.joints if j.variable is not None and j.kind != "fixed"]
    E = np.zeros((len(joints), len(variables)))
    for k, joint in enumerate(joints):
        E[k, variables.index(str(joint.variable))] = joint.multiplier
    covered = np.abs(E).sum(axis=0) > 0
    velocity = rng.normal(size=full.shape) * covered
    acceleration = rng.normal(size=full.shape) * covered
    gravity = np.array([0.4, -0.3, -9.81])  # off the z axis: every axis of gravity is tested
    dynamics = Dynamics(mech.kinematics)
    placeholders = frozenset(
        b.name for b in structure.bodies if b.link is None or b.link not in mech.model.inertials
    )

    def per_joint(X: Array) -> dict[str, Array]:
        return {j.name: X @ E[k] for k, j in enumerate(joints)}

    states = States(
        per_joint(full),
        per_joint(velocity),
        per_joint(acceleration),
        gravity,
        [j.name for j in joints],
        placeholders,
    )
    return _Reference(
        states,
        E,
        dynamics.inverse_dynamics_full(full, velocity, acceleration, gravity),
        dynamics.mass_matrix_full(full),
        covered,
    )


def _dynamics_error(
    engine: Engine, path: Path, plan: ExportPlan, reference: _Reference
) -> float | None:
    """Worst relative error of the engine's forces and mass matrix, mapped to the variables."""
    answer = engine.dynamics(path, plan.structure, reference.states)
    if answer is None:
        return None
    E = reference.E
    forces = np.einsum("kv,nk->nv", E, answer.forces)[:, reference.covered]
    columns = np.flatnonzero(reference.covered)
    mass = np.einsum("kv,nkl,lw->nvw", E, answer.mass, E)[:, columns][:, :, columns]
    expected_forces = reference.forces[:, columns]
    expected_mass = reference.mass[:, columns][:, :, columns]
    return max(
        float(np.abs(forces - expected_forces).max() / max(np.abs(expected_forces).max(), 1e-300)),
        float(np.abs(mass - expected_mass).max() / max(np.abs(expected_mass).max(), 1e-300)),
    )


def _check_format(
    plan: ExportPlan,
    fmt: str,
    folder: Path,
    q: Array,
    full: Array,
    tolerance: float,
    reference: _Reference | None,
    dynamics_tolerance: float,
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
        dynamics = None if reference is None else _dynamics_error(engine, path, plan, reference)
    except Exception as error:  # an engine refusing the file is a finding, not a crash
        message = str(error).strip().splitlines()
        return Check(
            fmt,
            engine.name,
            "error",
            reason=f"{engine.name} on {path.name}: {type(error).__name__}: "
            f"{message[0] if message else ''}",
        )
    check = _compare(mech, structure, fmt, engine.name, q, poses, tolerance)
    if dynamics is None:
        return check
    problems = [check.reason] if check.reason else []
    if dynamics > dynamics_tolerance:
        problems.append(
            f"inertials: forces or mass matrix off by {dynamics:.2e} relative, above "
            f"{dynamics_tolerance:g}"
        )
    return dataclasses.replace(
        check,
        status="FAIL" if problems else check.status,
        dynamics=dynamics,
        reason="; ".join(problems),
    )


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
        reason="" if passed else f"poses: above the tolerance {tolerance:g}",
    )
