"""A small symbolic expression type for the closed-form loop solutions.

The closed forms (four-bar, slider-crank) are compositions of +, -, *, /, sqrt, atan2, cos and
sin of the input.  Written with :class:`Expr` they evaluate numerically like numpy arrays and also
print as formulas (fparser syntax, as OpenRAVE's mimic equations want them), with their exact
derivative by the chain rule, so a format can carry the exact solution and its velocity equation.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

DIGITS = 17  # constants printed exactly (float round-trip)


@dataclass(frozen=True)
class Expr:
    """An expression of one input variable ``u``: an operator and its operands."""

    op: str  # "const", "u", "+", "-", "*", "/", "neg", "sqrt", "atan2", "cos", "sin"
    args: tuple[Expr, ...] = ()
    value: float = 0.0

    # --- construction ---------------------------------------------------------------------
    def __add__(self, other: Expr | float) -> Expr:
        other = lift(other)
        if self.is_zero:
            return other
        return self if other.is_zero else Expr("+", (self, other))

    __radd__ = __add__

    def __sub__(self, other: Expr | float) -> Expr:
        other = lift(other)
        return self if other.is_zero else Expr("-", (self, other))

    def __rsub__(self, other: float) -> Expr:
        return lift(other) - self

    def __mul__(self, other: Expr | float) -> Expr:
        other = lift(other)
        if self.is_zero or other.is_zero:
            return const(0.0)
        if self.is_one:
            return other
        return self if other.is_one else Expr("*", (self, other))

    __rmul__ = __mul__

    def __truediv__(self, other: Expr | float) -> Expr:
        other = lift(other)
        if self.is_zero:
            return const(0.0)
        return self if other.is_one else Expr("/", (self, other))

    def __rtruediv__(self, other: float) -> Expr:
        return lift(other) / self

    def __neg__(self) -> Expr:
        return const(-self.value) if self.op == "const" else Expr("neg", (self,))

    @property
    def is_zero(self) -> bool:
        return self.op == "const" and self.value == 0.0

    @property
    def is_one(self) -> bool:
        return self.op == "const" and self.value == 1.0

    # --- meaning --------------------------------------------------------------------------
    def derivative(self) -> Expr:
        """d/du by the chain rule."""
        op, a = self.op, self.args
        if op == "const":
            return const(0.0)
        if op == "u":
            return const(1.0)
        if op == "+":
            return a[0].derivative() + a[1].derivative()
        if op == "-":
            return a[0].derivative() - a[1].derivative()
        if op == "*":
            return a[0].derivative() * a[1] + a[0] * a[1].derivative()
        if op == "/":
            return (a[0].derivative() * a[1] - a[0] * a[1].derivative()) / (a[1] * a[1])
        if op == "neg":
            return -a[0].derivative()
        if op == "sqrt":
            return a[0].derivative() / (2.0 * self)
        if op == "atan2":  # atan2(y, x)
            y, x = a
            return (x * y.derivative() - y * x.derivative()) / (x * x + y * y)
        if op == "cos":
            return -sin(a[0]) * a[0].derivative()
        if op == "sin":
            return cos(a[0]) * a[0].derivative()
        raise ValueError(op)

    def text(self, name: str) -> str:
        """The expression in fparser syntax with the input written as ``name``."""
        op, a = self.op, self.args
        if op == "const":
            return f"({self.value:.{DIGITS}g})" if self.value < 0 else f"{self.value:.{DIGITS}g}"
        if op == "u":
            return name
        if op in ("+", "-", "*", "/"):
            return f"({a[0].text(name)}{op}{a[1].text(name)})"
        if op == "neg":
            return f"(-{a[0].text(name)})"
        return f"{op}({', '.join(x.text(name) for x in a)})"

    def __call__(self, u: float) -> float:
        op, a = self.op, self.args
        if op == "const":
            return self.value
        if op == "u":
            return u
        values = [x(u) for x in a]
        functions: dict[str, Callable[..., float]] = {
            "+": lambda p, q: p + q,
            "-": lambda p, q: p - q,
            "*": lambda p, q: p * q,
            "/": lambda p, q: p / q,
            "neg": lambda p: -p,
            "sqrt": math.sqrt,
            "atan2": math.atan2,
            "cos": math.cos,
            "sin": math.sin,
        }
        return functions[op](*values)


def const(value: float) -> Expr:
    return Expr("const", value=float(value))


def lift(value: Expr | float) -> Expr:
    return value if isinstance(value, Expr) else const(value)


def variable() -> Expr:
    return Expr("u")


def sqrt(x: Expr) -> Expr:
    return Expr("sqrt", (x,))


def atan2(y: Expr, x: Expr) -> Expr:
    return Expr("atan2", (y, x))


def cos(x: Expr) -> Expr:
    return Expr("cos", (x,))


def sin(x: Expr) -> Expr:
    return Expr("sin", (x,))
