"""The compiled kinematics backend: the fast path behind the Mechanism's fk, jacobian, solve and
dynamics (inverse dynamics and mass matrix, where the model's loops have closed forms).

The model's generated C (:mod:`cad2sim.codegen.c_source`), its SIMD walks
(:mod:`cad2sim.codegen.c_walks`) and the glue around them (:mod:`cad2sim.codegen.c_glue`) are
compiled with the system's C compiler (:mod:`cad2sim.codegen.compiler`) into one shared library
in the user cache folder, named by a SHA-256 of what it is generated from.  Batches call it
through ctypes (which lets go of the GIL, so large batches run on every core), LANES
configurations per walk; a single configuration calls the same library as a CPython extension
module (METH_FASTCALL, the array returned as it is made).  A C compiler is never required:
without one, or for a model the generator does not cover (a loop with a plugin solver), the
numpy kinematics run, and are the reference the compiled path is tested against.

Why generated C and not a JIT: the generator already folds the initial traversal into
constants and is tested to 1e-12 against numpy, so the kernel is the same code users compile
themselves; numba would add an LLVM wheel of 100+ MB to the install for a second
implementation of the same traversal.
"""

from __future__ import annotations

import ctypes
import hashlib
import importlib.machinery
import importlib.util
import os
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.codegen import check_size, header, loop_kinds, loop_plans
from cad2sim.codegen.c_dynamics import dynamics_lanes_source, dynamics_supported
from cad2sim.codegen.c_glue import PRELUDE, glue
from cad2sim.codegen.c_source import source
from cad2sim.codegen.c_walks import lanes_source
from cad2sim.codegen.c_writer import number
from cad2sim.codegen.compiler import KernelUnavailableError, build_library, intact, signature
from cad2sim.ground.errors import ExportError
from cad2sim.ground.transforms import Array
from cad2sim.ground.user_cache import UntrustedFolderError, private_folder
from cad2sim.kinematics.backend import Answer, Poses
from cad2sim.kinematics.backend import Q as Coordinates
from cad2sim.kinematics.loops.registry import BUILTIN
from cad2sim.version import __version__

if TYPE_CHECKING:
    from cad2sim.kinematics.model_kinematics import Kinematics

NAME = "cad2sim"  # the prefix of the generated functions inside a kernel
MAX_FRAMES = 1000  # frames generated into a kernel; a larger model stays on numpy
CHUNK = 4096  # configurations per thread below which one thread does a whole batch
EACH, SCRATCH, DIRECT = 0, 1, 2  # batch_fk: each frame's own walk, or one walk for all frames
CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


class Kernel:
    """A model's compiled kinematics: FK, Jacobians and assembly on (N, dof) arrays.

    One frame of one configuration goes through the library's extension module (``pose``,
    ``jacobian``); other single configurations through one thread-local buffer whose address is
    taken once and passed as the only argument to ctypes: reading an array's address, or
    converting each argument, costs more than the kinematics of one configuration.  Batches
    run the SIMD walks where the library has them (:attr:`lanes` configurations at once)."""

    def __init__(
        self,
        library: Path,
        module: str,
        frames: list[str],
        dof: int,
        variables: int,
        solves: bool = True,
    ):
        """``module``: the extension module's name in the library; ``solves``: whether
        :meth:`solve` gives the joint variables as the model's own solvers do (not only the
        same poses)."""
        self.library = library
        self.solves = solves
        self.index = {name: k for k, name in enumerate(frames)}
        self.frames = frames
        self.dof, self.variables = dof, variables
        batch = ctypes.CDLL(str(library))  # lets go of the GIL: batches run on every core
        single = ctypes.PyDLL(str(library))  # keeps it: a microsecond call is cheaper so
        long, pointer, integer = ctypes.c_long, ctypes.c_void_p, ctypes.c_int
        self.lanes = int(batch.lanes())  # configurations per SIMD walk; 0: scalar batches
        prefix = "lanes" if self.lanes else "batch"
        self._fk = getattr(batch, f"{prefix}_fk")
        self._jacobian = getattr(batch, f"{prefix}_jacobian")
        self._solve = batch.batch_solve
        self._fk.argtypes = [long, long, pointer, integer, pointer, integer, pointer, pointer]
        self._jacobian.argtypes = [long, long, pointer, integer, pointer]
        self._solve.argtypes = [long, long, pointer, pointer]
        self._single = (single.single_fk, single.single_jacobian, single.single_solve)
        for function in (self._fk, self._jacobian, self._solve, *self._single):
            function.restype = integer
        self._reach = batch.reach_samples
        self._reach.argtypes = [long, long, pointer, pointer, ctypes.c_double, integer]
        self._reach.argtypes += [pointer, integer, integer, *[pointer] * 4]
        self._reach.restype = None
        self.dynamics = bool(batch.has_dynamics())  # none for models with Newton loops
        if self.dynamics:
            self._inverse_dynamics = (
                batch.lanes_inverse_dynamics if self.lanes else batch.batch_inverse_dynamics
            )
            self._inverse_dynamics.argtypes = [long, long, *[pointer] * 5]
            self._mass_matrix = batch.batch_mass_matrix
            self._mass_matrix.argtypes = [long, long, pointer, pointer]
            for function in (self._inverse_dynamics, self._mass_matrix):
                function.restype = integer
        for function in self._single:
            function.argtypes = [pointer]
        self._selections: dict[tuple[str, ...] | None, tuple[tuple[str, ...], np.ndarray, int]] = {}
        self._local = threading.local()
        self._module = _extension(library, module)
        self._scratch = 16 * len(frames) * max(self.lanes, 1)  # doubles per thread, mode 1

    def fk(
        self, q: Coordinates, frames: list[str] | None, out: Array | None = None
    ) -> Poses | None:
        """Status bits, the frame names and their poses for ``q`` (dof,) or (N, dof): (len,
        4, 4) for one configuration, (N, len, 4, 4) for a batch, and whether it was one; None
        when the kernel cannot answer (an unknown frame, a wrong shape: numpy explains).
        ``out`` (N, len, 4, 4), C-contiguous float64, is written instead of a new array."""
        if self._module is not None and frames is not None and len(frames) == 1 and out is None:
            k = self.index.get(frames[0])
            got = None if k is None else self._module.pose(q, k)
            if got is not None and not isinstance(got, int):  # one configuration, all well
                return Poses(0, (frames[0],), got[None], True)
        Q = _as_floats(q)
        if Q is None:
            return None
        selection = self._selection(frames)
        if selection is None:
            return None
        names, sel, s = selection
        count = len(sel)
        mode = DIRECT if frames is None else (SCRATCH if count > 2 else EACH)
        if Q.shape == (self.dof,):
            w = self._workspace()
            w.q[...] = Q
            if w.selection is not sel:
                w.header[0], w.header[1] = count, mode
                w.sel[:count] = sel
                w.selection, w.poses = sel, w.T[0, :count]
            status = self._single[0](w.address)
            if out is None:
                return Poses(status, names, w.poses.copy(), True)
            out[0] = w.poses
            return Poses(status, names, out[0], True)
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            return None
        Q = np.ascontiguousarray(Q)
        n = len(Q)
        T = np.empty((n, count, 4, 4)) if out is None else out
        q_at, t = _address(Q), _address(T)

        def rows(begin: int, end: int) -> int:
            # one per thread, alive during the call; only mode 1 uses it
            scratch = np.empty(self._scratch if mode == SCRATCH else 1)
            return self._fk(begin, end, q_at, count, s, mode, t, _address(scratch))

        return Poses(_run(rows, n), names, T, False)

    def pose(self, q: Coordinates, frame: str) -> Answer | None:
        """Status bits and the (4, 4) pose of ``frame`` for one configuration ``q``; None
        when the kernel cannot answer."""
        k = self.index.get(frame)
        if k is None:
            return None
        if self._module is not None:
            got = self._module.pose(q, k)  # the array, or the status bits, or None
            if got is not None and not isinstance(got, int):
                return Answer(0, got, True)
        Q = _as_floats(q)
        if Q is None:
            return None
        if Q.shape != (self.dof,):
            return None
        w = self._workspace()
        w.q[...] = Q
        w.header[0], w.header[1], w.sel[0] = 1, EACH, k
        w.selection = None
        status = self._single[0](w.address)
        return Answer(status, w.T[0, 0].copy(), True)

    def jacobian(self, q: Coordinates, frame: str) -> Answer | None:
        """Status bits, the Jacobians of ``frame`` at ``q`` (6, dof) or (N, 6, dof), and
        whether it was one configuration; None when the kernel cannot answer."""
        k = self.index.get(frame)
        if k is None:
            return None
        if self._module is not None:
            got = self._module.jacobian(q, k)  # the array, or the status bits, or None
            if got is not None and not isinstance(got, int):
                return Answer(0, got, True)
        Q = _as_floats(q)
        if Q is None:
            return None
        if Q.shape == (self.dof,):
            w = self._workspace()
            w.q[...] = Q
            w.header[2] = k
            return Answer(self._single[1](w.address), w.J[0].copy(), True)
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            return None
        Q = np.ascontiguousarray(Q)
        J = np.empty((len(Q), 6, self.dof))
        q_at, j = _address(Q), _address(J)
        return Answer(_run(lambda begin, end: self._jacobian(begin, end, q_at, k, j), len(Q)), J)

    def solve(self, q: Coordinates) -> Answer | None:
        """Status bits, the full configuration vectors (variables,) or (N, variables), and
        whether it was one configuration; None when the kernel cannot answer."""
        Q = _as_floats(q)
        if Q is None:
            return None
        if Q.shape == (self.dof,):
            w = self._workspace()
            w.q[...] = Q
            return Answer(self._single[2](w.address), w.V[0].copy(), True)
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            return None
        Q = np.ascontiguousarray(Q)
        V = np.empty((len(Q), self.variables))
        q_at, v = _address(Q), _address(V)
        return Answer(_run(lambda begin, end: self._solve(begin, end, q_at, v), len(Q)), V)

    def inverse_dynamics(
        self, q: Coordinates, qd: Coordinates, qdd: Coordinates, g: Array
    ) -> Answer | None:
        """Status bits, the coordinates' forces (dof,) or (N, dof), and whether it was one
        configuration; None when the kernel cannot answer (no dynamics, unequal shapes)."""
        if not self.dynamics:
            return None
        if self._module is not None:
            got = self._module.inverse_dynamics(q, qd, qdd, g)
            if got is not None and not isinstance(got, int):
                return Answer(0, got, True)
        arrays = [_as_floats(x) for x in (q, qd, qdd)]
        G = _as_floats(g)
        if any(a is None for a in arrays) or G is None or G.shape != (3,):
            return None
        Q, Qd, Qdd = (np.ascontiguousarray(a) for a in arrays)  # type: ignore[arg-type]
        single = Q.shape == (self.dof,)
        if single:
            Q, Qd, Qdd = Q[None], Qd[None], Qdd[None]
        if Q.ndim != 2 or Q.shape[1] != self.dof or not Q.shape == Qd.shape == Qdd.shape:
            return None
        G = np.ascontiguousarray(G)
        tau = np.empty_like(Q)
        at = [_address(a) for a in (Q, Qd, Qdd, G, tau)]
        status = _run(lambda begin, end: self._inverse_dynamics(begin, end, *at), len(Q))
        return Answer(status, tau[0] if single else tau, single)

    def mass_matrix(self, q: Coordinates) -> Answer | None:
        """Status bits, the mass matrices (dof, dof) or (N, dof, dof), and whether it was one
        configuration; None when the kernel cannot answer."""
        if not self.dynamics:
            return None
        if self._module is not None:
            got = self._module.mass_matrix(q)
            if got is not None and not isinstance(got, int):
                return Answer(0, got, True)
        Q = _as_floats(q)
        if Q is None:
            return None
        single = Q.shape == (self.dof,)
        Q = np.ascontiguousarray(Q[None] if single else Q)
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            return None
        M = np.empty((len(Q), self.dof, self.dof))
        q_at, m = _address(Q), _address(M)
        status = _run(lambda begin, end: self._mass_matrix(begin, end, q_at, m), len(Q))
        return Answer(status, M[0] if single else M, single)

    def reach_samples(
        self, T: Array, J: Array, voxel: float, rank: int, lookup: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, Array, Array]:
        """Per sample of a workspace map (:mod:`cad2sim.reach.maps`), from poses T (N, 4, 4)
        and Jacobians J (N, 6, dof) of one frame: voxel ids, approach-direction bins (through
        ``lookup``, a (rows, cols) table), manipulability and inverse condition over ``rank``."""
        T, J = np.ascontiguousarray(T), np.ascontiguousarray(J)
        table = np.ascontiguousarray(lookup, dtype=np.int64)
        n = len(T)
        ids, bins = np.empty(n, dtype=np.int64), np.empty(n, dtype=np.int64)
        manipulability, inverse_condition = np.empty(n), np.empty(n)
        at = [_address(a) for a in (T, J)]
        out = [_address(a) for a in (ids, bins, manipulability, inverse_condition)]
        rows, cols = table.shape

        def part(begin: int, end: int) -> int:
            self._reach(begin, end, *at, voxel, rank, _address(table), rows, cols, *out)
            return 0

        _run(part, n)
        return ids, bins, manipulability, inverse_condition

    def _selection(
        self, frames: list[str] | None
    ) -> tuple[tuple[str, ...], np.ndarray, int] | None:
        """The frame names, their indices and the indices' address, remembered per frame
        list; None when a frame is unknown."""
        key = None if frames is None else tuple(frames)
        found = self._selections.get(key)
        if found is None:
            names = tuple(self.frames if key is None else key)
            if not all(name in self.index for name in names):
                return None
            sel = np.array([self.index[name] for name in names], dtype=np.intc)
            if len(self._selections) >= 64:
                self._selections.clear()
            found = self._selections[key] = (names, sel, _address(sel))
        return found

    def _workspace(self) -> _Workspace:
        workspace = getattr(self._local, "workspace", None)
        if workspace is None:
            workspace = self._local.workspace = _Workspace(
                len(self.frames), self.dof, self.variables
            )
        return workspace


class _Workspace:
    """One thread's buffer for a single configuration, laid out as the C ``single_*`` functions
    read it: header (frame count, all-frames flag, Jacobian frame), sel, q, T, J, V, scratch."""

    def __init__(self, frames: int, dof: int, variables: int):
        sizes = [3, frames, dof, 16 * frames, 6 * dof, variables, 16 * frames]
        self.buffer = np.zeros(sum(sizes))
        header, sel, q, T, J, V, _ = np.split(self.buffer, np.cumsum(sizes)[:-1])
        self.header, self.sel, self.q, self.Q = header, sel, q, q[None]
        self.T, self.J, self.V = T.reshape(1, frames, 4, 4), J.reshape(1, 6, dof), V[None]
        self.selection: np.ndarray | None = None  # the frame selection the header holds
        self.poses = self.T[0]  # where the selection's poses land
        self.address = _address(self.buffer)


def build(
    kin: Kinematics, bounds: tuple[Array, Array], compile_missing: bool = True
) -> Kernel | None:
    """The compiled kernel of ``kin``: loaded from the cache, or compiled into it; None when it
    is not cached and ``compile_missing`` is false.  ``bounds`` are the lower and upper values
    of each coordinate that count as inside its limits.

    Raises:
        KernelUnavailableError: the model cannot be generated, or there is no working compiler.
    """
    model = kin.model
    if len(model.frames) > MAX_FRAMES:
        raise KernelUnavailableError(
            f"{len(model.frames)} frames, more than the {MAX_FRAMES} the compiled path generates"
        )
    try:
        check_size(kin, kin.frames)
    except ExportError as error:
        raise KernelUnavailableError(str(error)) from None

    for sub in model.substructures:
        if sub.solver_class not in BUILTIN.values():
            raise KernelUnavailableError(
                f"substructure {sub.name} has its own solver ({sub.solver_label}), which only "
                f"Python runs"
            )
    try:
        kinds = loop_kinds(kin)
    except ExportError as error:
        raise KernelUnavailableError(str(error)) from None
    frames = kin.frames
    try:
        folder = private_folder("kernels")
    except UntrustedFolderError as error:
        raise KernelUnavailableError(f"{error}: no library is loaded from it") from None
    module = f"kernel_{_fingerprint(kin, bounds)[:32]}"
    library = folder / f"{module}.so"
    if not intact(library):
        if not compile_missing:
            return None
        plans = loop_plans(kin)
        lanes = lanes_source(kin, frames, plans)
        limits = _c_array(bounds[0]), _c_array(bounds[1])
        dynamics = dynamics_supported(kin, plans)
        if dynamics:  # the SIMD batch of inverse dynamics, after the lanes walks (gather)
            lanes += "\n" + dynamics_lanes_source(kin, plans)
        text = PRELUDE + source(kin, frames, NAME, plans) + glue(*limits, lanes, module, dynamics)
        build_library(
            {f"{NAME}_kinematics.h": header(kin, frames, NAME), "kernel.c": text}, library
        )
    # The auto solver gives passive angles continuous along the branch it traced from the CAD
    # pose, the closed forms give them in [-pi, pi): poses and Jacobians agree, the variables
    # may differ by turns, so solve() stays on numpy for an auto loop with a closed form
    # (Newton in the C follows the branch as numpy does).
    solves = all(
        sub.solver_class is not BUILTIN["auto"] or kinds[sub.name] == "newton"
        for sub in model.substructures
    )
    try:
        return Kernel(library, module, frames, kin.dof, len(model.variables), solves)
    except (OSError, AttributeError) as error:  # not a library, or one without our functions
        raise KernelUnavailableError(
            f"the cached kernel {library} cannot be loaded: {error}"
        ) from None


def _fingerprint(kin: Kinematics, bounds: tuple[Array, Array]) -> str:
    """SHA-256 of everything the kernel is generated from: the model's frames, joints, tree,
    substructures, limits and inertials, the generator's own source, the compiler flags, the
    CPU and the interpreter (:func:`~cad2sim.codegen.compiler.signature`).  Cheaper than
    generating the source (a cache hit costs a millisecond, not the generation)."""
    model = kin.model
    digest = hashlib.sha256()
    for part in (_generator_digest(), signature()):
        digest.update(part.encode() + b"\0")
    digest.update(repr((model.tree, model.tolerances, kin.coordinates)).encode())
    for joint in model.joints:
        digest.update(repr((joint.key, joint.type, sorted(joint.parameters.items()))).encode())
    for sub in model.substructures:
        fields = (sub.name, sub.joints, sub.cut_joints, sub.inputs, sub.passive, sub.idle)
        digest.update(repr((*fields, sub.root, sub.solver_label)).encode())
    for frame in model.frames:
        digest.update(f"{frame.name}:{frame.link}".encode())
        digest.update(np.ascontiguousarray(frame.pose, dtype=float).tobytes())
    for link, inertial in sorted(model.inertials.items()):  # the dynamics' constants
        digest.update(repr((link, inertial.mass)).encode())
        for values in (inertial.com, inertial.inertia):
            digest.update(np.ascontiguousarray(values, dtype=float).tobytes())
    for values in bounds:
        digest.update(np.ascontiguousarray(values, dtype=float).tobytes())
    return digest.hexdigest()


@cache
def _generator_digest() -> str:
    """SHA-256 of the code that writes a kernel and of the kinematics it folds in."""
    package = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256(__version__.encode())
    for folder in ("codegen", "kinematics", "model"):
        for path in sorted((package / folder).rglob("*.py")):
            digest.update(path.read_bytes())
    return digest.hexdigest()


def _as_floats(q: Coordinates) -> Array | None:
    """``q`` as a float array; None when it is not numbers (numpy's path says what it is)."""
    try:
        return np.asarray(q, dtype=float)
    except (TypeError, ValueError):
        return None


def _extension(library: Path, module: str) -> ModuleType | None:
    """The library's CPython entry points, or None where it was built without them."""
    if not hasattr(ctypes.PyDLL(str(library)), f"PyInit_{module}"):
        return None
    loader = importlib.machinery.ExtensionFileLoader(module, str(library))
    spec = importlib.util.spec_from_file_location(module, library, loader=loader)
    if spec is None:
        return None
    extension = importlib.util.module_from_spec(spec)
    loader.exec_module(extension)
    return extension


def _c_array(values: Array) -> str:
    return ", ".join(
        number(v) if np.isfinite(v) else ("-INFINITY" if v < 0 else "INFINITY") for v in values
    )


def _address(array: np.ndarray) -> int:
    return int(array.__array_interface__["data"][0])


def _run(rows: Callable[[int, int], int], n: int) -> int:
    """``rows(begin, end)`` over 0..n, split across the cores when the batch is large."""
    threads = min(CORES, n // CHUNK)
    if threads <= 1:
        return rows(0, n)
    edges = np.linspace(0, n, threads + 1).astype(int)
    status = 0
    for part in _pool().map(rows, edges[:-1], edges[1:]):
        status |= part
    return status


@cache
def _pool() -> ThreadPoolExecutor:
    return ThreadPoolExecutor(max_workers=CORES, thread_name_prefix="cad2sim")
