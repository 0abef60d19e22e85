"""The user-facing mechanism: a validated model plus its kinematics, a thin facade over the
router (:mod:`cad2sim.mechanism.router`) that picks the backend answering each call."""

from __future__ import annotations

import os
from collections.abc import Iterable
from functools import cached_property
from pathlib import Path
from typing import Literal, overload

import numpy as np

from cad2sim.ground.errors import Cad2SimError, InputError
from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array
from cad2sim.kinematics.assembly import ON_FAILURE, OnFailure
from cad2sim.kinematics.backend import Backend
from cad2sim.kinematics.dynamics import GRAVITY, Dynamics, Payload
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.protocol import LoopSolver
from cad2sim.kinematics.model_kinematics import Kinematics
from cad2sim.mechanism.router import Router
from cad2sim.model.model import Model
from cad2sim.model.placement import PairDeviation, pair_deviation
from cad2sim.validation import load_model

KernelChoice = Literal["auto", "numpy"]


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
        self.kinematics = Kinematics(model)  # numpy: the reference and the fallback
        self._route = Router(self.kinematics, numpy_only=choice == "numpy")

    def __repr__(self) -> str:
        return (
            f"<Mechanism {self.name!r}: {len(self.model.links)} links, "
            f"{len(self.model.joints)} joints, {self.dof} dof>"
        )

    @property
    def name(self) -> str:
        """The model's name, as the spec gives it."""
        return self.model.name

    @property
    def coordinates(self) -> list[str]:
        """Independent coordinates, lexicographic by (i, j, k): the columns of ``q``."""
        return self.kinematics.coordinates

    @property
    def variables(self) -> list[str]:
        """Every joint variable, lexicographic: the columns of :meth:`solve`'s result."""
        return self.kinematics.variables

    @property
    def dof(self) -> int:
        """The number of independent coordinates (the length of ``q``)."""
        return self.kinematics.dof

    @property
    def frames(self) -> list[str]:
        """Every frame name, in the order of the CAD export."""
        return list(self.kinematics.frames)

    @property
    def limits(self) -> Array:
        """(dof, 2) lower/upper limit of each coordinate, SI; ±inf where the spec gives none."""
        return self.kinematics.limits

    def solve(self, q: Array | Iterable[float], on_failure: OnFailure = "raise") -> Array:
        """The full configuration vector for coordinates ``q`` (dof,) or (N, dof).

        Passive variables of closed loops are filled in by their substructure's solver.  A
        configuration that cannot be assembled raises :class:`cad2sim.AssemblyError`, or, with
        ``on_failure="nan"``, gets NaN passive variables.

        Raises:
            InputError: ``q`` does not have the shape (dof,) or (N, dof).
            AssemblyError: a configuration cannot be assembled (with ``on_failure="raise"``).
        """
        return self._route.answer(
            lambda kernel: kernel.solve(q) if kernel.solves else None,
            q,
            on_failure,
            lambda Q: self.kinematics.solve(Q, on_failure),
        )

    @overload
    def fk(
        self,
        q: Array | Iterable[float],
        frames: Iterable[str] | None = None,
        on_failure: OnFailure = "raise",
        *,
        frame: None = None,
        out: Array | None = None,
    ) -> dict[str, Array]: ...

    @overload
    def fk(
        self,
        q: Array | Iterable[float],
        frames: None = None,
        on_failure: OnFailure = "raise",
        *,
        frame: str,
        out: Array | None = None,
    ) -> Array: ...

    def fk(
        self,
        q: Array | Iterable[float],
        frames: Iterable[str] | None = None,
        on_failure: OnFailure = "raise",
        *,
        frame: str | None = None,
        out: Array | None = None,
    ) -> dict[str, Array] | Array:
        """Frame poses ``T_world_frame`` for coordinates ``q`` (dof,) or (N, dof).

        Args:
            q: Coordinates in the order of :attr:`coordinates`, SI (m, rad).
            frames: Only these frames (computing only the links they need); all when None.
            on_failure: For closed loops: ``"raise"`` an AssemblyError, or ``"nan"`` poses.
            frame: One frame, whose pose is returned as an array instead of a dict (the
                leanest call: ``mech.fk(q, frame="F_7_tool")``).
            out: An array to write the poses into instead of a new one, so that a loop over
                batches reuses its memory: float64, C-contiguous, shaped (N, frames, 4, 4)
                ((frames, 4, 4) for one configuration; without the frames axis with
                ``frame``).  The returned poses are views of it.

        Returns:
            Frame name -> (4, 4) pose, or (N, 4, 4) for a batch, meters; with ``frame``, that
            pose alone.  With ``on_failure="nan"``, every pose of a configuration that cannot
            be assembled is NaN.

        Raises:
            InputError: ``q`` or ``out`` has the wrong shape, or a frame is unknown.
            AssemblyError: a configuration cannot be assembled (with ``on_failure="raise"``).
        """
        route = self._route
        if frame is not None:
            if frames is not None:
                raise InputError("give frames or frame, not both")
            kernel = route.backend()
            if out is None and kernel is not None and on_failure in ON_FAILURE:
                pose = kernel.pose(q, frame)  # the lean call: one configuration, one frame
                if pose is not None and route.stands(pose.status, q, on_failure):
                    return pose.value
            names: list[str] | None = [frame]
        else:
            names = None if frames is None else list(frames)
        kernel = route.backend()
        target = None if out is None else self._poses_out(out, q, names, frame is not None)
        answer = None
        if kernel is not None and on_failure in ON_FAILURE:
            answer = kernel.fk(q, names, target)
        if answer is not None and route.stands(answer.status, q, on_failure):
            T, one = answer.poses, answer.single
            if frame is not None:
                return T[0] if one else T[:, 0]
            return {name: T[k] if one else T[:, k] for k, name in enumerate(answer.frames)}
        Q, single = route.batch(q)
        poses = route.on_numpy(Q, lambda: self.kinematics.fk(Q, names, on_failure))
        if target is not None:
            for k, T in enumerate(poses.values()):
                target[:, k] = T
            poses = {name: target[:, k] for k, name in enumerate(poses)}
        if frame is not None:
            return poses[frame][0] if single else poses[frame]
        return {name: T[0] for name, T in poses.items()} if single else poses

    def _poses_out(
        self, out: Array, q: Array | Iterable[float], names: list[str] | None, one_frame: bool
    ) -> Array:
        """``out`` as the (N, frames, 4, 4) array the backends write, or InputError saying
        what it should be."""
        Q, single = self._batch(q)
        count = len(self.frames if names is None else names)
        shape = (*(() if single else (len(Q),)), *(() if one_frame else (count,)), 4, 4)
        ok = (
            isinstance(out, np.ndarray)
            and out.shape == shape
            and out.dtype == np.float64
            and out.flags.c_contiguous
            and out.flags.writeable
        )
        if not ok:
            found = (
                f"{out.dtype} {out.shape}{'' if out.flags.c_contiguous else ' not contiguous'}"
                f"{'' if out.flags.writeable else ' read-only'}"
                if isinstance(out, np.ndarray)
                else type(out).__name__
            )
            raise InputError(
                f"out must be a writable C-contiguous float64 array of shape {shape}, found {found}"
            )
        return out.reshape(len(Q), count, 4, 4)

    def jacobian(self, q: Array | Iterable[float], frame: str) -> Array:
        """Geometric Jacobian of ``frame``: (6, dof), or (N, 6, dof) for a batch.

        Rows are the frame origin's linear velocity then the angular velocity, both in world
        axes, per unit velocity of each coordinate; closed loops included (their passive
        variables follow the inputs by the implicit function theorem).

        Raises:
            InputError: ``q`` has the wrong shape, or the frame is unknown.
            AssemblyError: a configuration cannot be assembled.
        """
        return self._route.answer(
            lambda kernel: kernel.jacobian(q, frame),
            q,
            "raise",
            lambda Q: self.kinematics.jacobian(Q, frame),
        )

    def mass_matrix(self, q: Array | Iterable[float], payload: Payload = None) -> Array:
        """Joint-space mass matrix (dof, dof), or (N, dof, dof), SI (kg, kg m, kg m²): the
        kinetic energy is ½ q̇ᵀ M q̇ in the coordinates, loops and couplings included (Gᵀ M G);
        ``payload`` ``(kg, frame)`` adds a point mass at a frame of interest (a tool's load).

        Raises:
            InputError: ``q`` has the wrong shape.
            AssemblyError: a loop cannot be assembled at ``q``.
        """
        checked = self._payload(payload)
        return self._route.answer(
            (lambda kernel: kernel.mass_matrix(q)) if payload is None else None,
            q,
            "raise",
            lambda Q: self._dynamics.mass_matrix(Q, checked),
            limits=False,
        )

    def inverse_dynamics(
        self,
        q: Array | Iterable[float],
        qd: Array | Iterable[float],
        qdd: Array | Iterable[float],
        g: Array | Iterable[float] = GRAVITY,
        payload: Payload = None,
    ) -> Array:
        """Generalized forces (dof,) or (N, dof) — N m for revolute, N for prismatic
        coordinates — that move the mechanism with velocities ``qd`` and accelerations ``qdd``
        at ``q``, against gravity ``g`` (m/s², world axes; default 9.81 down the model's z).
        With closed loops these are the forces of the actuated inputs (what their motors must
        give), the passive joints free: Gᵀ τ_tree with the loops' exact Ġ q̇.

        Raises:
            InputError: ``q``, ``qd``, ``qdd`` or ``g`` has the wrong shape.
            AssemblyError: a loop cannot be assembled at ``q``.
        """
        gravity = g if g is GRAVITY else self._gravity(g)
        checked = self._payload(payload)

        def numpy(Q: Array) -> Array:
            Qd, Qdd = self._same_shape(Q, qd, "qd"), self._same_shape(Q, qdd, "qdd")
            return self._dynamics.inverse_dynamics(Q, Qd, Qdd, gravity, checked)

        return self._route.answer(
            (lambda kernel: kernel.inverse_dynamics(q, qd, qdd, gravity))
            if payload is None
            else None,
            q,
            "raise",
            numpy,
            limits=False,
        )

    def gravity(
        self,
        q: Array | Iterable[float],
        g: Array | Iterable[float] = GRAVITY,
        payload: Payload = None,
    ) -> Array:
        """The generalized forces that hold the mechanism still at ``q`` against ``g``."""
        Q, single = self._batch(q)
        zero = np.zeros(self.dof) if single else np.zeros_like(Q)
        return self.inverse_dynamics(q, zero, zero, g, payload)

    def bias(
        self,
        q: Array | Iterable[float],
        qd: Array | Iterable[float],
        g: Array | Iterable[float] = GRAVITY,
        payload: Payload = None,
    ) -> Array:
        """Coriolis, centrifugal and gravity forces at ``q``, ``qd``: τ with no acceleration."""
        Q, single = self._batch(q)
        zero = np.zeros(self.dof) if single else np.zeros_like(Q)
        return self.inverse_dynamics(q, qd, zero, g, payload)

    def forward_dynamics(
        self,
        q: Array | Iterable[float],
        qd: Array | Iterable[float],
        tau: Array | Iterable[float],
        g: Array | Iterable[float] = GRAVITY,
        payload: Payload = None,
    ) -> Array:
        """Accelerations (dof,) or (N, dof) the generalized forces ``tau`` give at ``q``, ``qd``:
        M⁻¹ (τ − bias)."""
        Q, single = self._batch(q)
        Qd, T = self._same_shape(Q, qd, "qd"), self._same_shape(Q, tau, "tau")
        M = np.asarray(self.mass_matrix(Q, payload))
        rhs = T - np.asarray(self.bias(Q, Qd, g, payload))
        qdd = np.asarray(np.linalg.solve(M, rhs[..., None])[..., 0], dtype=float)
        return qdd[0] if single else qdd

    def _same_shape(self, Q: Array, values: Array | Iterable[float], what: str) -> Array:
        """``values`` as a batch shaped like the coordinates ``Q``, or InputError."""
        try:
            V = np.asarray(values, dtype=float)
        except (TypeError, ValueError):
            raise InputError(f"{what} must be numbers, found {shown(values)}") from None
        if (V[None] if V.ndim == 1 else V).shape != Q.shape:
            expected = Q.shape[1:] if len(Q) == 1 else Q.shape
            raise InputError(f"{what} must have the shape of q, {expected}, found {V.shape}")
        return V[None] if V.ndim == 1 else V

    @cached_property
    def _dynamics(self) -> Dynamics:
        return Dynamics(self.kinematics)

    def _payload(self, payload: Payload) -> Payload:
        """``payload`` checked: a finite mass >= 0 kg at a frame the model has."""
        if payload is None:
            return None
        try:
            mass, frame = payload
            mass = float(mass)
        except (TypeError, ValueError):
            raise InputError(f"payload must be (kg, frame), found {shown(payload)}") from None
        if not (np.isfinite(mass) and mass >= 0):
            raise InputError(f"payload mass must be finite and >= 0 kg, found {shown(mass)}")
        if frame not in self.model.frame:
            raise InputError(f"payload frame {shown(frame)} is not a frame of {self.name}")
        return mass, frame

    @staticmethod
    def _gravity(g: Array | Iterable[float]) -> Array:
        vector = np.asarray(g, dtype=float)
        if vector.shape != (3,) or not np.isfinite(vector).all():
            raise InputError(f"g must be a finite 3-vector in m/s^2, found {shown(g)}")
        return vector

    def compile(self) -> None:
        """Use the compiled kernel from now on: loaded from the user cache, or generated and
        compiled into it (about a second, once per model).  fk, jacobian and solve then run
        the model's generated C (:mod:`cad2sim.codegen`) and agree with numpy to 1e-12.

        Raises:
            Cad2SimError: why this model cannot be compiled here (no C compiler, a loop with a
                plugin solver, too many frames), and it stays on numpy.
        """
        self._route.compile()

    @property
    def backend(self) -> Backend | None:
        """The compiled kernel answering for this mechanism, if there is one now."""
        return self._route.kernel

    @property
    def kernel(self) -> str:
        """Which kinematics answer: ``"compiled"`` or ``"numpy"``."""
        return "numpy" if self._route.kernel is None else "compiled"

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
        return self.kinematics.loop(name)

    def loop_solver(self, name: str) -> LoopSolver:
        """The solver of substructure ``name``."""
        return self.kinematics.loop_solver(name)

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
        return self._route.outside_limits(q)

    def _batch(self, q: Array | Iterable[float]) -> tuple[Array, bool]:
        return self._route.batch(q)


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
