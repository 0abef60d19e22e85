"""Compile a kernel's C into a shared library in the private cache, and check it before loading.

The library is built with the best variant the machine's compiler accepts, tried in order:
SIMD batches for this CPU (``-march=native``: the kernel runs where it is built) with glibc's
vector math (libmvec) and the CPython entry points, then without libmvec, then without the
SIMD batches, then the plain C alone.  A C compiler is never required: without one the
kinematics stay on numpy.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import platform
import secrets
import shlex
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from functools import cache
from pathlib import Path

import numpy as np

from cad2sim.ground.errors import Cad2SimError
from cad2sim.ground.text import inert
from cad2sim.ground.user_cache import owned_file

FLAGS = ("-std=c99", "-O2", "-fno-math-errno", "-fPIC", "-shared")  # errno is never read:
# without it, every sin, atan2 and sqrt is a call the compiler may neither merge nor inline
NATIVE = ("-march=native",)
LANES = ("-DCAD2SIM_LANES",)
LIBMVEC = ("-DCAD2SIM_LIBMVEC", "-lmvec")


class KernelUnavailableError(Cad2SimError):
    """Why a model's kinematics stay on the numpy path."""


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


@cache
def python_flags() -> tuple[str, ...]:
    """Flags that build the CPython entry points: this interpreter's and numpy's headers;
    empty where the interpreter's headers are not installed."""
    include = sysconfig.get_paths().get("include", "")
    if not include or not Path(include, "Python.h").is_file():
        return ()
    return ("-DCAD2SIM_PYTHON", f"-I{include}", f"-I{np.get_include()}")


def variants() -> list[tuple[str, ...]]:
    """The extra flags of each variant, best first."""
    python = python_flags()
    return [
        (*NATIVE, *LANES, *python, *LIBMVEC),
        (*NATIVE, *LANES, *python),
        python,
        (),
    ]


@cache
def signature() -> str:
    """What a built library depends on beyond its source: the flags, the CPU it was tuned for,
    the interpreter and numpy whose headers the entry points use."""
    cpu = platform.processor()
    try:
        with open("/proc/cpuinfo") as info:
            cpu += next((line for line in info if line.startswith(("flags", "Features"))), "")
    except OSError:
        pass
    parts = [*FLAGS, *map(" ".join, variants()), platform.machine(), platform.system(), cpu]
    parts += [sys.implementation.cache_tag or "", np.__version__]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def build_library(files: dict[str, str], library: Path) -> tuple[str, ...]:
    """Compile ``kernel.c`` of ``files`` (name -> text) into ``library``, atomically, with the
    best variant that builds; returns that variant's flags.

    Raises:
        KernelUnavailableError: no compiler, or none of the variants builds.
    """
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
        for name, text in files.items():
            (work / name).write_text(text)
        built = work / "kernel.so"
        for extra in variants():
            failure = _run(command, [*FLAGS, *extra, "-o", str(built), str(work / "kernel.c")])
            if failure is None:
                break
        else:
            raise KernelUnavailableError(f"the C compiler {command[0]} failed: {failure}")
        os.chmod(built, 0o700)
        with open(built, "rb") as handle:
            digest = hashlib.file_digest(handle, "sha256").hexdigest()
        (work / "digest").write_text(digest + "\n")
        try:
            os.replace(built, library)  # atomic: another process sees the whole library or none
            os.replace(work / "digest", digest_file(library))  # then what it was built as
        except OSError as error:  # a folder where the library goes, say
            raise KernelUnavailableError(
                f"cannot put the kernel in place at {library}: {error.strerror or error}"
            ) from None
        return extra
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _run(command: list[str], arguments: list[str]) -> str | None:
    """None when the compiler succeeds, else its first line of complaint."""
    flags = [a for a in arguments if not a.startswith("-l")]
    libraries = [a for a in arguments if a.startswith("-l")]
    try:
        run = subprocess.run(
            [*command, *flags, *libraries, "-lm"], capture_output=True, text=True, timeout=300
        )
    except (OSError, subprocess.TimeoutExpired) as error:
        raise KernelUnavailableError(f"the C compiler {command[0]} did not run: {error}") from None
    if run.returncode == 0:
        return None
    return (run.stderr.strip().splitlines() or ["(no message)"])[0]


def intact(library: Path) -> bool:
    """Whether ``library`` is a regular file of this user's, writable by nobody else, whose
    SHA-256 is the one recorded when cad2sim built it (else it is built again).  A symlink
    planted in its place (or its digest's) is removed, never followed."""
    for path in (library, digest_file(library)):
        if path.is_symlink():
            with contextlib.suppress(OSError):
                path.unlink()
    if not (owned_file(library) and owned_file(digest_file(library))):
        return False
    try:
        recorded = digest_file(library).read_text().strip()
        with open(library, "rb") as handle:
            actual = hashlib.file_digest(handle, "sha256").hexdigest()
    except (OSError, UnicodeDecodeError):
        return False
    return secrets.compare_digest(recorded.encode("utf-8", "surrogateescape"), actual.encode())


def digest_file(library: Path) -> Path:
    return library.with_suffix(".sha256")
