"""Checked conversion of raw values (from YAML, Python specs or CSV cells) into floats.

Each helper appends a :class:`Problem` and returns ``None`` instead of raising, so that one pass
over a file reports everything wrong with it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from cad2sim.ground.errors import Problem
from cad2sim.ground.text import shown


class Reporter:
    """Collects problems for one file."""

    def __init__(self, file: str):
        self.file = file
        self.problems: list[Problem] = []

    def add(self, where: str, message: str) -> None:
        self.problems.append(Problem(self.file, where, message))

    def number(self, value: object, where: str, what: str) -> float | None:
        """``value`` as a finite float, or a problem naming ``what`` was expected."""
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.add(where, f"{what} must be a number, found {shown(value)}")
            return None
        try:
            number = float(value)
        except OverflowError:
            self.add(where, f"{what} is too large for a number, found {shown(value)}")
            return None
        if not math.isfinite(number):
            self.add(where, f"{what} must be finite, found {shown(value)}")
            return None
        return number

    def link(self, value: object, by_name: Mapping[str, int], where: str, what: str) -> int | None:
        """A link given by number or name, as its number; ``true`` is no link (booleans are
        ints in Python, so ``True == 1`` would silently mean the base)."""
        if isinstance(value, str) and value in by_name:
            return by_name[value]
        if isinstance(value, int) and not isinstance(value, bool) and value in by_name.values():
            return value
        self.add(where, f"{what} must be a link (number or name), found {shown(value)}")
        return None

    def vector(self, value: object, size: int, where: str, what: str) -> list[float] | None:
        """``value`` as a list of ``size`` finite floats."""
        if not isinstance(value, list | tuple) or len(value) != size:
            self.add(where, f"{what} must be a list of {size} numbers, found {shown(value)}")
            return None
        numbers = [self.number(v, where, f"{what}[{n}]") for n, v in enumerate(value)]
        return None if any(v is None for v in numbers) else [float(v) for v in numbers]  # type: ignore[arg-type]

    def unknown_keys(self, mapping: dict, allowed: tuple[str, ...], where: str) -> None:
        for key in mapping:
            if key not in allowed:
                self.add(
                    where, f"unknown field {shown(key)}; expected one of: {', '.join(allowed)}"
                )
