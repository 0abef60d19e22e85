"""LaTeX text helpers: escaping, numbers through siunitx, units, matrices."""

from __future__ import annotations

import numpy as np

from cad2sim.display import DIGITS, value_text
from cad2sim.ground.transforms import Array

_SPECIAL = {
    "\\": r"\textbackslash{}",
    "&": r"\&",
    "%": r"\%",
    "$": r"\$",
    "#": r"\#",
    "_": r"\_",
    "{": r"\{",
    "}": r"\}",
    "~": r"\textasciitilde{}",
    "^": r"\textasciicircum{}",
}
UNITS = {
    "m": r"\metre",
    "cm": r"\centi\metre",
    "mm": r"\milli\metre",
    "in": r"\text{in}",
    "rad": r"\radian",
    "deg": r"\degree",
    "kg": r"\kilogram",
    "g": r"\gram",
}


def escape(text: object) -> str:
    """Text with LaTeX's special characters escaped, for use anywhere in the document."""
    return "".join(_SPECIAL.get(c, c) for c in str(text))


def num(value: float, digits: int = DIGITS, zero: float = 0.0) -> str:
    """A number for siunitx with ``digits`` significant digits, 0 below ``zero`` (round-off in
    the model's terms, see :mod:`cad2sim.display`), no -0."""
    text = value_text(float(value), zero, digits)
    return r"\num{" + ("0" if text in ("-0", "0") else text) + "}"


def unit(symbol: str) -> str:
    return r"\si{" + UNITS.get(symbol, symbol) + "}"


def quantity(value: float, symbol: str, digits: int = DIGITS, zero: float = 0.0) -> str:
    return (
        num(value, digits, zero)[:-1].replace(r"\num{", r"\SI{", 1)
        + "}{"
        + UNITS.get(symbol, symbol)
        + "}"
    )


def identifier(name: str) -> str:
    """A frame or variable name in math mode: F_3_tcp -> F_{3,\\mathrm{tcp}}."""
    head, *parts = name.split("_")
    if not parts:
        return escape(name)
    return (
        f"{escape(head)}_{{"
        + ",".join(p if p.isdigit() else r"\mathrm{" + escape(p) + "}" for p in parts)
        + "}"
    )


def matrix(rows: list[list[str]]) -> str:
    return r"\begin{pmatrix}" + r" \\ ".join(" & ".join(r) for r in rows) + r"\end{pmatrix}"


def pose_matrix(T: Array, digits: int = 4) -> str:
    cells = [
        [f"{v:.{digits}f}" if abs(v) >= 10**-digits else "0" for v in row] for row in np.asarray(T)
    ]
    return matrix(cells)
