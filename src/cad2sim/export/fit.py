"""Passive loop variables as explicit functions of their input, for formats with mimic equations.

An exact line where the loop is linear (parallelograms, see :mod:`linear`); the exact closed form
where the loop is a planar four-bar or slider-crank (the built-in solvers' formulas, printed with
their chain-rule derivative); otherwise a fitted expression over the input's reachable range: a
Fourier series when the input turns fully (plus the linear drift of passive angles that turn with
it), a polynomial in the scaled input otherwise.  Each comes with its derivative and its largest
error against cad2sim's solution.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.export.xml import number
from cad2sim.kinematics.loops.closed_form import CLOSED_FORMS
from cad2sim.kinematics.loops.protocol import LoopSetupError
from cad2sim.kinematics.loops.symbolic import Expr, atan2, cos, sin

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism

TARGET = 1e-11  # stop adding terms once the fit is this good (rad or m)
MAX_TERMS = 40
SAMPLES = 2048


@dataclass(frozen=True)
class Follower:
    """A passive variable as ``position(u)`` with ``velocity(u)`` = d position / du."""

    variable: str
    input: str
    position: str  # expression in the placeholder {u}
    velocity: str
    error: float  # largest deviation from cad2sim's solution over the range
    exact: bool
    range: tuple[float, float]


def followers(
    mech: Mechanism, linear: dict[str, tuple[str, float]]
) -> tuple[dict[str, Follower], list[str]]:
    """Every passive variable of a single-input loop as an explicit function, and notes on what
    could not be expressed; ``linear``: the exactly linear ones (:mod:`cad2sim.export.linear`)."""
    out: dict[str, Follower] = {}
    notes: list[str] = []
    for sub in mech.model.substructures:
        if len(sub.inputs) != 1:
            notes.append(
                f"substructure {sub.name} has {len(sub.inputs)} inputs, and a mimic "
                f"equation follows one"
            )
            continue
        (name,) = sub.inputs
        u, full, periodic = _samples(mech, name)
        exact = _closed_form(mech, sub.name)
        for variable in sub.passive:
            if variable in mech.model.cut_joints_variables():
                continue
            if variable in linear:
                factor = linear[variable][1]
                out[variable] = Follower(
                    variable,
                    name,
                    f"{number(factor)}*{{u}}",
                    number(factor),
                    0.0,
                    True,
                    (u[0], u[-1]),
                )
                continue
            x = full[:, mech.variables.index(variable)]
            if variable in exact:
                out[variable] = _exact(variable, name, exact[variable], u, x)
            else:
                out[variable] = (_fourier if periodic else _polynomial)(variable, name, u, x)
    return out, notes


def _closed_form(mech: Mechanism, substructure: str) -> dict[str, Expr]:
    """The passive variables as exact expressions, if the loop is one the closed forms know."""
    loop = mech.loop(substructure).view
    for solver in CLOSED_FORMS:
        try:
            return solver(loop).symbolic()
        except LoopSetupError:
            continue
    return {}


def _exact(variable: str, name: str, expression: Expr, u: np.ndarray, x: np.ndarray) -> Follower:
    """The closed form, giving the joint value cad2sim's solution gives, not the same pose a
    turn away: where the two differ by a constant number of turns over the range, those turns
    are added; where the solution itself wraps into (-π, π] (a joint that turns fully), the
    expression is wrapped the same way, atan2(sin e, cos e), whose derivative is e's."""
    derivative = expression.derivative()
    values = np.broadcast_to(expression(u), u.shape)
    turns = np.round((x - values) / (2 * np.pi))
    if turns.size and np.ptp(turns) == 0 and turns[0] != 0:
        expression = expression + float(turns[0] * 2 * np.pi)
    elif turns.size and np.ptp(turns) != 0:
        expression = atan2(sin(expression), cos(expression))
    values = np.broadcast_to(expression(u), u.shape)
    error = float(np.abs(values - x).max())
    return Follower(
        variable,
        name,
        expression.text("{u}"),
        derivative.text("{u}"),
        error,
        True,
        (float(u[0]), float(u[-1])),
    )


def _samples(mech: Mechanism, name: str) -> tuple[np.ndarray, np.ndarray, bool]:
    """Inputs over the reachable range around the CAD pose, the solution, and whether the input
    turns fully (then the range is one turn)."""
    column = mech.coordinates.index(name)
    lower, upper = mech.limits[column]
    limited = np.isfinite(lower) and np.isfinite(upper)
    u = np.linspace(lower, upper, SAMPLES) if limited else np.linspace(-np.pi, np.pi, SAMPLES)
    q = np.zeros((SAMPLES, mech.dof))
    q[:, column] = u
    full = mech.solve(q, on_failure="nan")
    ok: np.ndarray = np.asarray(np.isfinite(full).all(axis=1))
    if ok.all():
        return (
            u,
            full,
            not limited and mech.model.variables[mech.variables.index(name)].quantity == "angle",
        )
    zero = int(np.argmin(np.abs(u)))
    lo = hi = zero
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    while hi < SAMPLES - 1 and ok[hi + 1]:
        hi += 1
    return u[lo : hi + 1], full[lo : hi + 1], False


def _fourier(variable: str, name: str, u: np.ndarray, x: np.ndarray) -> Follower:
    drift = np.round((x[-1] - x[0]) / (2 * np.pi)) * 2 * np.pi / (u[-1] - u[0])
    rest = x - drift * u
    best = None
    for terms in range(1, MAX_TERMS + 1):
        columns = [np.ones_like(u)]
        for k in range(1, terms + 1):
            columns += [np.cos(k * u), np.sin(k * u)]
        A = np.column_stack(columns)
        coefficients = np.linalg.lstsq(A, rest, rcond=None)[0]
        error = float(np.abs(A @ coefficients - rest).max())
        best = (error, terms, coefficients)
        if error < TARGET:
            break
    assert best is not None
    error, terms, c = best
    position = [f"{number(drift)}*{{u}}", number(c[0])]
    velocity = [number(drift)]
    for k in range(1, terms + 1):
        a, b = c[2 * k - 1], c[2 * k]
        position += [f"{number(a)}*cos({k}*{{u}})", f"{number(b)}*sin({k}*{{u}})"]
        velocity += [f"{number(-k * a)}*sin({k}*{{u}})", f"{number(k * b)}*cos({k}*{{u}})"]
    return Follower(
        variable, name, _sum(position), _sum(velocity), error, False, (float(u[0]), float(u[-1]))
    )


def _polynomial(variable: str, name: str, u: np.ndarray, x: np.ndarray) -> Follower:
    center, half = (u[0] + u[-1]) / 2, (u[-1] - u[0]) / 2
    t = (u - center) / half
    best = None
    for degree in range(1, MAX_TERMS + 1):
        with warnings.catch_warnings():  # high degrees are ill-conditioned: the error says so
            warnings.simplefilter("ignore", np.exceptions.RankWarning)
            coefficients = np.polynomial.polynomial.polyfit(t, x, degree)
        error = float(np.abs(np.polynomial.polynomial.polyval(t, coefficients) - x).max())
        if best is None or error < best[0]:
            best = (error, coefficients)
        if error < TARGET:
            break
    assert best is not None
    error, c = best
    scaled = f"(({{u}}-({number(center)}))/{number(half)})"
    derivative = np.polynomial.polynomial.polyder(c) / half
    return Follower(
        variable,
        name,
        _horner(c, scaled),
        _horner(derivative, scaled),
        error,
        False,
        (float(u[0]), float(u[-1])),
    )


def _horner(c: np.ndarray, t: str) -> str:
    text = number(c[-1])
    for value in c[-2::-1]:
        text = f"({text})*{t}+({number(value)})"
    return text


def _sum(terms: list[str]) -> str:
    return "+".join(f"({t})" for t in terms)
