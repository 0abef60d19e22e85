"""Closed loops without a closed form, in the generated C: the ``auto`` solver's Newton method.

The numpy solver traces its substructure's branch from the CAD pose once
(:mod:`cad2sim.kinematics.loops.numeric`); the generator prints that table (input grid, passive
values and slopes) as constants, so the C starts Newton from the same Hermite interpolation and
lands on the same branch.  Each iteration evaluates, for every cut joint J_ab,

    W = P(F_a_b_a) · D_ab · M_ab(q_ab)      E = W^-1 · P(F_a_b_b)      e = (t_E, rotvec R_E)

with its Jacobian from the two frames' geometric Jacobians (generated like every other frame's)
and the cut joint's own motions — the same σ = Ad_{W^-1}(ξ_b − ξ_W) numpy uses, so the iterates
agree away from closure too; keeps the independent rows (the constant basis the numpy closure
found at the CAD pose), weighs them as numpy does, and solves the square system by Gaussian
elimination with partial pivoting.  A configuration is accepted when every cut closes within the
model's tolerances, as in numpy; the passive variables' derivatives by each input
(``dv[p * DV + j]``) follow from the implicit function theorem.  Several inputs: numpy's
homotopy, from the CAD pose to the inputs along a straight line in steps.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.codegen.c_writer import Writer, number
from cad2sim.ground.transforms import Array, invert
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.numeric import CONVERGED, JUMP, MULTI_STEP, AutoSolver

if TYPE_CHECKING:
    from cad2sim.kinematics.model_kinematics import Kinematics
    from cad2sim.model.model import Substructure

ITERATIONS = 12  # Newton steps from the table's start (numpy's auto solver takes as many)


@dataclass(frozen=True)
class NumericLoop:
    """What the C needs to solve one substructure by Newton's method."""

    closure: LoopClosure
    # one input: the traced branch Newton starts from (several: a homotopy, no table)
    grid: Array  # (G,) input values along the traced branch
    values: Array  # (G, m) passive values there
    slopes: Array  # (G, m) their derivatives by the input
    per_turn: Array | None  # (m,) gained per turn of an unlimited revolute input traced whole
    quantity: str  # the input's
    limit: tuple[float, float] | None  # the input's limits, None when unlimited


def why_not_numeric(kin: Kinematics, sub: Substructure) -> str | None:
    """Why Newton's method in C cannot solve the substructure (None: it can), without tracing
    its branch."""
    if not isinstance(kin.loop_solver(sub.name), AutoSolver):
        return f"its solver ({sub.solver_label}) is not generated"
    return None


def numeric_loop(kin: Kinematics, sub: Substructure) -> NumericLoop | str:
    """The substructure's Newton plan (its branch traced, if numpy has not yet), or why it
    cannot be generated."""
    why = why_not_numeric(kin, sub)
    if why is not None:
        return why
    solver = kin.loop_solver(sub.name)
    assert isinstance(solver, AutoSolver)
    closure = kin.loop(sub.name)
    if len(sub.inputs) > 1:  # the homotopy needs no table
        empty = np.zeros((0, len(sub.passive)))
        return NumericLoop(closure, np.zeros(0), empty, empty, None, "", None)
    grid, values, slopes, per_turn = solver.branch()
    quantity, limit = solver.input_range
    return NumericLoop(closure, grid, values, slopes, per_turn, quantity, limit)


def cut_frames(kin: Kinematics, plans: Mapping[str, object]) -> list[str]:
    """The frames the Newton code needs poses and Jacobians of: both frames of every cut joint
    of every numeric loop, in order."""
    out: list[str] = []
    model = kin.model
    for sub in model.substructures:
        if isinstance(plans.get(sub.name), NumericLoop):
            for key in sub.cut_joints:
                joint = model.joint[key]
                out += [joint.frame(key[0]), joint.frame(key[1])]
    return out


def newton_source(
    kin: Kinematics, plans: Mapping[str, object], column: dict[str, int], storage: str, fn: dict
) -> list[str]:
    """The C of every numeric loop: ``loop_<n>_solve(v, dv)`` sets its passive variables in
    ``v`` (and their derivatives by its inputs in ``dv``), returns 1 where it cannot close.
    ``fn`` maps each cut frame to the name of its generated frame function."""
    numeric = [
        (n, sub, plan)
        for n, sub in enumerate(kin.model.substructures)
        if isinstance(plan := plans.get(sub.name), NumericLoop)
    ]
    if not numeric:
        return []
    out = _gauss(storage)
    for n, sub, plan in numeric:
        out += _loop(kin, n, sub, plan, column, storage, fn)
    return out


def _gauss(storage: str) -> list[str]:
    return [
        "/* x = A^-1 b (n x n, row-major), partial pivoting; 1 when A is singular */",
        f"{storage} int solve_square(int n, double *A, double *b, double *x) {{",
        "    for (int c = 0; c < n; ++c) {",
        "        int p = c;",
        "        for (int r = c + 1; r < n; ++r)",
        "            if (fabs(A[r * n + c]) > fabs(A[p * n + c])) p = r;",
        "        if (!(fabs(A[p * n + c]) > 1e-300)) return 1;",
        "        if (p != c) {",
        "            for (int k = 0; k < n; ++k) {",
        "                const double t = A[c * n + k];",
        "                A[c * n + k] = A[p * n + k]; A[p * n + k] = t;",
        "            }",
        "            const double t = b[c]; b[c] = b[p]; b[p] = t;",
        "        }",
        "        for (int r = c + 1; r < n; ++r) {",
        "            const double f = A[r * n + c] / A[c * n + c];",
        "            for (int k = c; k < n; ++k) A[r * n + k] -= f * A[c * n + k];",
        "            b[r] -= f * b[c];",
        "        }",
        "    }",
        "    for (int r = n - 1; r >= 0; --r) {",
        "        double s = b[r];",
        "        for (int k = r + 1; k < n; ++k) s -= A[r * n + k] * x[k];",
        "        x[r] = s / A[r * n + r];",
        "    }",
        "    return 0;",
        "}",
        "",
        "/* rotation vector of a 3x3 row-major rotation (accurate near zero angle) */",
        f"{storage} void rotation_vector(const double R[9], double out[3]) {{",
        "    const double s0 = R[7] - R[5], s1 = R[2] - R[6], s2 = R[3] - R[1];",
        "    const double sin2 = sqrt(s0 * s0 + s1 * s1 + s2 * s2);",
        "    const double angle = atan2(sin2, R[0] + R[4] + R[8] - 1.0);",
        "    const double f = angle < 1e-6 ? 0.5 + angle * angle / 12.0 : angle / sin2;",
        "    out[0] = f * s0; out[1] = f * s1; out[2] = f * s2;",
        "}",
        "",
    ]


def _array(values: Array | list[float]) -> str:
    return "{" + ", ".join(number(v) for v in np.asarray(values, dtype=float).ravel()) + "}"


def _loop(
    kin: Kinematics,
    n: int,
    sub: Substructure,
    plan: NumericLoop,
    column: dict[str, int],
    storage: str,
    fn: dict,
) -> list[str]:
    model = kin.model
    c = plan.closure
    m, k_in = len(c.passive), len(c.inputs)
    width = m + k_in  # the Jacobian's columns: passive variables, then inputs
    rows = 6 * len(c.cut_joints)
    basis = c.constraints  # (rows, rank): the independent closure equations
    rank = basis.shape[1]
    assert rank == m, "the validation layer checked the loop's mobility"
    weight = {name: w for name, w in zip(c.variables, c.column_weight, strict=True)}
    cols = [column[p] for p in c.passive] + [column[u] for u in c.inputs]
    name = f"loop_{n}"
    out = [
        f"/* substructure {sub.name}: Newton's method, "
        + (
            f"from the traced branch of {c.inputs[0]} */"
            if k_in == 1
            else "homotopy from the CAD pose */"
        ),
        f"{storage} const double {name}_basis[{rows * rank}] = {_array(basis)};",
        f"{storage} const double {name}_row_weight[{rows}] = {_array(c.row_weight)};",
        f"{storage} const double {name}_weight[{width}] = "
        + _array([weight[v] for v in (*c.passive, *c.inputs)])
        + ";",
        f"{storage} const int {name}_columns[{width}] = {{{', '.join(map(str, cols))}}};",
        "",
    ]
    if k_in == 1:
        out += _table(name, plan, m, storage)
    out += _closure(kin, name, c, cols, column, storage, fn)
    tolerance = model.tolerances
    cuts = len(c.cut_joints)
    weighted = [
        f"    const double *B = {name}_basis, *RW = {name}_row_weight, *WT = {name}_weight;",
    ]

    def project(column_index: str, target: str) -> list[str]:
        """target[k] = (U^T diag(row weight) J[:, column]) [k] for k < m."""
        return [
            f"        for (int k = 0; k < {m}; ++k) {{",
            "            double a = 0.0;",
            f"            for (int i = 0; i < {rows}; ++i)",
            f"                a += B[i * {rank} + k] * RW[i] * J[i * {width} + {column_index}];",
            f"            {target} = a;",
            "        }",
        ]

    # numpy's iteration exactly (kinematics/loops/numeric.py): the Jacobian refreshed every
    # third step (the chord method), a step on every unclosed iteration, the last one included
    out += [
        f"/* Newton from the passive variables in v; 1 when it closed to {CONVERGED} */",
        f"{storage} int {name}_newton(double v[], int iterations) {{",
        f"    double e[{rows}], J[{rows * width}], r[{m}], A[{m * m}], s[{m}], chord[{m * m}];",
        *weighted,
        "    for (int iteration = 0; iteration <= iterations; ++iteration) {",
        f"        {name}_closure(v, e, J);",
        "        double worst = 0.0;",
        f"        for (int k = 0; k < {m}; ++k) {{",
        "            double sum = 0.0;",
        f"            for (int i = 0; i < {rows}; ++i) sum += B[i * {rank} + k] * RW[i] * e[i];",
        "            r[k] = -sum;",
        "            if (fabs(sum) > worst) worst = fabs(sum);",
        "        }",
        f"        if (worst < {number(CONVERGED)}) return 1;",
        "        if (iteration % 3 == 0)",
        f"            for (int j = 0; j < {m}; ++j) {{",
        *(
            line.replace("        ", "            ", 1)
            for line in project("j", f"chord[k * {m} + j]")
        ),
        f"                for (int k = 0; k < {m}; ++k) chord[k * {m} + j] *= WT[j];",
        "            }",
        "        memcpy(A, chord, sizeof chord);",
        f"        if (solve_square({m}, A, r, s)) return 0;",
        "        double biggest = 0.0;",
        f"        for (int i = 0; i < {m}; ++i) if (fabs(s[i]) > biggest) biggest = fabs(s[i]);",
        f"        const double cap = biggest > {number(JUMP)} ? biggest / {number(JUMP)} : 1.0;",
        f"        for (int i = 0; i < {m}; ++i) v[{name}_columns[i]] += s[i] / cap * WT[i];",
        "    }",
        "    return 0;",
        "}",
        "",
        f"{storage} int {name}_solve(double v[], double dv[]) {{",
        f"    double e[{rows}], J[{rows * width}], r[{m}], A[{m * m}], s[{m}], C[{m * m}];",
        *weighted,
    ]
    if k_in == 1:
        out += [
            f"    double x[{m}];",
            f"    {name}_start(v[{cols[-1]}], x);",
            f"    for (int i = 0; i < {m}; ++i) v[{name}_columns[i]] = x[i];",
            f"    {name}_newton(v, {ITERATIONS});",
        ]
    else:  # numpy's homotopy: from the CAD pose to the inputs along a line, in steps
        out += [
            f"    double u[{k_in}], size = 0.0;",
            f"    for (int j = 0; j < {k_in}; ++j) {{",
            f"        u[j] = v[{name}_columns[{m} + j]];",
            f"        if (fabs(u[j] / WT[{m} + j]) > size) size = fabs(u[j] / WT[{m} + j]);",
            "    }",
            f"    int steps = (int)ceil(size / {number(MULTI_STEP)});",
            "    if (steps < 1) steps = 1;",
            f"    for (int i = 0; i < {m}; ++i) v[{name}_columns[i]] = 0.0;",
            "    for (int step = 1; step <= steps; ++step) {",
            f"        for (int j = 0; j < {k_in}; ++j)"
            f" v[{name}_columns[{m} + j]] = u[j] * step / steps;",
            f"        const int closed = {name}_newton(v, step < steps ? 8 : {ITERATIONS});",
            "        if (!closed && step < steps) {",
            f"            for (int j = 0; j < {k_in}; ++j) v[{name}_columns[{m} + j]] = u[j];",
            "            return 1;",
            "        }",
            "    }",
        ]
    out += [
        f"    {name}_closure(v, e, J);",
        f"    for (int k = 0; k < {cuts}; ++k) {{  /* closed as well as the CAD's frames agree */",
        "        const double *t = e + 6 * k, *w = e + 6 * k + 3;",
        "        if (!(sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]) <= "
        f"{number(tolerance.position)})) return 1;",
        "        if (!(sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2]) <= "
        f"{number(tolerance.angle)})) return 1;",
        "    }",
        "    /* d passive / d input j: C_p dx = -C_u_j (the implicit function theorem) */",
        f"    for (int j = 0; j < {m}; ++j) {{",
        *project("j", f"C[k * {m} + j]"),
        f"        for (int k = 0; k < {m}; ++k) C[k * {m} + j] *= WT[j];",
        "    }",
        f"    for (int j = 0; j < {k_in}; ++j) {{",
        *project(f"{m} + j", "r[k]"),
        f"        for (int k = 0; k < {m}; ++k) r[k] *= -WT[{m} + j];",
        "        memcpy(A, C, sizeof C);",
        f"        if (solve_square({m}, A, r, s)) return 1;",
        f"        for (int i = 0; i < {m}; ++i)",
        f"            dv[{name}_columns[i] * DV + j] = s[i] * WT[i] / WT[{m} + j];",
        "    }",
        "    return 0;",
        "}",
        "",
    ]
    return out


def _table(name: str, plan: NumericLoop, m: int, storage: str) -> list[str]:
    """The traced branch and ``<name>_start(u, x)``: its Hermite interpolation at ``u``, as
    numpy's auto solver starts (a turn of an unlimited revolute input handled alike)."""
    g = len(plan.grid)
    turn = 2 * math.pi
    out = [
        f"{storage} const double {name}_grid[{g}] = {_array(plan.grid)};",
        f"{storage} const double {name}_values[{g * m}] = {_array(plan.values)};",
        f"{storage} const double {name}_slopes[{g * m}] = {_array(plan.slopes)};",
        "",
        f"{storage} void {name}_start(double u, double x[{m}]) {{",
    ]
    if plan.per_turn is not None:  # periodic: one turn of the table, plus whole turns
        out += [
            f"    static const double per_turn[{m}] = {_array(plan.per_turn)};",
            f"    const double turns = floor((u + {number(math.pi)}) / {number(turn)});",
            f"    u -= {number(turn)} * turns;",
        ]
    elif plan.quantity == "angle" and plan.limit is None:  # a turn more or less: same pose
        out += [
            f"    const double shift = {number(turn)} * ceil(({name}_grid[0] - u)"
            f" / {number(turn)});",
            f"    if (u + shift >= {name}_grid[0] && u + shift <= {name}_grid[{g - 1}])"
            " u += shift;",
        ]
    out += [
        f"    if (u < {name}_grid[0]) u = {name}_grid[0];",
        f"    if (u > {name}_grid[{g - 1}]) u = {name}_grid[{g - 1}];",
        f"    int lo = 0, hi = {max(g - 1, 0)};",
        "    while (hi - lo > 1) {",
        "        const int mid = (lo + hi) / 2;",
        f"        if ({name}_grid[mid] < u) lo = mid; else hi = mid;",
        "    }",
    ]
    if g < 2:
        out.append(f"    for (int i = 0; i < {m}; ++i) x[i] = {name}_values[i];")
    else:
        out += [
            f"    const double h = {name}_grid[hi] - {name}_grid[lo];",
            f"    const double t = (u - {name}_grid[lo]) / h, t2 = t * t, t3 = t2 * t;",
            f"    for (int i = 0; i < {m}; ++i)",
            f"        x[i] = (2 * t3 - 3 * t2 + 1) * {name}_values[lo * {m} + i]",
            f"            + (t3 - 2 * t2 + t) * h * {name}_slopes[lo * {m} + i]",
            f"            + (-2 * t3 + 3 * t2) * {name}_values[hi * {m} + i]",
            f"            + (t3 - t2) * h * {name}_slopes[hi * {m} + i];",
        ]
    if plan.per_turn is not None:
        out.append(f"    for (int i = 0; i < {m}; ++i) x[i] += turns * per_turn[i];")
    out += ["}", ""]
    return out


def _closure(
    kin: Kinematics,
    name: str,
    c: LoopClosure,
    cols: list[int],
    column: dict[str, int],
    storage: str,
    fn: dict,
) -> list[str]:
    """``<name>_closure(v, e, J)``: every cut joint's residual (6 rows: m, rad) and its
    derivatives by the passive variables and the inputs (J: rows x width, row-major)."""
    model = kin.model
    width = len(cols)  # passive variables, then inputs
    nv = len(model.variables)
    w = Writer()
    w.lines += [
        f"{storage} void {name}_closure(const double v[], double e[], double J[]) {{",
        f"    double Ta[16], Tb[16], Ja[{6 * nv}], Jb[{6 * nv}];",
        f"    double dpw[{width}][3], ww[{width}][3], dpb[{width}][3], wb[{width}][3];",
    ]
    for k, key in enumerate(c.cut_joints):
        joint = model.joint[key]
        frame_a, frame_b = joint.frame(key[0]), joint.frame(key[1])
        D = invert(model.frame[frame_a].pose) @ model.frame[frame_b].pose  # the joint's offset
        w.lines += [
            f"    /* cut joint {joint.label} */",
            f"    {fn[frame_a]}(v, Ta, Ja);",
            f"    {fn[frame_b]}(v, Tb, Jb);",
        ]
        W = w.times_constant("Ta", D)
        snapshots = []
        for motion in joint.motions:
            index = column[joint.variables[motion.variable].name]
            value = f"v[{index}]" if motion.scale == 1.0 else f"{number(motion.scale)} * v[{index}]"
            snap = w.fresh()
            cells = ", ".join(f"{W}[{x}]" for x in (motion.axis, 4 + motion.axis, 8 + motion.axis))
            w.lines.append(f"    const double {snap}[6] = {{{cells}, {W}[3], {W}[7], {W}[11]}};")
            snapshots.append((index, motion.kind, motion.scale, snap))
            if motion.kind == "rot":
                w.rotate(W, motion.axis, value)
            else:
                w.translate(W, motion.axis, value)
        w.lines += [
            f"    {{ const double d[3] = {{Tb[3] - {W}[3], Tb[7] - {W}[7], Tb[11] - {W}[11]}};",
            "      for (int r = 0; r < 3; ++r)",
            f"          e[{6 * k} + r] = {W}[r] * d[0] + {W}[4 + r] * d[1] + {W}[8 + r] * d[2];",
            "      double RE[9];",
            "      for (int i = 0; i < 3; ++i) for (int j = 0; j < 3; ++j)",
            f"          RE[3 * i + j] = {W}[i] * Tb[j] + {W}[4 + i] * Tb[4 + j]"
            f" + {W}[8 + i] * Tb[8 + j];",
            f"      rotation_vector(RE, e + {6 * k + 3});",
            f"      const double arm[3] = {{{W}[3] - Ta[3], {W}[7] - Ta[7], {W}[11] - Ta[11]}};",
            f"      for (int q = 0; q < {width}; ++q) {{",
            f"          const int g = {name}_columns[q];",
            f"          const double va[3] = {{Ja[g], Ja[{nv} + g], Ja[{2 * nv} + g]}};",
            f"          const double wa[3] = {{Ja[{3 * nv} + g], Ja[{4 * nv} + g],"
            f" Ja[{5 * nv} + g]}};",
            "          dpw[q][0] = va[0] + wa[1] * arm[2] - wa[2] * arm[1];",
            "          dpw[q][1] = va[1] + wa[2] * arm[0] - wa[0] * arm[2];",
            "          dpw[q][2] = va[2] + wa[0] * arm[1] - wa[1] * arm[0];",
            "          for (int r = 0; r < 3; ++r) {",
            "              ww[q][r] = wa[r];",
            f"              dpb[q][r] = Jb[r * {nv} + g]; wb[q][r] = Jb[({3} + r) * {nv} + g];",
            "          }",
            "      }",
        ]
        for index, kind, scale, snap in snapshots:
            if index not in cols:
                continue  # an idle variable, held at zero
            q = cols.index(index)
            s = number(scale)
            if kind == "rot":
                w.lines += [
                    f"      {{ const double a[3] = {{{s} * {snap}[0], {s} * {snap}[1],"
                    f" {s} * {snap}[2]}};",
                    f"        const double o[3] = {{{W}[3] - {snap}[3], {W}[7] - {snap}[4],"
                    f" {W}[11] - {snap}[5]}};",
                    f"        dpw[{q}][0] += a[1] * o[2] - a[2] * o[1];",
                    f"        dpw[{q}][1] += a[2] * o[0] - a[0] * o[2];",
                    f"        dpw[{q}][2] += a[0] * o[1] - a[1] * o[0];",
                    f"        for (int r = 0; r < 3; ++r) ww[{q}][r] += a[r]; }}",
                ]
            else:
                w.lines.append(f"      for (int r = 0; r < 3; ++r) dpw[{q}][r] += {s} * {snap}[r];")
        w.lines += [
            f"      for (int q = 0; q < {width}; ++q) {{",
            "          const double lin[3] = {",
            "              dpb[q][0] - dpw[q][0] - (wb[q][1] * d[2] - wb[q][2] * d[1]),",
            "              dpb[q][1] - dpw[q][1] - (wb[q][2] * d[0] - wb[q][0] * d[2]),",
            "              dpb[q][2] - dpw[q][2] - (wb[q][0] * d[1] - wb[q][1] * d[0])};",
            "          const double ang[3] = {wb[q][0] - ww[q][0], wb[q][1] - ww[q][1],"
            " wb[q][2] - ww[q][2]};",
            "          for (int r = 0; r < 3; ++r) {",
            f"              J[({6 * k} + r) * {width} + q] ="
            f" {W}[r] * lin[0] + {W}[4 + r] * lin[1] + {W}[8 + r] * lin[2];",
            f"              J[({6 * k + 3} + r) * {width} + q] ="
            f" {W}[r] * ang[0] + {W}[4 + r] * ang[1] + {W}[8 + r] * ang[2];",
            "          }",
            "      }",
            "    }",
        ]
    w.lines += ["}", ""]
    return w.lines
