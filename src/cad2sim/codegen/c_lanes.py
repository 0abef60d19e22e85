"""SIMD walks for the compiled kernel's batches: LANES configurations through every instruction.

Each frame's walk is written once more, in single-assignment form over ``REAL`` values: with
``REAL`` a GCC/clang vector of doubles (the machine's width, chosen by the preprocessor in
:mod:`cad2sim.codegen.kernel`), every statement computes the frame for LANES configurations at
once, and sine and cosine come from glibc's vector math library (libmvec, at most 4 ulp) where
the platform has it, else from a loop over the lanes.  Cells known while generating (zeros,
ones, the constant displacements folded into each other) are numbers here, not operations, so
each step costs only what its joint moves.

A block's variables come from the scalar ``assemble`` (loops solved per configuration), laid out
structure-of-arrays (``v[k]`` holds variable k of every lane); outputs are written per lane
into the caller's (N, ..., 4, 4) and (N, 6, dof) arrays.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from cad2sim.codegen.c_newton import NumericLoop
from cad2sim.codegen.c_writer import PLANE, number
from cad2sim.kinematics.loops.symbolic import Expr
from cad2sim.kinematics.model_kinematics import Kinematics
from cad2sim.kinematics.tree import Step, tree_steps
from cad2sim.model.graph import BASE, body_pose
from cad2sim.transforms import invert

Cell = float | str  # a number known while generating, or the name of a REAL value
LANE_VALUE = re.compile(r"\bc\d+\b|\bd?v\[")  # text naming REAL values


@dataclass
class Twist:
    """A motion's axis and origin (world axes, before it moves) for the Jacobian."""

    variable: int
    kind: str
    scale: float
    axis: list[Cell]
    origin: list[Cell]


class LaneWriter:
    """Single-assignment statements of one walk; a pose is 12 cells, row-major 3x4."""

    def __init__(self) -> None:
        self.lines: list[str] = []
        self.count = 0

    def value(self, terms: list[tuple[float, str]], constant: float) -> Cell:
        """``constant + sum(factor * name)`` as a cell: a number, a name, or a new value."""
        terms = [(f, name) for f, name in terms if f != 0.0]
        if not terms:
            return constant
        if len(terms) == 1 and terms[0][0] == 1.0 and constant == 0.0:
            return terms[0][1]
        parts = [name if f == 1.0 else f"{number(f)} * {name}" for f, name in terms]
        if constant:
            parts.append(number(constant))
        return self.define(" + ".join(parts))

    def define(self, expression: str) -> str:
        self.count += 1
        name = f"c{self.count}"
        self.lines.append(f"    const REAL {name} = {expression};")
        return name

    def times_constant(self, P: list[Cell], K: np.ndarray) -> list[Cell]:
        """P · K for a constant 4x4 K (the last row of P is 0 0 0 1)."""
        out: list[Cell] = []
        for r in range(3):
            for c in range(4):
                constant = 0.0
                terms: list[tuple[float, str]] = []
                for k in range(4):
                    factor = float(K[k, c]) if k < 3 else (1.0 if c == 3 else 0.0)
                    cell = P[4 * r + k]
                    if isinstance(cell, str):
                        terms.append((factor, cell))
                    else:
                        constant += factor * cell
                out.append(self.value(terms, constant))
        return out

    def rotate(self, P: list[Cell], axis: int, angle: str) -> list[Cell]:
        """P · Rot(axis, angle)."""
        a, b = PLANE[axis]
        c, s = self.define(f"COS({angle})"), self.define(f"SIN({angle})")
        out = list(P)
        for r in range(3):
            ia, ib = 4 * r + a, 4 * r + b
            out[ia] = self.mix(c, P[ia], s, P[ib])  # c·a + s·b
            out[ib] = self.mix(c, P[ib], s, P[ia], minus=True)  # c·b − s·a
        return out

    def mix(self, c: str, x: Cell, s: str, y: Cell, minus: bool = False) -> Cell:
        """``c·x + s·y`` (``c·x − s·y`` with ``minus``), zero terms dropped."""
        terms = [
            (sign, factor if cell == 1.0 else f"{factor} * {_text(cell)}")
            for factor, cell, sign in ((c, x, 1), (s, y, -1 if minus else 1))
            if cell != 0.0
        ]
        return self.define(signed_sum(terms)) if terms else 0.0

    def translate(self, P: list[Cell], axis: int, amount: str) -> list[Cell]:
        """P · Trans(axis, amount)."""
        out = list(P)
        for r in range(3):
            cell = P[4 * r + axis]
            if cell == 0.0:
                continue
            origin = P[4 * r + 3]
            moved = amount if cell == 1.0 else f"{amount} * {_text(cell)}"
            out[4 * r + 3] = self.define(moved if origin == 0.0 else f"{_text(origin)} + {moved}")
        return out


def _text(cell: Cell) -> str:
    return cell if isinstance(cell, str) else number(cell)


def lanes_source(
    kin: Kinematics, frames: list[str], loops: Mapping[str, Mapping[str, Expr] | NumericLoop]
) -> str:
    """The SIMD walks of ``frames`` (the kernel's frame indices): ``lanes_frame_k`` (pose),
    ``lanes_jacobian_k`` (pose and Jacobian by the coordinates) and ``lanes_all`` (every frame,
    one walk), each writing the first ``n`` lanes to outputs ``stride`` doubles apart; and
    ``gather``, a block's variables from its configurations (:func:`_gather`)."""
    model = kin.model
    column = {v.name: n for n, v in enumerate(model.variables)}
    lines = _gather(kin, loops, column)
    steps = {s.child: s for s in tree_steps(model, model.tree, column)}
    body_inverse = {link.index: invert(body_pose(model, link.index)) for link in model.links}
    terms = chain_factors(kin, column)
    for k, frame in enumerate(frames):
        for jacobian in (False, True):
            lines += _frame(kin, frame, k, steps, body_inverse, terms if jacobian else None)
    lines += _all(kin, frames, steps, body_inverse)
    cases = range(len(frames))
    lines += [
        "static void lanes_frame(int k, const REAL v[], double *out, long stride, int n) {",
        "    switch (k) {",
        *(f"    case {k}: lanes_frame_{k}(v, out, stride, n); break;" for k in cases),
        "    }",
        "}",
        "",
        "static void lanes_jacobian_of(int k, const REAL v[], const REAL dv[], double *out, "
        "long stride, int n) {",
        "    switch (k) {",
        *(f"    case {k}: lanes_jacobian_{k}(v, dv, out, stride, n); break;" for k in cases),
        "    }",
        "}",
        "",
    ]
    return "\n".join(lines)


VECTOR_CALLS = {"sin": "SIN", "cos": "COS", "sqrt": "SQRT", "acos": "ACOS", "atan2": "ATAN2"}


def _gather(
    kin: Kinematics, loops: Mapping[str, Mapping[str, Expr] | NumericLoop], column: dict[str, int]
) -> list[str]:
    """``gather(i, n, Q, v, dv, &bad)``: the variables of configurations i..i+n (unused lanes
    repeat the last), their limits bit and which lanes cannot be assembled.  Closed forms are
    evaluated in the lanes, as the scalar ``assemble`` does one configuration; a loop solved by
    Newton's method keeps the scalar ``assemble``, one lane at a time."""
    model = kin.model
    head = "static int gather(long i, int n, const double *Q, REAL v[], REAL dv[], int *bad) {"
    if any(isinstance(plan, NumericLoop) for plan in loops.values()):
        return [
            head,
            "    int status = 0;",
            "    double vs[NV], dvs[NV * DV];",
            "    *bad = 0;",
            "    for (int l = 0; l < LANES; ++l) {",
            "        const double *q = Q + (size_t)(i + (l < n ? l : n - 1)) * CAD2SIM_DOF;",
            "        const int failed = assemble(q, vs, dvs);",
            "        if (l < n) {",
            "            if (outside(q)) status |= 1;",
            "            if (failed) { status |= 2; *bad |= 1 << l; }",
            "        }",
            "        for (int k = 0; k < NV; ++k) v[k][l] = vs[k];",
            "        for (int k = 0; k < NV * DV; ++k) dv[k][l] = dvs[k];",
            "    }",
            "    return status;",
            "}",
            "",
        ]
    out = [
        head,
        "    int status = 0;",
        "    const REAL zero = {0};",
        "    *bad = 0;",
        "    for (int k = 0; k < NV; ++k) v[k] = zero;",
        "    for (int k = 0; k < NV * DV; ++k) dv[k] = zero;",
        "    for (int l = 0; l < LANES; ++l) {",
        "        const double *q = Q + (size_t)(i + (l < n ? l : n - 1)) * CAD2SIM_DOF;",
        "        if (l < n && outside(q)) status |= 1;",
        *(f"        v[{column[c.name]}][l] = q[{k}];" for k, c in enumerate(model.coordinates)),
        "    }",
    ]
    for coupling in model.couplings:  # leaders first, before the loops (as the Assembly)
        follower, leader = column[coupling.follower], column[coupling.leader]
        offset = f" + {number(coupling.offset)}" if coupling.offset else ""
        out.append(f"    v[{follower}] = {number(coupling.ratio)} * v[{leader}]{offset};")
    for sub in model.substructures:
        plan = loops[sub.name]
        assert not isinstance(plan, NumericLoop)
        (u,) = sub.inputs
        argument = f"v[{column[u]}]"
        indices = [column[variable] for variable in plan]
        for index, expression in zip(indices, plan.values(), strict=True):
            value = expression.text(argument, VECTOR_CALLS)
            if model.variables[index].quantity == "angle":  # to [-pi, pi), as numpy's solvers
                value = f"WRAP({value})"
            derivative = expression.derivative().text(argument, VECTOR_CALLS)
            out.append(f"    v[{index}] = zero + {value};")  # a constant, too, in every lane
            out.append(f"    dv[{index} * DV] = zero + {derivative};")
        # a loop that cannot be assembled leaves its own passive variables NaN, as numpy does
        failed = " || ".join(f"isnan(v[{i}][l])" for i in indices)
        spoil = " ".join(f"v[{i}][l] = NAN; dv[{i} * DV][l] = NAN;" for i in indices)
        out.append(f"    for (int l = 0; l < LANES; ++l) if ({failed}) {{ {spoil}")
        out.append("        if (l < n) { status |= 2; *bad |= 1 << l; } }")
    out += ["    return status;", "}", ""]
    return out


def chain_factors(kin: Kinematics, column: dict[str, int]) -> dict[str, list[tuple[str, str]]]:
    """Variable -> how it moves with the coordinates: (coordinate, factor text) terms — a
    coupling's follower as its leader times the ratio, a loop's passive variable as each of its
    inputs times its derivative by that input (``dv[p * DV + j]``)."""
    model = kin.model
    terms: dict[str, list[tuple[str, str]]] = {c.name: [(c.name, "")] for c in model.coordinates}
    for coupling in model.couplings:  # leaders first
        terms[coupling.follower] = [
            (coordinate, f" * {number(coupling.ratio)}{factor}")
            for coordinate, factor in terms[coupling.leader]
        ]
    for sub in model.substructures:
        for p in sub.passive:
            terms[p] = [
                (coordinate, f" * dv[{column[p]} * DV + {j}]{factor}")
                for j, u in enumerate(sub.inputs)
                for coordinate, factor in terms[u]
            ]
    return terms


def _walk(
    w: LaneWriter, steps: dict[int, Step], link: int, twists: list[Twist] | None
) -> list[Cell]:
    """The pose cells of ``link``'s body frame, recording each motion's twist when asked."""
    path = []
    while link != BASE:
        path.append(steps[link])
        link = steps[link].parent
    P: list[Cell] = [float(x) for x in np.eye(4)[:3].ravel()]
    for step in reversed(path):
        P = w.times_constant(P, step.K_T.T)
        P = _move(w, P, step, twists)
    return P


def _move(w: LaneWriter, P: list[Cell], step: Step, twists: list[Twist] | None) -> list[Cell]:
    for motion in step.motions:
        index = step.columns.start + motion.variable
        amount = f"v[{index}]" if motion.scale == 1.0 else f"{number(motion.scale)} * v[{index}]"
        if twists is not None:
            axis = [P[motion.axis], P[4 + motion.axis], P[8 + motion.axis]]
            twists.append(Twist(index, motion.kind, motion.scale, axis, [P[3], P[7], P[11]]))
        if motion.kind == "rot":
            P = w.rotate(P, motion.axis, amount)
        else:
            P = w.translate(P, motion.axis, amount)
    return P


def _store(w: LaneWriter, cells: list[Cell], at: str) -> None:
    """Write a pose's 16 numbers for every lane to ``at`` + lane · stride."""
    values = [_text(c) + ("[l]" if isinstance(c, str) else "") for c in cells]
    values += ["0.0", "0.0", "0.0", "1.0"]
    stores = " ".join(f"o[{r}] = {value};" for r, value in enumerate(values))
    w.lines.append(f"    for (int l = 0; l < n; ++l) {{ double *o = {at} + l * stride; {stores} }}")


def _frame(
    kin: Kinematics,
    frame: str,
    k: int,
    steps: dict[int, Step],
    body_inverse: dict,
    factors: dict[str, list[tuple[str, str]]] | None,
) -> list[str]:
    model = kin.model
    link = model.frame[frame].link
    w = LaneWriter()
    twists: list[Twist] | None = [] if factors is not None else None
    T = w.times_constant(
        _walk(w, steps, link, twists), body_inverse[link] @ model.frame[frame].pose
    )
    if factors is None:
        head = f"static void lanes_frame_{k}(const REAL v[], double *out, long stride, int n) {{"
        _store(w, T, "out")
        return [head, "    (void)v;", *w.lines, "}", ""]
    head = (
        f"static void lanes_jacobian_{k}(const REAL v[], const REAL dv[], double *out, "
        "long stride, int n) {"
    )
    assert twists is not None
    by_variable: dict[int, list[list[str]]] = {}
    origin = [T[3], T[7], T[11]]
    for twist in twists:
        rows = by_variable.setdefault(twist.variable, [[] for _ in range(6)])
        s = "" if twist.scale == 1.0 else f"{number(twist.scale)} * "
        a = twist.axis
        if twist.kind == "rot":
            d = [_difference(origin[r], twist.origin[r]) for r in range(3)]
            for r, (i, j) in enumerate(((1, 2), (2, 0), (0, 1))):
                cross = _cross(a[i], d[j], a[j], d[i])
                if cross:
                    rows[r].append(f"{s}({cross})")
                if a[r] != 0.0:
                    rows[3 + r].append(f"{s}{_text(a[r])}")
        else:
            for r in range(3):
                if a[r] != 0.0:
                    rows[r].append(f"{s}{_text(a[r])}")
    variables = [v.name for v in model.variables]
    dof = len(model.coordinates)
    body = []
    for n_, coordinate in enumerate(model.coordinates):
        for r in range(6):
            parts = []
            for index, rows in by_variable.items():
                for owner, factor in factors.get(variables[index], []):
                    if owner == coordinate.name and rows[r]:
                        parts.append(f"({' + '.join(rows[r])}){factor}")
            value = " + ".join(parts) if parts else None
            target = r * dof + n_
            if value is None:
                body.append((target, "0.0"))
            elif LANE_VALUE.search(value):
                body.append((target, w.define(value) + "[l]"))
            else:  # the same number in every lane
                body.append((target, value))
    stores = " ".join(f"J[{target}] = {value};" for target, value in body)
    return [
        head,
        "    (void)v; (void)dv;",
        *w.lines,
        f"    for (int l = 0; l < n; ++l) {{ double *J = out + l * stride; {stores} }}",
        "}",
        "",
    ]


def _difference(x: Cell, y: Cell) -> Cell | str:
    if isinstance(x, float) and isinstance(y, float):
        return x - y
    if y == 0.0:
        return x
    if x == y:  # the frame's origin on the motion's axis
        return 0.0
    return f"({_text(x)} - {_text(y)})"


def _cross(a1: Cell, d2: Cell, a2: Cell, d1: Cell) -> str:
    """``a1·d2 − a2·d1`` as text, zero terms dropped ('' when it is zero)."""
    terms = []
    for a, d, sign in ((a1, d2, 1), (a2, d1, -1)):
        if a == 0.0 or d == 0.0:
            continue
        if isinstance(a, float) and isinstance(d, float):
            terms.append((sign, number(a * d)))
        else:
            terms.append((sign, f"{_text(a)} * {_text(d)}"))
    return signed_sum(terms) if terms else ""


def signed_sum(terms: list[tuple[int, str]]) -> str:
    """``±t0 ± t1 ...`` as C, a term's own leading minus folded into its sign."""
    out = ""
    for sign, text in terms:
        if text.startswith("-"):
            sign, text = -sign, text[1:]
        if not out:
            out = text if sign > 0 else f"-{text}"
        else:
            out += f" + {text}" if sign > 0 else f" - {text}"
    return out


def _all(
    kin: Kinematics, frames: list[str], steps: dict[int, Step], body_inverse: dict
) -> list[str]:
    """``lanes_all``: every frame from one walk down the tree, each link's pose once."""
    model = kin.model
    needed: set[int] = set()
    for frame in frames:
        link = model.frame[frame].link
        while link != BASE and link not in needed:
            needed.add(link)
            link = steps[link].parent
    w = LaneWriter()
    pose: dict[int, list[Cell]] = {BASE: [float(x) for x in np.eye(4)[:3].ravel()]}
    for link in sorted(needed):  # T-compatible numbering: parents first
        step = steps[link]
        pose[link] = _move(w, w.times_constant(pose[step.parent], step.K_T.T), step, None)
    for k, frame in enumerate(frames):
        link = model.frame[frame].link
        T = w.times_constant(pose[link], body_inverse[link] @ model.frame[frame].pose)
        _store(w, T, f"out + {16 * k}")
    head = "static void lanes_all(const REAL v[], double *out, long stride, int n) {"
    return [head, "    (void)v;", *w.lines, "}", ""]
