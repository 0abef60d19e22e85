"""Unit tables.  Conversion happens once, when a model is read; everything inside is SI."""

from __future__ import annotations

import math
from dataclasses import dataclass

LENGTH = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254}
ANGLE = {"rad": 1.0, "deg": math.pi / 180.0}
MASS = {"kg": 1.0, "g": 0.001}
KINDS = {"length": LENGTH, "angle": ANGLE, "mass": MASS}
DEFAULTS = {"length": "m", "angle": "rad", "mass": "kg"}


@dataclass(frozen=True)
class Units:
    """The units a model's files are written in, with factors to SI."""

    length: str = "m"
    angle: str = "rad"
    mass: str = "kg"

    @property
    def to_m(self) -> float:
        """Meters per model length unit."""
        return LENGTH[self.length]

    @property
    def to_rad(self) -> float:
        """Radians per model angle unit."""
        return ANGLE[self.angle]

    @property
    def to_kg(self) -> float:
        """Kilograms per model mass unit."""
        return MASS[self.mass]

    def factor(self, quantity: str) -> float:
        """SI factor of a joint-variable quantity: ``"length"`` or ``"angle"``."""
        return self.to_m if quantity == "length" else self.to_rad

    def symbol(self, quantity: str) -> str:
        """The model's unit symbol of a quantity: ``"length"``, ``"angle"`` or ``"mass"``."""
        return str(getattr(self, quantity))

    def as_dict(self) -> dict[str, str]:
        return {"length": self.length, "angle": self.angle, "mass": self.mass}


SI = Units()
