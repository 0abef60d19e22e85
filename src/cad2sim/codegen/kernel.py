"""The compiled kinematics backend: the fast path behind the Mechanism's fk, jacobian and solve.

The model's generated C (:mod:`cad2sim.codegen.c_source`) plus a few batch loops is compiled with
the system's C compiler into a shared library in the user cache folder, named by a SHA-256 of
its source, and called through ctypes (which lets go of the GIL, so large batches run on every
core).  A C compiler is never required: without one, or for a model the generator does not
cover (a loop with a plugin solver), the numpy kinematics run, and are the reference the
compiled path is tested against.

Why generated C and not a JIT: the generator already folds the initial traversal into
constants and is tested to 1e-12 against numpy, so the kernel is the same code users compile
themselves; numba would add an LLVM wheel of 100+ MB to the install for a second
implementation of the same traversal.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
import secrets
import shlex
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.codegen import check_size, header, loop_kinds, loop_plans
from cad2sim.codegen.c_source import source
from cad2sim.codegen.c_writer import number
from cad2sim.errors import Cad2SimError, ExportError
from cad2sim.kinematics.backend import Q as Coordinates
from cad2sim.kinematics.loops.registry import BUILTIN
from cad2sim.text import inert
from cad2sim.transforms import Array
from cad2sim.user_cache import UntrustedFolderError, owned_file, private_folder
from cad2sim.version import __version__

if TYPE_CHECKING:
    from cad2sim.kinematics.model_kinematics import Kinematics

NAME = "cad2sim"  # the prefix of the generated functions inside a kernel
MAX_FRAMES = 1000  # frames generated into a kernel; a larger model stays on numpy
FLAGS = ("-std=c99", "-O2", "-fPIC", "-shared")
CHUNK = 4096  # configurations per thread below which one thread does a whole batch
EACH, SCRATCH, DIRECT = 0, 1, 2  # batch_fk: each frame's own walk, or one walk for all frames
CORES = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1

# The batch loops, compiled with the generated source: rows begin..end of an (n, DOF) batch.
GLUE = """
#include <stddef.h>
static const double LOWER[CAD2SIM_DOF] = {%(lower)s};
static const double UPPER[CAD2SIM_DOF] = {%(upper)s};

static int outside(const double q[]) {
    for (int i = 0; i < CAD2SIM_DOF; ++i)
        if (q[i] < LOWER[i] || q[i] > UPPER[i]) return 1;
    return 0;
}

/* Poses of the frames sel[0..nsel) into T (n, nsel, 16): mode 0 walks to each frame, mode 1
   walks once for all frames and picks, mode 2 (sel is every frame in order) writes them all. */
int batch_fk(long begin, long end, const double *Q, int nsel, const int *sel, int mode,
             double *T, double (*scratch)[16]) {
    int status = 0;
    for (long i = begin; i < end; ++i) {
        const double *q = Q + (size_t)i * CAD2SIM_DOF;
        double *out = T + (size_t)i * nsel * 16;
        if (outside(q)) status |= 1;
        if (mode == 2) {
            if (cad2sim_fk(q, (double (*)[16])out)) status |= 2;
        } else if (mode == 1) {
            if (cad2sim_fk(q, scratch)) status |= 2;
            for (int s = 0; s < nsel; ++s)
                memcpy(out + 16 * s, scratch[sel[s]], 16 * sizeof(double));
        } else {
            for (int s = 0; s < nsel; ++s)
                if (cad2sim_fk_frame(q, sel[s], out + 16 * s)) status |= 2;
        }
    }
    return status;
}

/* Jacobians of one frame into J (n, 6, DOF). */
int batch_jacobian(long begin, long end, const double *Q, int frame, double *J) {
    int status = 0;
    for (long i = begin; i < end; ++i) {
        const double *q = Q + (size_t)i * CAD2SIM_DOF;
        if (outside(q)) status |= 1;
        if (cad2sim_jacobian(q, frame, J + (size_t)i * 6 * CAD2SIM_DOF)) status |= 2;
    }
    return status;
}

/* Every joint variable into V (n, NV); a loop that cannot be assembled leaves its own NaN. */
int batch_solve(long begin, long end, const double *Q, double *V) {
    int status = 0;
    double dv[NV * DV];
    for (long i = begin; i < end; ++i) {
        const double *q = Q + (size_t)i * CAD2SIM_DOF;
        if (outside(q)) status |= 1;
        if (assemble(q, V + (size_t)i * NV, dv)) status |= 2;
    }
    return status;
}

/* One configuration, all in one buffer W (the Workspace of kernel.py), so that a call from
   Python passes one argument: W[0] the frame count, W[1] the all-frames flag, W[2] the
   Jacobian's frame, then sel[NFRAMES], q[DOF], T[NFRAMES][16], J[6 * DOF], V[NV] and
   scratch[NFRAMES][16]. */
#define W_SEL 3
#define W_Q (W_SEL + CAD2SIM_NFRAMES)
#define W_T (W_Q + CAD2SIM_DOF)
#define W_J (W_T + 16 * CAD2SIM_NFRAMES)
#define W_V (W_J + 6 * CAD2SIM_DOF)
#define W_SCRATCH (W_V + NV)

int single_fk(double *W) {
    int count = (int)W[0], sel[CAD2SIM_NFRAMES];
    for (int s = 0; s < count; ++s) sel[s] = (int)W[W_SEL + s];
    return batch_fk(0, 1, W + W_Q, count, sel, (int)W[1], W + W_T,
                    (double (*)[16])(W + W_SCRATCH));
}

int single_jacobian(double *W) {
    return batch_jacobian(0, 1, W + W_Q, (int)W[2], W + W_J);
}

int single_solve(double *W) {
    return batch_solve(0, 1, W + W_Q, W + W_V);
}
"""


class KernelUnavailableError(Cad2SimError):
    """Why a model's kinematics stay on the numpy path."""


class Kernel:
    """A model's compiled kinematics: FK, Jacobians and assembly on (N, dof) arrays.

    A single configuration goes through one thread-local buffer whose address is taken once and
    passed as the only argument: reading an array's address, or converting each argument, costs
    more than the kinematics of one configuration."""

    def __init__(
        self, library: Path, frames: list[str], dof: int, variables: int, solves: bool = True
    ):
        """``solves``: whether :meth:`solve` gives the joint variables as the model's own
        solvers do (not only the same poses)."""
        self.library = library
        self.solves = solves
        self.index = {name: k for k, name in enumerate(frames)}
        self.frames = frames
        self.dof, self.variables = dof, variables
        batch = ctypes.CDLL(str(library))  # lets go of the GIL: batches run on every core
        single = ctypes.PyDLL(str(library))  # keeps it: a microsecond call is cheaper so
        long, pointer, integer = ctypes.c_long, ctypes.c_void_p, ctypes.c_int
        self._fk, self._jacobian = batch.batch_fk, batch.batch_jacobian
        self._solve = batch.batch_solve
        self._fk.argtypes = [long, long, pointer, integer, pointer, integer, pointer, pointer]
        self._jacobian.argtypes = [long, long, pointer, integer, pointer]
        self._solve.argtypes = [long, long, pointer, pointer]
        self._single = (single.single_fk, single.single_jacobian, single.single_solve)
        for function in (self._fk, self._jacobian, self._solve, *self._single):
            function.restype = integer
        for function in self._single:
            function.argtypes = [pointer]
        self._selections: dict[tuple[str, ...] | None, tuple[tuple[str, ...], np.ndarray, int]] = {}
        self._local = threading.local()

    def fk(
        self, q: Coordinates, frames: list[str] | None, out: Array | None = None
    ) -> tuple[int, tuple[str, ...], Array, bool] | None:
        """Status bits, the frame names and their poses for ``q`` (dof,) or (N, dof): (len,
        4, 4) for one configuration, (N, len, 4, 4) for a batch, and whether it was one; None
        when the kernel cannot answer (an unknown frame, a wrong shape: numpy explains).
        ``out`` (N, len, 4, 4), C-contiguous float64, is written instead of a new array."""
        Q = np.asarray(q, dtype=float)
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
                return status, names, w.poses.copy(), True
            out[0] = w.poses
            return status, names, out[0], True
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            return None
        Q = np.ascontiguousarray(Q)
        n = len(Q)
        T = np.empty((n, count, 4, 4)) if out is None else out
        q_at, t = _address(Q), _address(T)

        def rows(begin: int, end: int) -> int:
            scratch = np.empty((len(self.frames), 16))  # one per thread, alive during the call
            return self._fk(begin, end, q_at, count, s, mode, t, _address(scratch))

        return _run(rows, n), names, T, False

    def pose(self, q: Coordinates, frame: str) -> tuple[int, Array] | None:
        """Status bits and the (4, 4) pose of ``frame`` for one configuration ``q``; None
        when the kernel cannot answer."""
        k = self.index.get(frame)
        if k is None:
            return None
        Q = np.asarray(q, dtype=float)
        if Q.shape != (self.dof,):
            return None
        w = self._workspace()
        w.q[...] = Q
        w.header[0], w.header[1], w.sel[0] = 1, EACH, k
        w.selection = None
        status = self._single[0](w.address)
        return status, w.T[0, 0].copy()

    def jacobian(self, q: Coordinates, frame: str) -> tuple[int, Array, bool] | None:
        """Status bits, the Jacobians of ``frame`` at ``q`` (6, dof) or (N, 6, dof), and
        whether it was one configuration; None when the kernel cannot answer."""
        Q = np.asarray(q, dtype=float)
        k = self.index.get(frame)
        if k is None:
            return None
        if Q.shape == (self.dof,):
            w = self._workspace()
            w.q[...] = Q
            w.header[2] = k
            return self._single[1](w.address), w.J[0].copy(), True
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            return None
        Q = np.ascontiguousarray(Q)
        J = np.empty((len(Q), 6, self.dof))
        q_at, j = _address(Q), _address(J)
        return _run(lambda begin, end: self._jacobian(begin, end, q_at, k, j), len(Q)), J, False

    def solve(self, q: Coordinates) -> tuple[int, Array, bool] | None:
        """Status bits, the full configuration vectors (variables,) or (N, variables), and
        whether it was one configuration; None when the kernel cannot answer."""
        Q = np.asarray(q, dtype=float)
        if Q.shape == (self.dof,):
            w = self._workspace()
            w.q[...] = Q
            return self._single[2](w.address), w.V[0].copy(), True
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            return None
        Q = np.ascontiguousarray(Q)
        V = np.empty((len(Q), self.variables))
        q_at, v = _address(Q), _address(V)
        return _run(lambda begin, end: self._solve(begin, end, q_at, v), len(Q)), V, False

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
    library = folder / f"{_fingerprint(kin, bounds)[:32]}.so"
    if not _intact(library):
        if not compile_missing:
            return None
        limits = {"lower": _c_array(bounds[0]), "upper": _c_array(bounds[1])}
        text = source(kin, frames, NAME, loop_plans(kin)) + GLUE % limits
        _compile(header(kin, frames, NAME), text, library)
    # The auto solver gives passive angles continuous along the branch it traced from the CAD
    # pose, the closed forms give them in [-pi, pi): poses and Jacobians agree, the variables
    # may differ by turns, so solve() stays on numpy for an auto loop with a closed form
    # (Newton in the C follows the branch as numpy does).
    solves = all(
        sub.solver_class is not BUILTIN["auto"] or kinds[sub.name] == "newton"
        for sub in model.substructures
    )
    try:
        return Kernel(library, frames, kin.dof, len(model.variables), solves)
    except (OSError, AttributeError) as error:  # not a library, or one without our functions
        raise KernelUnavailableError(
            f"the cached kernel {library} cannot be loaded: {error}"
        ) from None


def _intact(library: Path) -> bool:
    """Whether ``library`` is a regular file of this user's, writable by nobody else, whose
    SHA-256 is the one recorded when cad2sim built it (else it is built again)."""
    if not (owned_file(library) and owned_file(_digest_file(library))):
        return False
    try:
        recorded = _digest_file(library).read_text().strip()
        with open(library, "rb") as handle:
            actual = hashlib.file_digest(handle, "sha256").hexdigest()
    except (OSError, UnicodeDecodeError):
        return False
    return secrets.compare_digest(recorded.encode("utf-8", "surrogateescape"), actual.encode())


def _digest_file(library: Path) -> Path:
    return library.with_suffix(".sha256")


def _fingerprint(kin: Kinematics, bounds: tuple[Array, Array]) -> str:
    """SHA-256 of everything the kernel is generated from: the model's frames, joints, tree,
    substructures and limits, the generator's own source, the flags and the platform.  Cheaper
    than generating the source (a cache hit costs a millisecond, not the generation)."""
    model = kin.model
    digest = hashlib.sha256()
    for part in (_generator_digest(), *FLAGS, platform.machine(), platform.system()):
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


def compiler() -> list[str] | None:
    """The C compiler command: ``$CC``, else cc, gcc or clang on the PATH."""
    if os.environ.get("CC"):
        try:
            return shlex.split(os.environ["CC"])
        except ValueError as error:
            raise KernelUnavailableError(
                f"the environment variable CC={inert(os.environ['CC'])} cannot be read as a "
                f"command: {error}"
            ) from None
    for name in ("cc", "gcc", "clang"):
        found = shutil.which(name)
        if found:
            return [found]
    return None


def _compile(header_text: str, text: str, library: Path) -> None:
    command = compiler()
    if command is None:
        raise KernelUnavailableError("no C compiler found (install gcc, or set CC)")
    try:
        library.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        work = Path(tempfile.mkdtemp(dir=library.parent, prefix=".build-"))
    except OSError as error:
        raise KernelUnavailableError(
            f"cannot write the cache folder {library.parent}: {error}"
        ) from None
    try:
        (work / f"{NAME}_kinematics.h").write_text(header_text)
        (work / "kernel.c").write_text(text)
        built = work / "kernel.so"
        try:
            run = subprocess.run(
                [*command, *FLAGS, "-o", str(built), str(work / "kernel.c"), "-lm"],
                capture_output=True,
                text=True,
                timeout=300,
            )
        except (OSError, subprocess.TimeoutExpired) as error:
            raise KernelUnavailableError(
                f"the C compiler {command[0]} did not run: {error}"
            ) from None
        if run.returncode != 0:
            first = (run.stderr.strip().splitlines() or ["(no message)"])[0]
            raise KernelUnavailableError(f"the C compiler {command[0]} failed: {first}")
        os.chmod(built, 0o700)
        with open(built, "rb") as handle:
            digest = hashlib.file_digest(handle, "sha256").hexdigest()
        (work / "digest").write_text(digest + "\n")
        try:
            os.replace(built, library)  # atomic: another process sees the whole library or none
            os.replace(work / "digest", _digest_file(library))  # then what it was built as
        except OSError as error:  # a folder where the library goes, say
            raise KernelUnavailableError(
                f"cannot put the kernel in place at {library}: {error.strerror or error}"
            ) from None
    finally:
        shutil.rmtree(work, ignore_errors=True)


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
