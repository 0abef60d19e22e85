"""Numbers as a person reads them, the same in the terminal and in the report.

Values get ``DIGITS`` significant digits, deviations (gaps, angles between axes) ``DEVIATION``.
A magnitude below ``NEGLIGIBLE`` times the model's tolerance of its kind is round-off, not
information (the tolerance says what differences matter), and is shown as 0: no ``7.163e-30``
offsets or ``-2.8e-14 mm`` positions.
"""

from __future__ import annotations

from cad2sim.model.model import Model

DIGITS = 6
DEVIATION = 3
NEGLIGIBLE = 1e-3  # of the model's tolerance


def zero_length(model: Model) -> float:
    """Lengths below this (model units) are shown as 0."""
    return NEGLIGIBLE * model.tolerances.position / model.units.to_m


def zero_angle(model: Model) -> float:
    """Angles below this (model units) are shown as 0."""
    return NEGLIGIBLE * model.tolerances.angle / model.units.to_rad


def zero_of(model: Model, quantity: str) -> float:
    """The zero threshold of a joint-variable quantity (``"length"`` or ``"angle"``)."""
    return zero_length(model) if quantity == "length" else zero_angle(model)


def value_text(value: float, zero: float, digits: int = DIGITS) -> str:
    """``value`` with ``digits`` significant digits, 0 below ``zero``."""
    return "0" if abs(value) < zero else f"{value:.{digits}g}"


def deviation_text(value: float, zero: float) -> str:
    return value_text(value, zero, DEVIATION)


def fixed_text(value: float, zero: float, decimals: int = 6) -> str:
    """``value`` with a fixed number of decimals (table columns), 0 below ``zero`` (no -0)."""
    return f"{0.0 if abs(value) < zero else value:.{decimals}f}"
