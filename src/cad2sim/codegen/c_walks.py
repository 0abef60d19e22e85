"""Every frame's walk down the tree in single-assignment form: for one configuration (the
generated C's functions) and for LANES configurations at once (the compiled kernel's batches).

Each walk is written over one value type: ``double``, or ``REAL``, a GCC/clang vector of doubles
of the machine's width (chosen by the preprocessor, :mod:`cad2sim.codegen.c_glue`), whose every
statement computes LANES configurations, with sine and cosine from glibc's vector math library
(libmvec, at most 4 ulp) where the platform has it.  Cells known while generating (zeros, ones,
the constant displacements folded into each other) are numbers here, not operations, so each
step costs only what its joint moves, and the Jacobian's twist axes are values already named.

A vector block's variables come from ``gather`` (closed-form loops evaluated in the lanes, a
Newton loop by the scalar ``assemble`` one lane at a time), laid out structure-of-arrays
(``v[k]`` holds variable k of every lane); outputs are written per lane into the caller's
(N, ..., 4, 4) and (N, 6, dof) arrays.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from cad2sim.codegen.c_newton import NumericLoop
from cad2sim.codegen.c_writer import number
from cad2sim.ground.transforms import invert
from cad2sim.kinematics.loops.symbolic import Expr
from cad2sim.kinematics.model_kinematics import Kinematics
from cad2sim.kinematics.tree import Step, tree_steps
from cad2sim.model.graph import BASE, body_pose
from cad2sim.model.joints import ROTATION_PLANE

Cell = float | str  # a number known while generating, or the name of a REAL value
NAME = re.compile(r"\bc\d+\b")  # a value's name
LANE_VALUE = re.compile(r"\bc\d+\b|\bd?v\[")  # text naming REAL values


@dataclass
class Twist:
    """A motion's axis and origin (world axes, before it moves) for the Jacobian."""

    variable: int
    kind: str
    scale: float
    axis: list[Cell]
    origin: list[Cell]


@dataclass(frozen=True)
class Flavour:
    """The value type a walk is written over, and its sine and cosine."""

    real: str
    sin: str
    cos: str
    lanes: bool


SCALAR = Flavour("double", "sin", "cos", lanes=False)
VECTOR = Flavour("REAL", "SIN", "COS", lanes=True)


class WalkWriter:
    """Single-assignment statements of one walk; a pose is 12 cells, row-major 3x4."""

    def __init__(self, flavour: Flavour) -> None:
        self.flavour = flavour
        self.lines: list[str] = []
        self.definitions: list[tuple[str, str]] = []  # (name, expression), in order
        self.count = 0

    def value(self, terms: list[tuple[float, str]], constant: float) -> Cell:
        """``constant + sum(factor * name)`` as a cell: a number, a name, or a new value."""
        terms = [(f, name) for f, name in terms if f != 0.0]
        if not terms:
            return constant
        if len(terms) == 1 and terms[0][0] == 1.0 and constant == 0.0:
            return terms[0][1]
        parts = [(1, name if f == 1.0 else f"{number(f)} * {name}") for f, name in terms]
        if constant:
            parts.append((1, number(constant)))
        return self.define(signed_sum(parts))

    def define(self, expression: str) -> str:
        self.count += 1
        name = f"c{self.count}"
        self.definitions.append((name, expression))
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
        a, b = ROTATION_PLANE[axis]
        c = self.define(f"{self.flavour.cos}({angle})")
        s = self.define(f"{self.flavour.sin}({angle})")
        out = list(P)
        for r in range(3):
            ia, ib = 4 * r + a, 4 * r + b
            out[ia] = self.mix(c, P[ia], s, P[ib])  # c·a + s·b
            out[ib] = self.mix(c, P[ib], s, P[ia], minus=True)  # c·b − s·a
        return out

    def mix(self, c: str, x: Cell, s: str, y: Cell, minus: bool = False) -> Cell:
        """``c·x + s·y`` (``c·x − s·y`` with ``minus``), zero terms dropped."""
        terms = [
            (sign, factor if cell == 1.0 else f"{_text(cell)} * {factor}")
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
            moved = amount if cell == 1.0 else f"{_text(cell)} * {amount}"
            terms = [(1, moved)] if origin == 0.0 else [(1, _text(origin)), (1, moved)]
            out[4 * r + 3] = self.define(signed_sum(terms))
        return out

    def body(self) -> list[str]:
        """The definitions the output statements (``lines``) need, then those statements:
        a value nothing reads is never written (the C is compiled with -Wall -Werror)."""
        live = set(NAME.findall(" ".join(self.lines)))
        kept = []
        for name, expression in reversed(self.definitions):
            if name in live:
                kept.append(f"    const {self.flavour.real} {name} = {expression};")
                live |= set(NAME.findall(expression))
        return [*reversed(kept), *self.lines]


def _text(cell: Cell) -> str:
    return cell if isinstance(cell, str) else number(cell)


def lanes_source(
    kin: Kinematics, frames: list[str], loops: Mapping[str, Mapping[str, Expr] | NumericLoop]
) -> str:
    """The kernel's vector walks of ``frames`` (its frame indices): ``lanes_frame_k`` (pose),
    ``lanes_jacobian_k`` (Jacobian by the coordinates), ``lanes_all`` (every frame, one walk),
    each writing the first ``n`` lanes to outputs ``stride`` doubles apart, their dispatchers
    by frame index, and ``gather``, a block's variables from its configurations."""
    column = {v.name: n for n, v in enumerate(kin.model.variables)}
    lines = _gather(kin, loops, column) + walks(kin, frames, VECTOR, "static")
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


def walks(kin: Kinematics, frames: list[str], flavour: Flavour, storage: str) -> list[str]:
    """Each frame's pose and Jacobian function and the all-frames walk, in ``flavour``:
    scalar ``pose_k(v, T)``, ``jacobian_k(v, dv, J)`` and ``all_frames(v, T)``, or their vector
    ``lanes_`` forms."""
    model = kin.model
    column = {v.name: n for n, v in enumerate(model.variables)}
    steps = {s.child: s for s in tree_steps(model, model.tree, column)}
    body_inverse = {link.index: invert(body_pose(model, link.index)) for link in model.links}
    factors = chain_factors(kin, column)
    lines = []
    for k, frame in enumerate(frames):
        lines += _frame(kin, frame, k, steps, body_inverse, None, flavour, storage)
        lines += _frame(kin, frame, k, steps, body_inverse, factors, flavour, storage)
    return lines + _all(kin, frames, steps, body_inverse, flavour, storage)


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
    w: WalkWriter, steps: dict[int, Step], link: int, twists: list[Twist] | None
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


def _move(w: WalkWriter, P: list[Cell], step: Step, twists: list[Twist] | None) -> list[Cell]:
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


def _store(w: WalkWriter, cells: list[Cell], at: str) -> None:
    """Write a pose's 16 numbers to ``at`` (the first ``n`` lanes ``stride`` apart)."""
    lanes = w.flavour.lanes
    values = [_text(c) + ("[l]" if lanes and isinstance(c, str) else "") for c in cells]
    values += ["0.0", "0.0", "0.0", "1.0"]
    if not lanes:
        w.lines += [f"    {at}[{r}] = {value};" for r, value in enumerate(values)]
        return
    stores = " ".join(f"o[{r}] = {value};" for r, value in enumerate(values))
    w.lines.append(f"    for (int l = 0; l < n; ++l) {{ double *o = {at} + l * stride; {stores} }}")


def _frame(
    kin: Kinematics,
    frame: str,
    k: int,
    steps: dict[int, Step],
    body_inverse: dict,
    factors: dict[str, list[tuple[str, str]]] | None,
    flavour: Flavour,
    storage: str,
) -> list[str]:
    """The pose function of ``frame`` (``factors`` None) or its Jacobian's."""
    model = kin.model
    link = model.frame[frame].link
    w = WalkWriter(flavour)
    twists: list[Twist] | None = [] if factors is not None else None
    T = w.times_constant(
        _walk(w, steps, link, twists), body_inverse[link] @ model.frame[frame].pose
    )
    lanes = flavour.lanes
    if factors is None:
        if lanes:
            head = (
                f"{storage} void lanes_frame_{k}(const REAL v[], double *out, long stride, "
                "int n) {"
            )
            _store(w, T, "out")
        else:
            head = f"{storage} void pose_{k}(const double v[], double T[16]) {{"
            _store(w, T, "T")
        return [head, "    (void)v;", *w.body(), "}", ""]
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
    for n, coordinate in enumerate(model.coordinates):
        for r in range(6):
            parts = [
                f"({' + '.join(rows[r])}){factor}"
                for index, rows in by_variable.items()
                for owner, factor in factors.get(variables[index], [])
                if owner == coordinate.name and rows[r]
            ]
            value = " + ".join(parts) if parts else "0.0"
            if lanes and LANE_VALUE.search(value):
                value = w.define(value) + "[l]"
            body.append(f"J[{r * dof + n}] = {value};")
    if lanes:
        head = (
            f"{storage} void lanes_jacobian_{k}(const REAL v[], const REAL dv[], double *out, "
            "long stride, int n) {"
        )
        stores = [
            f"    for (int l = 0; l < n; ++l) {{ double *J = out + l * stride; {' '.join(body)} }}"
        ]
    else:
        head = f"{storage} void jacobian_{k}(const double v[], const double dv[], double J[]) {{"
        stores = [f"    {line}" for line in body]
    w.lines += stores
    return [head, "    (void)v; (void)dv;", *w.body(), "}", ""]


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
    kin: Kinematics,
    frames: list[str],
    steps: dict[int, Step],
    body_inverse: dict,
    flavour: Flavour,
    storage: str,
) -> list[str]:
    """``all_frames`` (``lanes_all``): every frame from one walk down the tree, each link's
    pose once (only the links some frame needs)."""
    model = kin.model
    needed: set[int] = set()
    for frame in frames:
        link = model.frame[frame].link
        while link != BASE and link not in needed:
            needed.add(link)
            link = steps[link].parent
    w = WalkWriter(flavour)
    pose: dict[int, list[Cell]] = {BASE: [float(x) for x in np.eye(4)[:3].ravel()]}
    for link in sorted(needed):  # T-compatible numbering: parents first
        step = steps[link]
        pose[link] = _move(w, w.times_constant(pose[step.parent], step.K_T.T), step, None)
    for k, frame in enumerate(frames):
        link = model.frame[frame].link
        T = w.times_constant(pose[link], body_inverse[link] @ model.frame[frame].pose)
        _store(w, T, f"out + {16 * k}" if flavour.lanes else f"T[{k}]")
    if flavour.lanes:
        head = f"{storage} void lanes_all(const REAL v[], double *out, long stride, int n) {{"
    else:
        head = f"{storage} void all_frames(const double v[], double T[][16]) {{"
    return [head, "    (void)v;", *w.body(), "}", ""]
