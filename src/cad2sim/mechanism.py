"""The user-facing mechanism: a validated model plus its kinematics."""

from __future__ import annotations

import warnings
from collections.abc import Iterable
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.errors import Cad2SimError, LimitWarning
from cad2sim.kinematics.assembly import Assembly, OnFailure
from cad2sim.kinematics.jacobian import frame_jacobian
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.tree import TreeKinematics, as_batch
from cad2sim.model.model import Model
from cad2sim.transforms import Array
from cad2sim.validation import load_model

if TYPE_CHECKING:
    from cad2sim.export import ExportResult
from cad2sim.model.placement import PairDeviation, pair_deviation

WARNINGS_PER_MECHANISM = 3  # limit warnings a Mechanism gives before it falls silent


class Mechanism:
    """A mechanism loaded from CAD frames and a spec, ready for forward kinematics.

    Everything is SI: configurations in m and rad, poses as (4, 4) homogeneous matrices in meters.
    ``q`` means the independent coordinates (:attr:`coordinates`); the full configuration vector,
    passive variables of closed loops included, is :attr:`variables`.
    """

    def __init__(self, model: Model):
        self.model = model
        self._tree = TreeKinematics(model)
        self._assembly = Assembly(model)
        self._warned: set[str] = set()

    def __repr__(self) -> str:
        return (
            f"<Mechanism {self.name!r}: {len(self.model.links)} links, "
            f"{len(self.model.joints)} joints, {self.dof} dof>"
        )

    @property
    def name(self) -> str:
        return self.model.name

    @cached_property
    def coordinates(self) -> list[str]:
        """Independent coordinates, lexicographic by (i, j, k): the columns of ``q``."""
        return [v.name for v in self.model.coordinates]

    @cached_property
    def variables(self) -> list[str]:
        """Every joint variable, lexicographic: the columns of :meth:`solve`'s result."""
        return [v.name for v in self.model.variables]

    @property
    def dof(self) -> int:
        return len(self.coordinates)

    @property
    def frames(self) -> list[str]:
        """Every frame name, in the order of the CAD export."""
        return [f.name for f in self.model.frames]

    @cached_property
    def limits(self) -> Array:
        """(dof, 2) lower/upper limit of each coordinate, SI; ±inf where the spec gives none."""
        limit = {v.name: j.limits[v.k] for j in self.model.joints for v in j.variables}
        out = np.array([limit[name] or (-np.inf, np.inf) for name in self.coordinates], float)
        out = out.reshape(-1, 2)
        out.setflags(write=False)
        return out

    def solve(self, q: Array | Iterable[float], on_failure: OnFailure = "raise") -> Array:
        """The full configuration vector for coordinates ``q`` (dof,) or (N, dof).

        Passive variables of closed loops are filled in by their substructure's solver.  A
        configuration that cannot be assembled raises :class:`cad2sim.AssemblyError`, or, with
        ``on_failure="nan"``, gets NaN passive variables.

        Raises:
            InputError: ``q`` does not have the shape (dof,) or (N, dof).
            AssemblyError: a configuration cannot be assembled (with ``on_failure="raise"``).
        """
        Q, single = self._batch(q)
        self._warn_outside_limits(Q)
        full = self._assembly.solve(Q, on_failure)
        return full[0] if single else full

    def fk(
        self,
        q: Array | Iterable[float],
        frames: Iterable[str] | None = None,
        on_failure: OnFailure = "raise",
    ) -> dict[str, Array]:
        """Frame poses ``T_world_frame`` for coordinates ``q`` (dof,) or (N, dof).

        Args:
            q: Coordinates in the order of :attr:`coordinates`, SI (m, rad).
            frames: Only these frames (computing only the links they need); all when None.
            on_failure: For closed loops: ``"raise"`` an AssemblyError, or ``"nan"`` poses.

        Returns:
            Frame name -> (4, 4) pose, or (N, 4, 4) for a batch, meters.

        Raises:
            InputError: ``q`` has the wrong shape, or a frame is unknown.
            AssemblyError: a configuration cannot be assembled (with ``on_failure="raise"``).
        """
        Q, single = self._batch(q)
        self._warn_outside_limits(Q)
        poses = self._tree.fk(self._assembly.solve(Q, on_failure), frames)
        return {name: T[0] for name, T in poses.items()} if single else poses

    def jacobian(self, q: Array | Iterable[float], frame: str) -> Array:
        """Geometric Jacobian of ``frame``: (6, dof), or (N, 6, dof) for a batch.

        Rows are the frame origin's linear velocity then the angular velocity, both in world
        axes, per unit velocity of each coordinate; closed loops included (their passive
        variables follow the inputs by the implicit function theorem).

        Raises:
            InputError: ``q`` has the wrong shape, or the frame is unknown.
            AssemblyError: a configuration cannot be assembled.
        """
        Q, single = self._batch(q)
        self._warn_outside_limits(Q)
        full = self._assembly.solve(Q)
        J = frame_jacobian(self._tree, self._assembly, full, frame)
        return J[0] if single else J

    def export(
        self, formats: str | Iterable[str], folder: str | Path, force: bool = False
    ) -> ExportResult:
        """Write the mechanism as ``formats`` (``"urdf"``, ``"urdf,mjcf"``, a list, or
        ``"all"``) into ``folder``; see :mod:`cad2sim.export`.  Whole or not at all; files
        cad2sim did not write are replaced only with ``force``.

        Raises:
            ExportError: an unknown format, or a model a format cannot be written for.
        """
        from cad2sim.export import export  # exporters sit above the mechanism: imported on use

        return export(self, formats, folder, force)

    def sample(self, n: int, rng: np.random.Generator | None = None) -> Array:
        """``n`` assemblable configurations (n, dof) within the limits (±π where a coordinate
        has none), the box shrunk towards the CAD pose where most of it cannot be assembled.

        Raises:
            Cad2SimError: fewer than ``n`` of the sampled configurations can be assembled.
        """
        rng = np.random.default_rng(0) if rng is None else rng
        lower = np.where(np.isfinite(self.limits[:, 0]), self.limits[:, 0], -np.pi)
        upper = np.where(np.isfinite(self.limits[:, 1]), self.limits[:, 1], np.pi)
        for scale in (1.0, 0.5, 0.25, 0.1, 0.03):
            q = rng.uniform(lower * scale, upper * scale, size=(4 * n, self.dof))
            ok = np.isfinite(self.solve(q, on_failure="nan")).all(axis=1)
            if ok.sum() >= n:
                return q[ok][:n]
        raise Cad2SimError(
            f"{self.name}: fewer than {n} of the sampled configurations can be "
            f"assembled, even close to the CAD pose"
        )

    def loop(self, name: str) -> LoopClosure:
        """The closure equations and zero-configuration geometry of substructure ``name``."""
        for loop in self._assembly.loops:
            if loop.closure.name == name:
                return loop.closure
        raise KeyError(f"no substructure {name!r}")

    def frame_pairs(self) -> list[PairDeviation]:
        """Placement quality of every joint's two frames at the zero configuration (cut joints
        included: their deviation is the CAD's loop-closure error)."""
        frame = self.model.frame
        return [
            pair_deviation(j.key, frame[j.frame(j.key[0])].pose, frame[j.frame(j.key[1])].pose)
            for j in self.model.joints
        ]

    def outside_limits(self, q: Array | Iterable[float]) -> str | None:
        """Which coordinates of ``q`` (dof,) or (N, dof), SI, are outside their limits, said in
        the model's units (the farthest value of each); None when all are inside."""
        Q, _ = self._batch(q)
        lower, upper = self.limits.T
        slack = 1e-12 * np.maximum(1.0, np.abs(self.limits))
        below, above = lower - slack[:, 0] > Q, upper + slack[:, 1] < Q
        outside = below | above
        if not outside.any():
            return None
        u = self.model.units
        parts = []
        for column in np.flatnonzero(outside.any(axis=0)):
            v = self.model.coordinates[column]
            f, symbol = u.factor(v.quantity), u.symbol(v.quantity)
            overshoot = np.where(below[:, column], lower[column] - Q[:, column], 0.0) + np.where(
                above[:, column], Q[:, column] - upper[column], 0.0
            )
            worst = Q[int(np.argmax(overshoot)), column]
            parts.append(
                f"{v.name} = {worst / f:.6g} {symbol} (limits {lower[column] / f:.6g}.."
                f"{upper[column] / f:.6g} {symbol})"
            )
        rows = int(outside.any(axis=1).sum())
        where = f" in {rows} of {len(Q)} configurations" if len(Q) > 1 else ""
        return f"outside the joint limits{where}: {', '.join(parts)}"

    @cached_property
    def _bounds(self) -> tuple[Array, Array]:
        """The limits widened by round-off (1e-12 relative): what counts as outside."""
        slack = 1e-12 * np.maximum(1.0, np.abs(self.limits))
        return self.limits[:, 0] - slack[:, 0], self.limits[:, 1] + slack[:, 1]

    def _warn_outside_limits(self, Q: Array) -> None:
        """Warn about coordinates outside their limits: once per call, and at most
        ``WARNINGS_PER_MECHANISM`` times per Mechanism, so that a loop of calls is not flooded."""
        message = self.outside_limits(Q)
        if message is None or message in self._warned:
            return
        self._warned.add(message)
        if len(self._warned) <= WARNINGS_PER_MECHANISM:
            warnings.warn(LimitWarning(f"{self.name}: {message}"), stacklevel=3)

    def _batch(self, q: Array | Iterable[float]) -> tuple[Array, bool]:
        return as_batch(q, self.coordinates, "coordinates")


def load(folder: str | Path, trust: bool = False) -> Mechanism:
    """Load and validate a model folder.

    Args:
        folder: The model folder (mechanism.yaml or mechanism.py, frames.csv or a CAD file).
        trust: Allow importing solver modules that came with the folder (``solver:
            "module:Class"`` with ``module.py`` beside a YAML spec): that runs their code.  A
            ``mechanism.py`` spec is code already and always runs.

    Raises:
        ModelError: every problem found in the folder.
    """
    return Mechanism(load_model(folder, trust))
