"""The user-facing mechanism: a validated model plus its kinematics."""

from __future__ import annotations

import os
import time
import warnings
from collections.abc import Iterable
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Literal

import numpy as np

from cad2sim.errors import Cad2SimError, InputError, LimitWarning, SlowPathWarning
from cad2sim.kinematics.assembly import ON_FAILURE, Assembly, OnFailure
from cad2sim.kinematics.jacobian import frame_jacobian
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.protocol import LoopSolver
from cad2sim.kinematics.tree import TreeKinematics, as_batch
from cad2sim.model.model import Model
from cad2sim.model.placement import PairDeviation, pair_deviation
from cad2sim.text import shown
from cad2sim.transforms import Array
from cad2sim.validation import load_model

if TYPE_CHECKING:
    from cad2sim.codegen.kernel import Kernel
    from cad2sim.export import ExportResult
    from cad2sim.view import Viewer

WARNINGS_PER_MECHANISM = 3  # limit warnings a Mechanism gives before it falls silent
# Seconds of numpy kinematics after which a Mechanism compiles its kernel (the ski-rental rule:
# compiling costs about as long, so neither a short script nor a long loop pays more than twice
# what the better choice would have cost); a loop the auto solver solves costs a few seconds
# more (tracing its branch, compiling Newton's method with its table: rssr 3.8 s, v4 5 s).
COMPILE_AFTER = 1.0
COMPILE_AFTER_PER_AUTO_LOOP = 3.0
KernelChoice = Literal["auto", "numpy"]
_said_slow: set[str] = set()  # why the compiled path is missing, said once per process


class Mechanism:
    """A mechanism loaded from CAD frames and a spec, ready for forward kinematics.

    Everything is SI: configurations in m and rad, poses as (4, 4) homogeneous matrices in meters.
    ``q`` means the independent coordinates (:attr:`coordinates`); the full configuration vector,
    passive variables of closed loops included, is :attr:`variables`.
    """

    def __init__(self, model: Model, kernel: KernelChoice | None = None):
        """``kernel="numpy"`` keeps the kinematics on numpy; ``"auto"`` (the default, or
        ``$CAD2SIM_KERNEL``) uses the compiled kernel when it is cached and compiles it once
        this Mechanism has spent :data:`COMPILE_AFTER` seconds in numpy (see :meth:`compile`).
        """
        variable = os.environ.get("CAD2SIM_KERNEL")
        choice = kernel or variable or "auto"
        if choice not in ("auto", "numpy"):
            given = "kernel" if kernel else "the environment variable CAD2SIM_KERNEL"
            raise InputError(f"{given} must be 'auto' or 'numpy', found {shown(choice)}")
        self.model = model
        self._tree = TreeKinematics(model)
        self._assembly = Assembly(model)
        self._warned: set[str] = set()
        self._kernel: Kernel | None = None
        self._kernel_missing: str | None = "kept on numpy" if choice == "numpy" else None
        self._kernel_looked_up = False
        self._numpy_seconds = 0.0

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
        kernel = self._kernel or self._compiled()
        if kernel is not None and kernel.solves and on_failure in ON_FAILURE:
            answer = kernel.solve(q)
            if answer is not None and self._kernel_answered(answer[0], q, on_failure):
                return answer[1]
        Q, single = self._batch(q)
        start = time.perf_counter()
        self._warn_outside_limits(Q)
        full = self._assembly.solve(Q, on_failure)
        self._numpy_seconds += time.perf_counter() - start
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
            Frame name -> (4, 4) pose, or (N, 4, 4) for a batch, meters.  With
            ``on_failure="nan"``, every pose of a configuration that cannot be assembled is NaN.

        Raises:
            InputError: ``q`` has the wrong shape, or a frame is unknown.
            AssemblyError: a configuration cannot be assembled (with ``on_failure="raise"``).
        """
        names = None if frames is None else list(frames)
        kernel = self._kernel or self._compiled()
        answer = None if kernel is None or on_failure not in ON_FAILURE else kernel.fk(q, names)
        if answer is not None:
            status, order, T, one = answer
            if self._kernel_answered(status, q, on_failure):
                if len(order) == 1:  # the common call, made as cheap as it gets
                    return {order[0]: T[0] if one else T[:, 0]}
                return {name: T[k] if one else T[:, k] for k, name in enumerate(order)}
        Q, single = self._batch(q)
        start = time.perf_counter()
        self._warn_outside_limits(Q)
        full = self._assembly.solve(Q, on_failure)
        poses = self._tree.fk(full, names)
        failed = np.isnan(full).any(axis=1)
        if failed.any():
            for T in poses.values():
                T[failed] = np.nan
        self._numpy_seconds += time.perf_counter() - start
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
        kernel = self._kernel or self._compiled()
        answer = None if kernel is None else kernel.jacobian(q, frame)
        if answer is not None and self._kernel_answered(answer[0], q, "raise"):
            return answer[1]
        Q, single = self._batch(q)
        start = time.perf_counter()
        self._warn_outside_limits(Q)
        full = self._assembly.solve(Q)
        J = frame_jacobian(self._tree, self._assembly, full, frame)
        self._numpy_seconds += time.perf_counter() - start
        return J[0] if single else J

    def compile(self) -> None:
        """Use the compiled kernel from now on: loaded from the user cache, or generated and
        compiled into it (about a second, once per model).  fk, jacobian and solve then run
        the model's generated C (:mod:`cad2sim.codegen`) and agree with numpy to 1e-12.

        Raises:
            Cad2SimError: why this model cannot be compiled here (no C compiler, a loop with a
                plugin solver, too many frames), and it stays on numpy.
        """
        from cad2sim.codegen.kernel import KernelUnavailableError, build

        try:
            self._kernel = build(self, self._bounds)
        except KernelUnavailableError as error:
            raise Cad2SimError(f"{self.name}: no compiled kinematics: {error}") from None
        self._kernel_missing = None

    @property
    def kernel(self) -> str:
        """Which kinematics answer: ``"compiled"`` or ``"numpy"``."""
        return "numpy" if self._kernel is None else "compiled"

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

    def view(self, host: str = "127.0.0.1", port: int = 8080) -> Viewer:
        """Show the mechanism in the browser (:mod:`cad2sim.view`, the ``cad2sim[view]``
        extra); the returned viewer's ``set_q(q)`` moves it, ``close()`` stops it.

        Raises:
            Cad2SimError: viser is not installed.
        """
        from cad2sim.view import Viewer  # the viewer sits above the mechanism: imported on use

        return Viewer(self, host, port)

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

    def loop_solver(self, name: str) -> LoopSolver:
        """The solver of substructure ``name`` (the generated C reads the auto solver's table)."""
        for loop in self._assembly.loops:
            if loop.closure.name == name:
                return loop.solver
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

    def _warn_outside_limits(self, Q: Array, stacklevel: int = 3) -> None:
        """Warn about coordinates outside their limits: once per call, and at most
        ``WARNINGS_PER_MECHANISM`` times per Mechanism, so that a loop of calls is not flooded."""
        message = self.outside_limits(Q)
        if message is None or message in self._warned:
            return
        self._warned.add(message)
        if len(self._warned) <= WARNINGS_PER_MECHANISM:
            warnings.warn(LimitWarning(f"{self.name}: {message}"), stacklevel=stacklevel)

    @cached_property
    def _rent(self) -> float:
        """Seconds of numpy worth spending before compiling: about what compiling costs."""
        auto_loops = sum(sub.solver == "auto" for sub in self.model.substructures)
        return COMPILE_AFTER * (1 + COMPILE_AFTER_PER_AUTO_LOOP * auto_loops)

    def _compiled(self) -> Kernel | None:
        """The compiled kernel when it is there: looked up in the cache at the first call, and
        compiled once numpy has taken :data:`COMPILE_AFTER` seconds; None where there is none."""
        if self._kernel is not None or self._kernel_missing is not None:
            return self._kernel
        rented_enough = self._numpy_seconds >= self._rent
        if self._kernel_looked_up and not rented_enough:
            return None
        from cad2sim.codegen.kernel import KernelUnavailableError, build

        self._kernel_looked_up = True
        try:
            self._kernel = build(self, self._bounds, compile_missing=rented_enough)
        except KernelUnavailableError as error:
            self._kernel_missing = str(error)
            if rented_enough and self._kernel_missing not in _said_slow:
                _said_slow.add(self._kernel_missing)
                warnings.warn(
                    SlowPathWarning(
                        f"{self.name}: the kinematics run on the numpy path, 10-100x slower "
                        f"per call than the compiled one: {error}"
                    ),
                    stacklevel=3,
                )
        return self._kernel

    def _kernel_answered(
        self, status: int, q: Array | Iterable[float], on_failure: OnFailure
    ) -> bool:
        """Whether the kernel's answer stands: its limit bit warns here; a configuration that
        cannot be assembled goes to numpy to be explained when it must raise."""
        if not status:
            return True
        from cad2sim.codegen.kernel import FAILED, OUTSIDE

        if status & OUTSIDE:
            self._warn_outside_limits(self._batch(q)[0], stacklevel=4)
        return not (status & FAILED and on_failure == "raise")

    def _batch(self, q: Array | Iterable[float]) -> tuple[Array, bool]:
        return as_batch(q, self.coordinates, "coordinates")


def load(folder: str | Path, trust: bool = False, kernel: KernelChoice | None = None) -> Mechanism:
    """Load and validate a model folder.

    Args:
        folder: The model folder (mechanism.yaml or mechanism.py, frames.csv or a CAD file).
        trust: Allow importing solver modules that came with the folder (``solver:
            "module:Class"`` with ``module.py`` beside a YAML spec): that runs their code.  A
            ``mechanism.py`` spec is code already and always runs.
        kernel: ``"numpy"`` to keep the kinematics off the compiled path; see :class:`Mechanism`.

    Raises:
        ModelError: every problem found in the folder.
    """
    return Mechanism(load_model(folder, trust), kernel)
