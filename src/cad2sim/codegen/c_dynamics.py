"""The C of a model's dynamics: inverse dynamics (recursive Newton–Euler), the mass matrix
(composite rigid bodies) and gravity forces in the coordinates, loops and couplings included.

The spanning tree is walked as a chain of *elements*, one per elementary motion of its joints
(a fixed joint is one element without a variable): element e sits in the frame its motion
leaves, child = parent · K · motion.  Spatial vectors are (v, ω) for motions and (f, n) for
forces, in each element's own axes at its origin (Featherstone's body-frame form); a link's
inertia (m, m·c, I about the link frame's origin) rides on its last element.  The coordinates
reach the tree through the dependence matrix G = d(variables)/d(coordinates) and the loops'
rate term Ġ q̇ — for a closed-form loop x_p = f(u), ẍ_p = f'(u) ü + f''(u) u̇², both derivatives
exact — so τ = Gᵀ τ_tree(v, G q̇, G q̈ + Ġ q̇) and M = Gᵀ M_tree G, as
:mod:`cad2sim.kinematics.dynamics` computes on numpy.  Loops solved by Newton's method in the C
have no closed-form second derivative: their models get no generated dynamics
(:func:`dynamics_supported`), the numpy dynamics answer for them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.codegen.c_newton import NumericLoop
from cad2sim.codegen.c_walks import VECTOR_CALLS, chain_factors
from cad2sim.codegen.c_writer import number
from cad2sim.kinematics.loops.symbolic import Expr
from cad2sim.kinematics.tree import tree_steps
from cad2sim.model.graph import BASE, body_pose

if TYPE_CHECKING:
    from cad2sim.kinematics.model_kinematics import Kinematics

# Spatial algebra on the elements' arrays; small, static inline, with constant axes once
# inlined, so the compiler folds them into straight-line code.
RNEA_HELPERS = """
/* R = K's rotation times the elementary rotation about axis a by angle; p = K's origin */
%(storage)s void element_rot%(sfx)s(const double K[12], int a, %(T)s angle, %(T)s R[9],
                                     %(T)s p[3]) {
%(declare_zero)s    const int b = (a + 1) %% 3, c = (a + 2) %% 3;
    const %(T)s co = %(cos)s(angle), si = %(sin)s(angle);
    for (int r = 0; r < 3; ++r) {
        R[3 * r + a] = %(zero)sK[4 * r + a];
        R[3 * r + b] = co * K[4 * r + b] + si * K[4 * r + c];
        R[3 * r + c] = co * K[4 * r + c] - si * K[4 * r + b];
        p[r] = %(zero)sK[4 * r + 3];
    }
}
/* R = K's rotation; p = K's origin moved by d along K's axis a */
%(storage)s void element_trans%(sfx)s(const double K[12], int a, %(T)s d, %(T)s R[9], %(T)s p[3]) {
%(declare_zero)s    for (int r = 0; r < 3; ++r) {
        R[3 * r] = %(zero)sK[4 * r];
        R[3 * r + 1] = %(zero)sK[4 * r + 1];
        R[3 * r + 2] = %(zero)sK[4 * r + 2];
        p[r] = K[4 * r + 3] + d * K[4 * r + a];
    }
}
/* y = the parent's motion x seen in the child: ω' = Rᵀω, v' = Rᵀ(v + ω × p) */
%(storage)s void motion_in%(sfx)s(const %(T)s R[9], const %(T)s p[3], const %(T)s x[6],
                                   %(T)s y[6]) {
    const %(T)s u[3] = {x[0] + x[4] * p[2] - x[5] * p[1], x[1] + x[5] * p[0] - x[3] * p[2],
                         x[2] + x[3] * p[1] - x[4] * p[0]};
    for (int k = 0; k < 3; ++k) {
        y[k] = R[k] * u[0] + R[3 + k] * u[1] + R[6 + k] * u[2];
        y[3 + k] = R[k] * x[3] + R[3 + k] * x[4] + R[6 + k] * x[5];
    }
}
/* y += the child's force x seen in the parent: f' = R f, n' = R n + p × f' */
%(storage)s void force_out%(sfx)s(const %(T)s R[9], const %(T)s p[3], const %(T)s x[6],
                                   %(T)s y[6]) {
    %(T)s f[3], n[3];
    for (int r = 0; r < 3; ++r) {
        f[r] = R[3 * r] * x[0] + R[3 * r + 1] * x[1] + R[3 * r + 2] * x[2];
        n[r] = R[3 * r] * x[3] + R[3 * r + 1] * x[4] + R[3 * r + 2] * x[5];
    }
    y[0] += f[0]; y[1] += f[1]; y[2] += f[2];
    y[3] += n[0] + p[1] * f[2] - p[2] * f[1];
    y[4] += n[1] + p[2] * f[0] - p[0] * f[2];
    y[5] += n[2] + p[0] * f[1] - p[1] * f[0];
}
/* y = I x for a spatial inertia I = (m, h = m c, Ixx Iyy Izz Ixy Ixz Iyz about the origin) */
%(storage)s void inertia_times%(sfx)s(const double I[10], const %(T)s x[6], %(T)s y[6]) {
    const double *h = I + 1;
    const %(T)s *w = x + 3;
    y[0] = I[0] * x[0] - (h[1] * w[2] - h[2] * w[1]);
    y[1] = I[0] * x[1] - (h[2] * w[0] - h[0] * w[2]);
    y[2] = I[0] * x[2] - (h[0] * w[1] - h[1] * w[0]);
    y[3] = I[4] * w[0] + I[7] * w[1] + I[8] * w[2] + h[1] * x[2] - h[2] * x[1];
    y[4] = I[7] * w[0] + I[5] * w[1] + I[9] * w[2] + h[2] * x[0] - h[0] * x[2];
    y[5] = I[8] * w[0] + I[9] * w[1] + I[6] * w[2] + h[0] * x[1] - h[1] * x[0];
}
/* F += I a + v ×f (I v): the force that moves a body of inertia I with velocity v, acc. a */
%(storage)s void body_force%(sfx)s(const double I[10], const %(T)s v[6], const %(T)s a[6],
                                    %(T)s F[6]) {
    %(T)s m[6], Ia[6];
    inertia_times%(sfx)s(I, v, m);
    inertia_times%(sfx)s(I, a, Ia);
    const %(T)s *w = v + 3;
    F[0] += Ia[0] + w[1] * m[2] - w[2] * m[1];
    F[1] += Ia[1] + w[2] * m[0] - w[0] * m[2];
    F[2] += Ia[2] + w[0] * m[1] - w[1] * m[0];
    F[3] += Ia[3] + v[1] * m[2] - v[2] * m[1] + w[1] * m[5] - w[2] * m[4];
    F[4] += Ia[4] + v[2] * m[0] - v[0] * m[2] + w[2] * m[3] - w[0] * m[5];
    F[5] += Ia[5] + v[0] * m[1] - v[1] * m[0] + w[0] * m[4] - w[1] * m[3];
}
/* A += V ×m S for the unit motion S of an element (kind 0 rotation, 1 translation, axis a),
   times s: rotation (v × e_a, ω × e_a), translation (ω × e_a, 0) */
%(storage)s void axis_rate%(sfx)s(const %(T)s V[6], int kind, int a, %(T)s s, %(T)s A[6]) {
    const int b = (a + 1) %% 3, c = (a + 2) %% 3;
    const %(T)s *lead = kind == 0 ? V : V + 3;
    A[b] += s * lead[c];
    A[c] -= s * lead[b];
    if (kind == 0) {
        A[3 + b] += s * V[3 + c];
        A[3 + c] -= s * V[3 + b];
    }
}
"""
CRBA_HELPERS = """/* y += the child's inertia I seen in the parent (R, p): h' = R h + m p,
   I' = R I Rᵀ − ([p][h'_rot] + [h'_rot][p] + m [p]²) with h'_rot = R h */
%(storage)s void inertia_out(const double R[9], const double p[3], const double I[10],
                              double y[10]) {
    const double m = I[0];
    const double J[9] = {I[4], I[7], I[8], I[7], I[5], I[9], I[8], I[9], I[6]};
    double RJ[9], RJR[9], h[3];
    for (int r = 0; r < 3; ++r) {
        h[r] = R[3 * r] * I[1] + R[3 * r + 1] * I[2] + R[3 * r + 2] * I[3];
        for (int c = 0; c < 3; ++c)
            RJ[3 * r + c] = R[3 * r] * J[c] + R[3 * r + 1] * J[3 + c] + R[3 * r + 2] * J[6 + c];
    }
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c)
            RJR[3 * r + c] = RJ[3 * r] * R[3 * c] + RJ[3 * r + 1] * R[3 * c + 1]
                           + RJ[3 * r + 2] * R[3 * c + 2];
    const double pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2], ph = p[0] * h[0] + p[1] * h[1]
                    + p[2] * h[2];
    /* [a][b] + [b][a] = b aᵀ + a bᵀ − 2 (a·b) 1, and [p]² = p pᵀ − |p|² 1 */
    const int row[6] = {0, 1, 2, 0, 0, 1}, col[6] = {0, 1, 2, 1, 2, 2};
    y[0] += m;
    for (int k = 0; k < 3; ++k) y[1 + k] += h[k] + m * p[k];
    for (int k = 0; k < 6; ++k) {
        const int r = row[k], c = col[k];
        const double one = r == c ? 1.0 : 0.0;
        y[4 + k] += RJR[3 * r + c] - (h[r] * p[c] + p[r] * h[c] - 2.0 * ph * one)
                  - m * (p[r] * p[c] - pp * one);
    }
}
/* y = I S s for the unit motion S of an element: a column of the 6x6 inertia */
%(storage)s void inertia_axis(const double I[10], int kind, int a, double s, double y[6]) {
    double x[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
    x[kind == 0 ? 3 + a : a] = s;
    inertia_times(I, x, y);
}
"""
SCALAR_VALUES = {
    "T": "double",
    "sfx": "",
    "cos": "cos",
    "sin": "sin",
    "zero": "",
    "declare_zero": "",
}
LANE_VALUES = {
    "T": "REAL",
    "sfx": "_l",
    "cos": "COS",
    "sin": "SIN",
    "zero": "zero + ",
    "declare_zero": "    const REAL zero = {0};\n",
}


@dataclass(frozen=True)
class Element:
    """One elementary motion of the tree (or a fixed joint): its parent element (-1: the base),
    the constant K before it (identity after a joint's first motion), and what moves it."""

    parent: int
    K: np.ndarray  # (4, 4)
    kind: int  # 0 rotation, 1 translation, -1 fixed
    axis: int
    variable: int  # index in the full variable vector; -1 for fixed
    scale: float
    link: int | None  # the link whose inertia rides on this element (its joint's last)


def elements(kin: Kinematics) -> list[Element]:
    """The tree as elementary motions, parents before children."""
    model = kin.model
    column = {v.name: n for n, v in enumerate(model.variables)}
    out: list[Element] = []
    last = {BASE: -1}
    for step in tree_steps(model, model.tree, column):
        K = step.K_T.T
        parent = last[step.parent]
        if not step.motions:
            out.append(Element(parent, K, -1, 0, -1, 0.0, step.child))
        for m, motion in enumerate(step.motions):
            final = m == len(step.motions) - 1
            out.append(
                Element(
                    parent,
                    K if m == 0 else np.eye(4),
                    0 if motion.kind == "rot" else 1,
                    motion.axis,
                    step.columns.start + motion.variable,
                    motion.scale,
                    step.child if final else None,
                )
            )
            parent = len(out) - 1
        last[step.child] = len(out) - 1
    return out


def dynamics_supported(kin: Kinematics, loops: dict[str, dict[str, Expr] | NumericLoop]) -> bool:
    """Whether the generated C has dynamics: every loop solved in closed form (or none)."""
    return not any(isinstance(plan, NumericLoop) for plan in loops.values())


def link_inertia(kin: Kinematics, link: int) -> list[float]:
    """(m, m c, I about the origin: xx yy zz xy xz yz) in the link's body frame, SI."""
    model = kin.model
    inertial = model.inertials.get(link)
    if inertial is None:
        return [0.0] * 10
    T = body_pose(model, link)
    R, p = T[:3, :3], T[:3, 3]
    c = R.T @ (np.asarray(inertial.com) - p)
    m = inertial.mass
    I = R.T @ np.asarray(inertial.inertia) @ R + m * (c @ c * np.eye(3) - np.outer(c, c))
    return [m, *(m * c), I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


def dynamics_source(
    kin: Kinematics,
    loops: dict[str, dict[str, Expr] | NumericLoop],
    storage: str,
    public: str,
    prefix: str,
    constant: str,
) -> list[str]:
    """The helpers, the tree's RNEA and CRBA, the chain to the coordinates, and the public
    ``inverse_dynamics``, ``mass_matrix`` and ``gravity`` (``public``: their declaration up to
    the name, ``prefix`` the name's prefix; ``constant`` how tables are declared)."""
    model = kin.model
    items = elements(kin)
    ne, dof = len(items), kin.dof
    inline = f"{storage} inline" if storage == "static" else storage
    lines = [
        RNEA_HELPERS % {"storage": inline, **SCALAR_VALUES},
        CRBA_HELPERS % {"storage": inline},
    ]
    for e, item in enumerate(items):
        values = ", ".join(number(x) for x in item.K[:3].ravel())
        lines.append(f"{constant} double K{e}[12] = {{{values}}};")
    links = [i.link for i in items if i.link is not None and i.link in model.inertials]
    rows = ["{" + ", ".join(number(x) for x in link_inertia(kin, link)) + "}" for link in links]
    slot = {link: k for k, link in enumerate(links)}
    if links:  # a model without inertials has none: every force is zero
        lines.append(f"{constant} double INERTIA[{len(links)}][10] = {{{', '.join(rows)}}};")
    lines.append("")

    def place(e: Element, k: int) -> str:
        return _place(e, k, "", "0.0")

    lines += tree_dynamics(kin, items, slot, storage, SCALAR_VALUES)

    # --- the tree's mass matrix --------------------------------------------------------
    body = [
        f"{storage} void tree_mass_matrix(const double v[], double M[]) {{",
        f"    double R[{ne}][9], p[{ne}][3], IC[{ne}][10], f[6], up[6];",
        "    for (int i = 0; i < NV * NV; ++i) M[i] = 0.0;",
    ]
    for k, e in enumerate(items):
        body.append(f"    {place(e, k)}")
        body.append(f"    for (int i = 0; i < 10; ++i) IC[{k}][i] = 0.0;")
        if e.link is not None and e.link in model.inertials:
            body.append(
                f"    for (int i = 0; i < 10; ++i) IC[{k}][i] = INERTIA[{slot[e.link]}][i];"
            )
    for k in reversed(range(ne)):
        e = items[k]
        if e.parent >= 0:
            body.append(f"    inertia_out(R[{k}], p[{k}], IC[{k}], IC[{e.parent}]);")
    for k, e in enumerate(items):
        if e.kind == -1:
            continue
        j = e.variable
        body.append(f"    inertia_axis(IC[{k}], {e.kind}, {e.axis}, {number(e.scale)}, f);")
        body.append(f"    M[{j} * NV + {j}] += {number(e.scale)} * f[{axis_index(e)}];")
        a = k
        while items[a].parent >= 0:
            body.append("    for (int i = 0; i < 6; ++i) up[i] = 0.0;")
            body.append(f"    force_out(R[{a}], p[{a}], f, up);")
            body.append("    for (int i = 0; i < 6; ++i) f[i] = up[i];")
            a = items[a].parent
            ancestor = items[a]
            if ancestor.kind != -1:
                i = ancestor.variable
                share = f"{number(ancestor.scale)} * f[{axis_index(ancestor)}]"
                body.append(f"    M[{i} * NV + {j}] += {share}; M[{j} * NV + {i}] += {share};")
    body += ["    (void)v; (void)f; (void)up;", "}", ""]
    lines += body

    # --- from the coordinates to the variables -------------------------------------------
    direct = not model.couplings and not model.substructures and dof == len(model.variables)
    if not direct:  # else the coordinates are the variables: G is the identity
        lines += _chain_source(kin, loops, storage, SCALAR_VALUES)

    # --- public ----------------------------------------------------------------------------
    nan_tau = f"for (int i = 0; i < {dof}; ++i) tau[i] = NAN;"
    if direct:
        lines += [
            f"{public}inverse_dynamics(const double q[], const double qd[], const double qdd[], "
            "const double g[3], double tau[]) {",
            "    double v[NV], dv[NV * DV];",
            "    const int failed = assemble(q, v, dv);",
            "    tree_dynamics(v, qd, qdd, g, tau);",
            f"    if (failed) {nan_tau}",
            "    return failed;",
            "}",
            "",
        ]
    else:
        lines += [
            f"{public}inverse_dynamics(const double q[], const double qd[], const double qdd[], "
            "const double g[3], double tau[]) {",
            f"    double v[NV], dv[NV * DV], vd[NV], vdd[NV], b[NV], t[NV], G[NV * {dof}];",
            "    const int failed = assemble(q, v, dv);",
            "    chain(dv, G);",
            "    for (int i = 0; i < NV; ++i) {",
            "        vd[i] = 0.0;",
            f"        for (int n = 0; n < {dof}; ++n) vd[i] += G[i * {dof} + n] * qd[n];",
            "    }",
            "    rate_term(v, dv, vd, b);",
            "    for (int i = 0; i < NV; ++i) {",
            "        vdd[i] = b[i];",
            f"        for (int n = 0; n < {dof}; ++n) vdd[i] += G[i * {dof} + n] * qdd[n];",
            "    }",
            "    tree_dynamics(v, vd, vdd, g, t);",
            f"    for (int n = 0; n < {dof}; ++n) {{",
            "        tau[n] = 0.0;",
            f"        for (int i = 0; i < NV; ++i) tau[n] += G[i * {dof} + n] * t[i];",
            "    }",
            f"    if (failed) {nan_tau}",
            "    return failed;",
            "}",
            "",
        ]
    lines += [
        f"{public}gravity(const double q[], const double g[3], double tau[]) {{",
        f"    const double zero[{dof}] = {{0.0}};",
        f"    return {prefix}inverse_dynamics(q, zero, zero, g, tau);",
        "}",
        "",
        f"{public}mass_matrix(const double q[], double M[]) {{",
        *(
            [
                "    double v[NV], dv[NV * DV];",
                "    const int failed = assemble(q, v, dv);",
                "    tree_mass_matrix(v, M);",
                f"    if (failed) for (int i = 0; i < {dof * dof}; ++i) M[i] = NAN;",
            ]
            if direct
            else [
                f"    double v[NV], dv[NV * DV], G[NV * {dof}], Mt[NV * NV], MG[NV * {dof}];",
                "    const int failed = assemble(q, v, dv);",
                "    chain(dv, G);",
                "    tree_mass_matrix(v, Mt);",
                "    for (int i = 0; i < NV; ++i)",
                f"        for (int n = 0; n < {dof}; ++n) {{",
                f"            MG[i * {dof} + n] = 0.0;",
                "            for (int k = 0; k < NV; ++k)",
                f"                MG[i * {dof} + n] += Mt[i * NV + k] * G[k * {dof} + n];",
                "        }",
                f"    for (int a = 0; a < {dof}; ++a)",
                f"        for (int n = 0; n < {dof}; ++n) {{",
                "            double sum = 0.0;",
                "            for (int i = 0; i < NV; ++i)",
                f"                sum += G[i * {dof} + a] * MG[i * {dof} + n];",
                f"            M[a * {dof} + n] = failed ? NAN : sum;",
                "        }",
            ]
        ),
        "    return failed;",
        "}",
        "",
    ]
    return lines


def dynamics_declarations(name: str) -> list[str]:
    """The header's declarations of the dynamics functions, with their units."""
    return [
        "",
        "/* Dynamics (SI; g: gravity in m/s^2, world axes, e.g. {0, 0, -9.81}): the generalized",
        " * forces of the coordinates (N m or N; with closed loops those of the actuated inputs),",
        " * the mass matrix (row-major DOF x DOF) and the forces that hold q still.  Return 1",
        " * (and NaN) where a loop cannot be assembled. */",
        f"int {name}_inverse_dynamics(const double q[], const double qd[], const double qdd[],",
        "                           const double g[3], double tau[]);",
        f"int {name}_mass_matrix(const double q[], double M[]);",
        f"int {name}_gravity(const double q[], const double g[3], double tau[]);",
    ]


def _chain_source(
    kin: Kinematics,
    loops: dict[str, dict[str, Expr] | NumericLoop],
    storage: str,
    values: dict[str, str],
) -> list[str]:
    """``chain(dv, G)``: the dependence matrix G (NV x DOF) from the passive derivatives;
    ``rate_term(v, dv, vd, b)``: the variables' accelerations Ġ q̇ while the coordinates'
    are zero — couplings follow their leaders, closed-form loops add f''(u) u̇².  In the value
    type of ``values`` (the lanes' names end in ``_l`` and call the vector math)."""
    model = kin.model
    column = {v.name: n for n, v in enumerate(model.variables)}
    index = {c.name: n for n, c in enumerate(model.coordinates)}
    T, sfx, dof = values["T"], values["sfx"], kin.dof
    calls = VECTOR_CALLS if sfx else None
    lines = [
        f"{storage} void chain{sfx}(const {T} dv[], {T} G[]) {{",
        f"    const {T} zero = {{0}};",
        f"    for (int i = 0; i < NV * {dof}; ++i) G[i] = zero;",
    ]
    for variable, terms in chain_factors(kin, column).items():
        for coordinate, factor in terms:
            lines.append(f"    G[{column[variable]} * {dof} + {index[coordinate]}] += 1.0{factor};")
    lines += ["    (void)dv;", "}", ""]
    lines += [
        f"{storage} void rate_term{sfx}(const {T} v[], const {T} dv[], const {T} vd[], {T} b[]) {{",
        f"    const {T} zero = {{0}};",
        "    for (int i = 0; i < NV; ++i) b[i] = zero;",
    ]
    for coupling in model.couplings:
        lines.append(
            f"    b[{column[coupling.follower]}] = {number(coupling.ratio)} * "
            f"b[{column[coupling.leader]}];"
        )
    for sub in model.substructures:
        plan = loops[sub.name]
        assert not isinstance(plan, NumericLoop), "dynamics_supported() is checked first"
        (u,) = sub.inputs
        iu = column[u]
        for name, expression in plan.items():
            curvature = expression.derivative().derivative().text(f"v[{iu}]", calls)
            ip = column[name]
            lines.append(
                f"    b[{ip}] = dv[{ip} * DV] * b[{iu}] + ({curvature}) * vd[{iu}] * vd[{iu}];"
            )
    lines += ["    (void)v; (void)dv; (void)vd;", "}", ""]
    return lines


def _place(e: Element, k: int, sfx: str, zero: str) -> str:
    """The statement that computes element k's transform (R[k], p[k]) from its parent's."""
    if e.kind == -1:
        return f"element_trans{sfx}(K{k}, 0, {zero}, R[{k}], p[{k}]);"
    value = f"v[{e.variable}]" if e.scale == 1.0 else f"{number(e.scale)} * v[{e.variable}]"
    helper = "element_rot" if e.kind == 0 else "element_trans"
    return f"{helper}{sfx}(K{k}, {e.axis}, {value}, R[{k}], p[{k}]);"


def axis_index(e: Element) -> int:
    """Where an element's unit motion sits in a spatial vector (v, ω)."""
    return 3 + e.axis if e.kind == 0 else e.axis


def tree_dynamics(
    kin: Kinematics,
    items: list[Element],
    slot: dict[int, int],
    storage: str,
    values: dict[str, str],
) -> list[str]:
    """``tree_dynamics(v, vd, vdd, g, tau)``: the spanning tree's recursive Newton–Euler over
    its elements, in the value type of ``values`` (``SCALAR_VALUES`` or ``LANE_VALUES``)."""
    model = kin.model
    T, sfx = values["T"], values["sfx"]
    ne = len(items)

    def place(e: Element, k: int) -> str:
        return _place(e, k, sfx, "zero")

    body = [
        f"{storage} void tree_dynamics{sfx}(const {T} v[], const {T} vd[], const {T} vdd[],"
        f" const double g[3], {T} tau[]) {{",
        f"    {T} R[{ne}][9], p[{ne}][3], V[{ne}][6], A[{ne}][6], F[{ne}][6];",
        f"    const {T} zero = {{0}};",
        f"    {T} rest[6], base[6];  /* gravity as the base accelerating up */",
        "    for (int i = 0; i < 6; ++i) rest[i] = base[i] = zero;",
        "    for (int i = 0; i < 3; ++i) base[i] = zero - g[i];",
        "    for (int i = 0; i < NV; ++i) tau[i] = zero;",
    ]
    for k, e in enumerate(items):
        parent_v = "rest" if e.parent < 0 else f"V[{e.parent}]"
        parent_a = "base" if e.parent < 0 else f"A[{e.parent}]"
        body.append(f"    {place(e, k)}")
        body.append(f"    motion_in{sfx}(R[{k}], p[{k}], {parent_v}, V[{k}]);")
        body.append(f"    motion_in{sfx}(R[{k}], p[{k}], {parent_a}, A[{k}]);")
        if e.kind != -1:
            s = number(e.scale)
            body.append(f"    V[{k}][{axis_index(e)}] += {s} * vd[{e.variable}];")
            body.append(f"    A[{k}][{axis_index(e)}] += {s} * vdd[{e.variable}];")
            body.append(
                f"    axis_rate{sfx}(V[{k}], {e.kind}, {e.axis}, {s} * vd[{e.variable}], A[{k}]);"
            )
        body.append(f"    for (int i = 0; i < 6; ++i) F[{k}][i] = zero;")
        if e.link is not None and e.link in model.inertials:
            body.append(f"    body_force{sfx}(INERTIA[{slot[e.link]}], V[{k}], A[{k}], F[{k}]);")
    for k in reversed(range(ne)):
        e = items[k]
        if e.kind != -1:
            body.append(f"    tau[{e.variable}] += {number(e.scale)} * F[{k}][{axis_index(e)}];")
        if e.parent >= 0:
            body.append(f"    force_out{sfx}(R[{k}], p[{k}], F[{k}], F[{e.parent}]);")
    body += ["    (void)rest; (void)v;", "}", ""]
    return body


def dynamics_lanes_source(kin: Kinematics, loops: dict[str, dict[str, Expr] | NumericLoop]) -> str:
    """The kernel's SIMD batch of inverse dynamics, LANES configurations per walk:
    ``lanes_inverse_dynamics(begin, end, Q, QD, QDD, g, TAU)``, over the tree's RNEA in
    ``REAL`` values and the lanes' ``gather`` (:mod:`cad2sim.codegen.c_walks`).  Compiled only
    inside the kernel, after the scalar source (its tables) and the lanes walks."""
    model = kin.model
    items = elements(kin)
    links = [i.link for i in items if i.link is not None and i.link in model.inertials]
    slot = {link: k for k, link in enumerate(links)}
    dof = kin.dof
    direct = not model.couplings and not model.substructures and dof == len(model.variables)
    lines = [RNEA_HELPERS % {"storage": "static inline", **LANE_VALUES}]
    lines += tree_dynamics(kin, items, slot, "static", LANE_VALUES)
    if not direct:
        lines += _chain_source(kin, loops, "static", LANE_VALUES)
    lines += [
        "int lanes_inverse_dynamics(long begin, long end, const double *Q, const double *QD,",
        "                           const double *QDD, const double *g, double *TAU) {",
        "    int status = 0, bad;",
        f"    REAL v[NV], dv[NV * DV], qd[{dof}], qdd[{dof}], t[NV];",
        *(
            []
            if direct
            else [f"    REAL vd[NV], vdd[NV], b[NV], G[NV * {dof}];", "    const REAL zero = {0};"]
        ),
        "    for (long i = begin; i < end; i += LANES) {",
        "        const int n = end - i < LANES ? (int)(end - i) : LANES;",
        "        status |= gather(i, n, Q, v, dv, &bad);",
        "        for (int l = 0; l < LANES; ++l) {",
        f"            const size_t row = (size_t)(i + (l < n ? l : n - 1)) * {dof};",
        f"            for (int k = 0; k < {dof}; ++k) {{",
        "                qd[k][l] = QD[row + k];",
        "                qdd[k][l] = QDD[row + k];",
        "            }",
        "        }",
        *(
            ["        tree_dynamics_l(v, qd, qdd, g, t);"]
            if direct
            else [
                "        chain_l(dv, G);",
                "        for (int r = 0; r < NV; ++r) {",
                "            vd[r] = zero;",
                f"            for (int k = 0; k < {dof}; ++k) vd[r] += G[r * {dof} + k] * qd[k];",
                "        }",
                "        rate_term_l(v, dv, vd, b);",
                "        for (int r = 0; r < NV; ++r) {",
                "            vdd[r] = b[r];",
                f"            for (int k = 0; k < {dof}; ++k) vdd[r] += G[r * {dof} + k] * qdd[k];",
                "        }",
                "        tree_dynamics_l(v, vd, vdd, g, t);",
            ]
        ),
        "        for (int l = 0; l < n; ++l) {",
        f"            double *tau = TAU + (size_t)(i + l) * {dof};",
        f"            for (int k = 0; k < {dof}; ++k) {{",
        *(
            ["                tau[k] = (bad >> l & 1) ? NAN : t[k][l];"]
            if direct
            else [
                "                double sum = 0.0;",
                "                for (int r = 0; r < NV; ++r)",
                f"                    sum += G[r * {dof} + k][l] * t[r][l];",
                "                tau[k] = (bad >> l & 1) ? NAN : sum;",
            ]
        ),
        "            }",
        "        }",
        "    }",
        "    return status;",
        "}",
        "",
    ]
    return "\n".join(lines)
