"""A small symbolic expression type for the closed-form loop solutions.

The closed forms (four-bar, slider-crank) are compositions of +, -, *, /, sqrt, acos, atan2,
cos and sin of the input; operations on constants are folded as the expression is built.  An
:class:`Expr` evaluates like a numpy expression and also prints as a formula (fparser syntax, as
OpenRAVE's mimic equations want them), with its exact derivative — by the chain rule, or in the
shorter form a node's builder knows — so a format can carry the exact solution and its velocity.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

DIGITS = 15  # significant digits of printed constants: 1e-15 relative, beyond any use


@dataclass(frozen=True)
class Expr:
    """An expression of one input variable ``u``: an operator and its operands."""

    op: str  # "const", "u", "+", "-", "*", "/", "neg", "sqrt", "acos", "atan2", "cos", "sin"
    args: tuple[Expr, ...] = ()
    value: float = 0.0
    # the derivative in a shorter form than the chain rule gives, where the builder knows one
    slope: Expr | None = field(default=None, compare=False)

    # --- construction ---------------------------------------------------------------------
    def __add__(self, other: Expr | float) -> Expr:
        other = lift(other)
        if self.op == other.op == "const":
            return const(self.value + other.value)
        if self.is_zero:
            return other
        return self if other.is_zero else Expr("+", (self, other))

    __radd__ = __add__

    def __sub__(self, other: Expr | float) -> Expr:
        other = lift(other)
        if self.op == other.op == "const":
            return const(self.value - other.value)
        if self.is_zero:
            return -other
        return self if other.is_zero else Expr("-", (self, other))

    def __rsub__(self, other: float) -> Expr:
        return lift(other) - self

    def __mul__(self, other: Expr | float) -> Expr:
        other = lift(other)
        if self.op == other.op == "const":
            return const(self.value * other.value)
        if self.is_zero or other.is_zero:
            return const(0.0)
        if self.is_one:
            return other
        if other.op == "const" and other.value == -1.0:
            return -self
        if self.op == "const" and self.value == -1.0:
            return -other
        return self if other.is_one else Expr("*", (self, other))

    __rmul__ = __mul__

    def __truediv__(self, other: Expr | float) -> Expr:
        other = lift(other)
        if self.op == other.op == "const":
            return const(self.value / other.value)
        if self.is_zero:
            return const(0.0)
        return self if other.is_one else Expr("/", (self, other))

    def __rtruediv__(self, other: float) -> Expr:
        return lift(other) / self

    def __neg__(self) -> Expr:
        if self.op == "neg":
            return self.args[0]
        return const(-self.value) if self.op == "const" else Expr("neg", (self,))

    @property
    def is_zero(self) -> bool:
        return self.op == "const" and self.value == 0.0

    @property
    def is_one(self) -> bool:
        return self.op == "const" and self.value == 1.0

    # --- meaning --------------------------------------------------------------------------
    def derivative(self) -> Expr:
        """d/du: the node's own ``slope`` where it has one, else by the chain rule."""
        if self.slope is not None:
            return self.slope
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
        if op == "acos":
            return -a[0].derivative() / sqrt(1.0 - a[0] * a[0])
        if op == "atan2":  # atan2(y, x)
            y, x = a
            return (x * y.derivative() - y * x.derivative()) / (x * x + y * y)
        if op == "cos":
            return -sin(a[0]) * a[0].derivative()
        if op == "sin":
            return cos(a[0]) * a[0].derivative()
        raise ValueError(op)

    def text(self, name: str, calls: Mapping[str, str] | None = None) -> str:
        """The expression in fparser syntax (and C's) with the input written as ``name``;
        ``calls`` renames functions (``{"sin": "SIN"}`` for the SIMD walks)."""
        op, a = self.op, self.args
        if op == "const":
            return f"({self.value:.{DIGITS}g})" if self.value < 0 else f"{self.value:.{DIGITS}g}"
        if op == "u":
            return name
        if op in ("+", "-") and a[1].op == "const" and a[1].value < 0:  # a+(-2) as a-2
            flipped = "-" if op == "+" else "+"
            return f"({a[0].text(name, calls)}{flipped}{-a[1].value:.{DIGITS}g})"
        if op in ("+", "-", "*", "/"):
            return f"({a[0].text(name, calls)}{op}{a[1].text(name, calls)})"
        if op == "neg":
            return f"(-{a[0].text(name, calls)})"
        function = op if calls is None else calls.get(op, op)
        return f"{function}({', '.join(x.text(name, calls) for x in a)})"

    def __call__(self, u: Any) -> Any:
        """The value at ``u`` (a number or a numpy array)."""
        op, a = self.op, self.args
        if op == "const":
            return self.value
        if op == "u":
            return u
        return FUNCTIONS[op](*(x(u) for x in a))


FUNCTIONS: dict[str, Callable[..., Any]] = {
    "+": np.add,
    "-": np.subtract,
    "*": np.multiply,
    "/": np.divide,
    "neg": np.negative,
    "sqrt": np.sqrt,
    "acos": np.arccos,
    "atan2": np.arctan2,
    "cos": np.cos,
    "sin": np.sin,
}


def const(value: float) -> Expr:
    return Expr("const", value=float(value))


def lift(value: Expr | float) -> Expr:
    return value if isinstance(value, Expr) else const(value)


def variable() -> Expr:
    return Expr("u")


def sqrt(x: Expr) -> Expr:
    return Expr("sqrt", (x,))


def acos(x: Expr) -> Expr:
    return Expr("acos", (x,))


def atan2(y: Expr, x: Expr, squared: Expr | None = None) -> Expr:
    """atan2(y, x); ``squared`` = x² + y² in a shorter form, for the derivative."""
    if squared is None:
        return Expr("atan2", (y, x))
    slope = (x * y.derivative() - y * x.derivative()) / squared
    return Expr("atan2", (y, x), slope=slope)


def corner_angle(squared: Expr, near: float, far: float) -> Expr:
    """The law of cosines: the angle at a triangle's corner O between its sides to the second
    corner (squared length ``squared``) and to the third (length ``near``), the third being
    ``far`` from the second; its derivative written compactly,
    d/du = -squared' (squared - k) / (2 squared sqrt(4 near² squared - (squared + k)²)),
    k = near² - far²."""
    k = near * near - far * far
    angle = acos((squared + k) / (2.0 * near * sqrt(squared)))
    slope = (
        -squared.derivative()
        * (squared - k)
        / (2.0 * squared * sqrt(4.0 * near * near * squared - (squared + k) * (squared + k)))
    )
    return Expr(angle.op, angle.args, slope=slope)


def cos(x: Expr) -> Expr:
    return Expr("cos", (x,))


def sin(x: Expr) -> Expr:
    return Expr("sin", (x,))
