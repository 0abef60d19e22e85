"""Actuator loads along a path: the force or torque each coordinate's actuator must give, and
its speed, against the spec's ``effort`` and ``velocity`` — what a designer sizes motors with.

With closed loops the coordinates are the actuated inputs, so these are the inputs' forces (a
parallelogram's driving motor, a parallel ankle's linear actuators), not those of the spanning
tree's passive joints (:mod:`cad2sim.kinematics.dynamics`).  Rates and accelerations a path does
not give are found from its samples by :data:`SCHEME`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no screen needed

import matplotlib.pyplot as plt
import numpy as np

from cad2sim.ground.errors import InputError
from cad2sim.ground.staging import check_output, install, staged
from cad2sim.ground.transforms import Array
from cad2sim.io.path_csv import MotionPath
from cad2sim.kinematics.dynamics import GRAVITY, Payload
from cad2sim.mechanism import Mechanism

SCHEME = "second-order central differences in time (numpy.gradient; one-sided at the ends)"
CHUNK = 2000  # configurations per inverse-dynamics call: bounded memory, visible progress
FORCE_UNIT = {"angle": "N*m", "length": "N"}


@dataclass(frozen=True)
class Loads:
    """Forces along a path, SI: ``tau`` (N, dof) in N·m (revolute) or N (prismatic) at
    ``time`` (N,) s, with the states they move; limits per coordinate, NaN where none."""

    mechanism: Mechanism
    time: Array
    q: Array
    qd: Array
    qdd: Array
    tau: Array
    derived: str  # how q̇ and q̈ were found
    payload: Payload
    gravity: Array

    @property
    def coordinates(self) -> list[str]:
        return self.mechanism.coordinates

    @property
    def quantities(self) -> list[str]:
        return [v.quantity for v in self.mechanism.model.coordinates]

    @property
    def effort(self) -> Array:
        return self._per_coordinate("effort")

    @property
    def speed_limit(self) -> Array:
        return self._per_coordinate("velocity")

    @property
    def peak(self) -> Array:
        """max |τ| per coordinate."""
        return np.asarray(np.abs(self.tau).max(axis=0))

    @property
    def peak_time(self) -> Array:
        return self.time[np.abs(self.tau).argmax(axis=0)]

    @property
    def rms(self) -> Array:
        """Root mean square of τ over time (trapezoidal in time; the thermal load of a motor)."""
        if len(self.time) < 2:
            return self.peak
        square = self.tau**2
        dt = np.diff(self.time)[:, None]
        integral = ((square[1:] + square[:-1]) / 2 * dt).sum(axis=0)
        return np.asarray(np.sqrt(integral / (self.time[-1] - self.time[0])))

    @property
    def peak_speed(self) -> Array:
        return np.asarray(np.abs(self.qd).max(axis=0))

    def over_limits(self) -> list[str]:
        """One sentence per limit the path exceeds: effort, velocity, position."""
        mech, units = self.mechanism, self.mechanism.model.units
        out = []
        for k, name in enumerate(self.coordinates):
            quantity = self.quantities[k]
            factor, symbol = units.factor(quantity), units.symbol(quantity)
            force = FORCE_UNIT[quantity]
            if self.peak[k] > self.effort[k]:
                out.append(
                    f"{name} needs {self.peak[k]:.4g} {force} at t = {self.peak_time[k]:.3g} s; "
                    f"its effort limit is {self.effort[k]:.4g} {force}"
                )
            if self.peak_speed[k] > self.speed_limit[k]:
                at = self.time[np.abs(self.qd[:, k]).argmax()]
                out.append(
                    f"{name} moves at {self.peak_speed[k] / factor:.4g} {symbol}/s at "
                    f"t = {at:.3g} s; its velocity limit is "
                    f"{self.speed_limit[k] / factor:.4g} {symbol}/s"
                )
            lo, hi = mech.limits[k]
            outside = np.flatnonzero((self.q[:, k] < lo) | (self.q[:, k] > hi))
            if outside.size:
                out.append(
                    f"{name} leaves its limits [{lo / factor:.4g}, {hi / factor:.4g}] {symbol} "
                    f"at t = {self.time[outside[0]]:.3g} s"
                )
        return out

    def _per_coordinate(self, field: str) -> Array:
        """The spec's ``effort`` or ``velocity`` of each coordinate, SI; NaN where not given."""
        values = {
            v.name: getattr(joint, field)[v.k] if getattr(joint, field) else None
            for joint in self.mechanism.model.joints
            for v in joint.variables
        }
        return np.array(
            [np.nan if values[name] is None else values[name] for name in self.coordinates],
            dtype=float,
        )


def actuator_loads(
    mech: Mechanism,
    path: MotionPath,
    rate: float | None = None,
    payload: Payload = None,
    g: Array = GRAVITY,
    progress: Callable[[int, int], None] | None = None,
) -> Loads:
    """The coordinates' forces along ``path`` (from :func:`cad2sim.io.path_csv.read_path`).

    ``rate`` (Hz) times a path without a ``t`` column; q̇ and q̈ the path does not give are
    found by :data:`SCHEME`.  ``progress(done, total)`` is called after every chunk.

    Raises:
        InputError: no time (or both a ``t`` column and ``rate``), too few samples to
            differentiate, a bad payload or gravity.
        AssemblyError: a loop cannot be assembled at a configuration of the path.
    """
    time = _time(path, rate)
    qd, qdd, derived = path.qd, path.qdd, "given in the path"
    if qd is None or qdd is None:
        if len(time) < 3:
            raise InputError(
                f"a path of {len(time)} sample(s) cannot be differentiated; give at least 3, "
                f"or the rates and accelerations as columns"
            )
        if qd is None:
            qd = np.gradient(path.q, time, axis=0, edge_order=2)
            derived = f"q̇ and q̈ by {SCHEME} of q and of q̇"
        else:
            derived = f"q̇ given; q̈ by {SCHEME} of q̇"
        qdd = np.gradient(qd, time, axis=0, edge_order=2)
    tau = np.empty_like(path.q)
    for start in range(0, len(time), CHUNK):
        rows = slice(start, start + CHUNK)
        tau[rows] = mech.inverse_dynamics(path.q[rows], qd[rows], qdd[rows], g, payload)
        if progress is not None:
            progress(min(start + CHUNK, len(time)), len(time))
    return Loads(mech, time, path.q, qd, qdd, tau, derived, payload, np.asarray(g, float))


def _time(path: MotionPath, rate: float | None) -> Array:
    if path.time is not None and rate is not None:
        raise InputError("the path has a time column t; a rate is for paths without one")
    if path.time is not None:
        return path.time
    if rate is None:
        raise InputError("the path has no time column t: give its sample rate (--rate HZ)")
    if not (np.isfinite(rate) and rate > 0):
        raise InputError(f"the rate must be a positive number of Hz, found {rate}")
    return np.arange(len(path.q)) / rate


def write_loads(loads: Loads, folder: Path, force: bool = False) -> list[Path]:
    """``loads.csv`` (time, states in the model's units, forces in N·m / N) and ``loads.png``
    (every coordinate's force and speed over time against its limits) into ``folder``, as one
    step; returns the written files."""
    folder = Path(folder)
    check_output(folder, loads.mechanism.model.folder)
    with staged(folder.parent, ".cad2sim-loads-") as staging:
        _write_csv(loads, staging / "loads.csv")
        loads_figure(loads, staging / "loads.png")
        return install(staging, folder, force)


def _write_csv(loads: Loads, file: Path) -> None:
    units = loads.mechanism.model.units
    header, columns = ["t [s]"], [loads.time]
    for k, name in enumerate(loads.coordinates):
        quantity = loads.quantities[k]
        factor, symbol = units.factor(quantity), units.symbol(quantity)
        header += [f"{name} [{symbol}]", f"{name}_dot [{symbol}/s]", f"{name}_ddot [{symbol}/s^2]"]
        columns += [loads.q[:, k] / factor, loads.qd[:, k] / factor, loads.qdd[:, k] / factor]
    for k, name in enumerate(loads.coordinates):
        header.append(f"tau_{name.removeprefix('q_')} [{FORCE_UNIT[loads.quantities[k]]}]")
        columns.append(loads.tau[:, k])
    comments = [
        f"# actuator loads of {loads.mechanism.name}; {loads.derived}",
        f"# {conditions(loads)}",
    ]
    table = np.column_stack(columns)
    lines = [*comments, ",".join(header), *(",".join(f"{x:.9g}" for x in row) for row in table)]
    file.write_text("\n".join(lines) + "\n")


def conditions(loads: Loads) -> str:
    """Gravity and payload, as said beside every result."""
    g = loads.gravity
    payload = (
        f"payload {loads.payload[0]:g} kg at {loads.payload[1]}" if loads.payload else "no payload"
    )
    return f"gravity ({g[0]:g}, {g[1]:g}, {g[2]:g}) m/s^2 in model axes; {payload}"


def loads_figure(loads: Loads, file: Path) -> Path:
    """One row per coordinate: its force over time with ±effort and the RMS, and its speed with
    ±velocity limit (model units)."""
    units = loads.mechanism.model.units
    dof = len(loads.coordinates)
    figure, axes = plt.subplots(dof, 2, figsize=(10, 1.9 * dof + 0.9), squeeze=False, sharex=True)
    for k, name in enumerate(loads.coordinates):
        quantity = loads.quantities[k]
        force, speed = axes[k]
        force.plot(loads.time, loads.tau[:, k], color="C0", lw=1.4)
        force.axhline(loads.rms[k], color="C0", lw=0.8, ls=":", label="RMS")
        speed.plot(loads.time, loads.qd[:, k] / units.factor(quantity), color="C2", lw=1.4)
        _limits(force, loads.tau[:, k], loads.effort[k], FORCE_UNIT[quantity])
        _limits(
            speed,
            loads.qd[:, k] / units.factor(quantity),
            loads.speed_limit[k] / units.factor(quantity),
            f"{units.symbol(quantity)}/s",
        )
        exceeded = loads.peak[k] > loads.effort[k]
        force.set_ylabel(f"{name}\n[{FORCE_UNIT[quantity]}]", color="C3" if exceeded else "k")
        speed.set_ylabel(f"[{units.symbol(quantity)}/s]")
        for axis in (force, speed):
            axis.grid(alpha=0.3)
    axes[0, 0].set_title("force / torque (dashed: ±effort, dotted: RMS)", fontsize=10)
    axes[0, 1].set_title("speed (dashed: ±velocity limit)", fontsize=10)
    for axis in axes[-1]:
        axis.set_xlabel("t [s]")
    figure.suptitle(f"actuator loads of {loads.mechanism.name}; {conditions(loads)}", fontsize=10)
    figure.tight_layout()
    figure.savefig(file, dpi=120)
    plt.close(figure)
    return file


def _limits(axis: plt.Axes, values: Array, limit: float, unit: str) -> None:
    """±limit as dashed lines when it is near the curve; far above it, a note instead (a curve
    squashed flat by its limit shows nothing)."""
    peak = float(np.abs(values).max())
    if not np.isfinite(limit):
        axis.text(
            0.99,
            0.95,
            "no limit given",
            ha="right",
            va="top",
            transform=axis.transAxes,
            fontsize=8,
            color="0.4",
        )
        return
    if limit <= 3 * peak:
        for sign in (1, -1):
            axis.axhline(sign * limit, color="C3", lw=1, ls="--")
        return
    axis.text(
        0.99,
        0.95,
        f"limit ±{limit:.4g} {unit} off scale ({max(peak / limit, 0.01):.0%} used)",
        ha="right",
        va="top",
        transform=axis.transAxes,
        fontsize=8,
        color="C3",
    )
