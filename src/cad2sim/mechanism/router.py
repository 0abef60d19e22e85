"""Which backend answers a Mechanism's call: the compiled kernel when there is one, numpy else.

One door for every call: :meth:`Router.answer` asks the kernel (looked up in the user cache at
the first call, compiled once numpy has spent about as long as compiling costs: the ski-rental
rule), keeps its answer where it stands, and otherwise runs the numpy reference, timing it for
the rent and warning about coordinates beyond their limits — at most
:data:`WARNINGS_PER_MECHANISM` times, so that a loop of calls is not flooded.
"""

from __future__ import annotations

import sys
import time
import warnings
from collections.abc import Callable, Iterable
from functools import cached_property
from pathlib import Path
from typing import TypeVar

import numpy as np

from cad2sim.ground.errors import Cad2SimError, LimitWarning, SlowPathWarning
from cad2sim.ground.transforms import Array
from cad2sim.kinematics.assembly import ON_FAILURE, OnFailure
from cad2sim.kinematics.backend import FAILED, OUTSIDE, Answer, Backend
from cad2sim.kinematics.model_kinematics import Kinematics
from cad2sim.kinematics.tree import as_batch

WARNINGS_PER_MECHANISM = 3  # limit warnings a Mechanism gives before it falls silent
# Seconds of numpy kinematics after which a Mechanism compiles its kernel (the ski-rental rule:
# compiling costs about as long, so neither a short script nor a long loop pays more than twice
# what the better choice would have cost); a loop the auto solver solves costs a few seconds
# more (tracing its branch, compiling Newton's method with its table: rssr 3.8 s, v4 5 s).
COMPILE_AFTER = 1.0
COMPILE_AFTER_PER_AUTO_LOOP = 3.0
_said_slow: set[str] = set()  # why the compiled path is missing, said once per process
T = TypeVar("T")


class Router:
    """The backends of one model's kinematics and the rule that picks one per call."""

    def __init__(self, kinematics: Kinematics, numpy_only: bool):
        self.numpy = kinematics  # the reference and the fallback
        self.kernel: Backend | None = None  # the compiled backend, once there is one
        self._missing: str | None = "kept on numpy" if numpy_only else None
        self._looked_up = False
        self._numpy_seconds = 0.0
        self._warned: set[str] = set()

    def answer(
        self,
        ask: Callable[[Backend], Answer | None] | None,
        q: Array | Iterable[float],
        on_failure: OnFailure,
        numpy: Callable[[Array], Array],
        limits: bool = True,
    ) -> Array:
        """The kernel's answer to ``ask`` where it stands, else ``numpy`` of the batch of
        ``q``; shaped for one configuration where ``q`` was one."""
        kernel = self.backend() if ask is not None else None
        if kernel is not None and ask is not None and on_failure in ON_FAILURE:
            got = ask(kernel)
            if got is not None and self.stands(got.status, q, on_failure):
                return got.value
        Q, single = self.batch(q)
        value = self.on_numpy(Q, lambda: numpy(Q), limits)
        return value[0] if single else value

    def on_numpy(self, Q: Array, work: Callable[[], T], limits: bool = True) -> T:
        """``work`` on numpy for the batch ``Q``: timed for the rent, its limits warned."""
        start = time.perf_counter()
        if limits:
            self.warn_outside_limits(Q)
        value = work()
        self._numpy_seconds += time.perf_counter() - start
        return value

    def stands(self, status: int, q: Array | Iterable[float], on_failure: OnFailure) -> bool:
        """Whether the kernel's answer stands: its limit bit warns here; a configuration that
        cannot be assembled goes to numpy to be explained when it must raise."""
        if not status:
            return True
        if status & OUTSIDE:
            self.warn_outside_limits(self.batch(q)[0])
        return not (status & FAILED and on_failure == "raise")

    def batch(self, q: Array | Iterable[float]) -> tuple[Array, bool]:
        return as_batch(q, self.numpy.coordinates, "coordinates")

    def backend(self) -> Backend | None:
        """The compiled kernel when it is there: looked up in the cache at the first call, and
        compiled once numpy has taken the rent; None where there is none."""
        if self.kernel is not None or self._missing is not None:
            return self.kernel
        rented_enough = self._numpy_seconds >= self._rent
        if self._looked_up and not rented_enough:
            return None
        from cad2sim.codegen.kernel import KernelUnavailableError, build

        self._looked_up = True
        try:
            self.kernel = build(self.numpy, self.bounds, compile_missing=rented_enough)
        except KernelUnavailableError as error:
            self._missing = str(error)
            if rented_enough and self._missing not in _said_slow:
                _said_slow.add(self._missing)
                warnings.warn(
                    SlowPathWarning(
                        f"{self.numpy.model.name}: the kinematics run on the numpy path, "
                        f"10-100x slower per call than the compiled one: {error}"
                    ),
                    stacklevel=_caller_level(),
                )
        return self.kernel

    def compile(self) -> None:
        """Use the compiled kernel from now on (see :meth:`cad2sim.Mechanism.compile`).

        Raises:
            Cad2SimError: why this model cannot be compiled here.
        """
        from cad2sim.codegen.kernel import KernelUnavailableError, build

        try:
            self.kernel = build(self.numpy, self.bounds)
        except KernelUnavailableError as error:
            raise Cad2SimError(
                f"{self.numpy.model.name}: no compiled kinematics: {error}"
            ) from None
        self._missing = None

    @cached_property
    def _rent(self) -> float:
        """Seconds of numpy worth spending before compiling: about what compiling costs."""
        auto_loops = sum(sub.solver == "auto" for sub in self.numpy.model.substructures)
        return COMPILE_AFTER * (1 + COMPILE_AFTER_PER_AUTO_LOOP * auto_loops)

    @cached_property
    def bounds(self) -> tuple[Array, Array]:
        """The limits widened by round-off (1e-12 relative): what counts as outside."""
        limits = self.numpy.limits
        slack = 1e-12 * np.maximum(1.0, np.abs(limits))
        return limits[:, 0] - slack[:, 0], limits[:, 1] + slack[:, 1]

    def outside_limits(self, q: Array | Iterable[float]) -> str | None:
        """Which coordinates of ``q`` are outside their limits, said in the model's units (the
        farthest value of each); None when all are inside."""
        Q, _ = self.batch(q)
        limits = self.numpy.limits
        lower, upper = limits.T
        slack = 1e-12 * np.maximum(1.0, np.abs(limits))
        below, above = lower - slack[:, 0] > Q, upper + slack[:, 1] < Q
        outside = below | above
        if not outside.any():
            return None
        model = self.numpy.model
        u = model.units
        parts = []
        for column in np.flatnonzero(outside.any(axis=0)):
            v = model.coordinates[column]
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

    def warn_outside_limits(self, Q: Array) -> None:
        """Warn about coordinates outside their limits, pointing at the caller's line: once per
        message, and at most :data:`WARNINGS_PER_MECHANISM` times, so that a loop of calls is
        not flooded."""
        message = self.outside_limits(Q)
        if message is None or message in self._warned:
            return
        self._warned.add(message)
        if len(self._warned) <= WARNINGS_PER_MECHANISM:
            warnings.warn(
                LimitWarning(f"{self.numpy.model.name}: {message}"), stacklevel=_caller_level()
            )


def _caller_level() -> int:
    """The stack level, counted from the function that warns, of the first caller outside
    cad2sim: where a warning about the caller's input should point."""
    package = Path(__file__).resolve().parents[1]
    frame, level = sys._getframe(1), 1
    while frame is not None and Path(frame.f_code.co_filename).resolve().is_relative_to(package):
        frame, level = frame.f_back, level + 1
    return level
