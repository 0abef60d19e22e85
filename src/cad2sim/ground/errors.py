"""One exception hierarchy for everything cad2sim raises on purpose.

``Cad2SimError`` is the root.  ``ModelError`` carries every :class:`Problem` that validation found,
so a user fixes a model in one pass instead of one error at a time.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a model: where it is and what was expected versus found.

    Attributes:
        file: The file the problem is in (as given, usually relative to the model folder).
        where: What inside the file (``"joint 2-3"``, ``"line 4 (F_2_tcp)"``); may be empty.
        message: Expected versus found, in the model's units where numbers are involved.
    """

    file: str
    where: str
    message: str

    def __str__(self) -> str:
        location = f"{self.file}: {self.where}" if self.where else self.file
        return f"{location}: {self.message}"


class Cad2SimError(Exception):
    """Root of every error cad2sim raises deliberately."""


class ModelError(Cad2SimError):
    """A model folder (or in-memory model) is invalid; ``problems`` lists everything found."""

    def __init__(self, problems: Iterable[Problem]):
        self.problems: tuple[Problem, ...] = tuple(problems)
        count = len(self.problems)
        lines = "\n".join(f"  - {p}" for p in self.problems)
        super().__init__(f"{count} problem{'s' if count != 1 else ''} in the model:\n{lines}")


class AssemblyError(Cad2SimError):
    """A configuration cannot be assembled (a closed loop does not close)."""


class InputError(Cad2SimError, ValueError):
    """An API call got arguments that do not fit the model (wrong size of q, unknown frame)."""


class ExportError(Cad2SimError):
    """A model cannot be written in the requested format (or its assets cannot be prepared)."""


class InexpressibleError(ExportError):
    """The format has no way to state part of the model (a loop it cannot close, a joint type
    it lacks): a limit of the format, not a fault of the model."""


class Cad2SimWarning(UserWarning):
    """Root of the warnings cad2sim gives (the CLI prints them as ``warning:`` lines)."""


class LimitWarning(Cad2SimWarning):
    """A configuration is outside the joint limits of the spec (it is computed all the same)."""


class SlowPathWarning(Cad2SimWarning):
    """The compiled kinematics are missing (no C compiler, a model it does not cover): the numpy
    path answers, correctly but slower.  Said once per process and reason."""
