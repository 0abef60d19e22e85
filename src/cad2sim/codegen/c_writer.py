"""The statement writer the C generators share: numbers as C literals, 3x4 poses as 12
doubles (row-major), a fresh name per value."""

from __future__ import annotations

import numpy as np

from cad2sim.model.joints import ROTATION_PLANE


def number(value: float) -> str:
    return repr(float(value)) if value == value else "NAN"


class Writer:
    """Emits the statements of one traversal: 3x4 poses as 12 doubles, row-major."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.count = 0

    def fresh(self) -> str:
        self.count += 1
        return f"p{self.count}"

    def times_constant(self, P: str | None, K: np.ndarray) -> str:
        """A new pose P · K (K constant 4x4), or K itself for the base (P None)."""
        out = self.fresh()
        cells = []
        for r in range(3):
            for c in range(4):
                if P is None:
                    cells.append(number(K[r, c]))
                    continue
                terms = []
                for k in range(4):
                    factor = K[k, c] if k < 3 else (1.0 if c == 3 else 0.0)
                    if factor == 0.0:
                        continue
                    cell = f"{P}[{4 * r + k}]"
                    terms.append(cell if factor == 1.0 else f"{number(factor)} * {cell}")
                cells.append(" + ".join(terms) if terms else "0.0")
        self.lines.append(f"    double {out}[12] = {{{', '.join(cells)}}};")
        return out

    def rotate(self, P: str, axis: int, angle: str) -> None:
        a, b = ROTATION_PLANE[axis]
        c, s = self.fresh(), self.fresh()
        self.lines.append(f"    const double {c} = cos({angle}), {s} = sin({angle});")
        for r in range(3):
            ia, ib = 4 * r + a, 4 * r + b
            self.lines.append(
                f"    {{ const double a = {P}[{ia}], b = {P}[{ib}]; "
                f"{P}[{ia}] = {c} * a + {s} * b; {P}[{ib}] = {c} * b - {s} * a; }}"
            )

    def translate(self, P: str, axis: int, value: str) -> None:
        for r in range(3):
            self.lines.append(f"    {P}[{4 * r + 3}] += {value} * {P}[{4 * r + axis}];")
