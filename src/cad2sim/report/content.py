"""What the report says, computed from the mechanism: rows of every table, the FK chains, the link
graph's layout.  Everything here is LaTeX-ready text; the template only arranges it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cad2sim.display import DEVIATION, zero_angle, zero_length
from cad2sim.ground.transforms import rpy
from cad2sim.kinematics.dh import DHTable, dh_table, serial_chain
from cad2sim.loads import Loads, conditions
from cad2sim.mechanism import Mechanism
from cad2sim.model.graph import BASE, tree_path
from cad2sim.report.tex import UNITS, escape, identifier, num, pose_matrix, quantity, unit


@dataclass
class Content:
    name: str
    units: str
    sources: list[list[str]] = field(default_factory=list)
    links: list[list[str]] = field(default_factory=list)
    joints: list[list[str]] = field(default_factory=list)
    frames: list[list[str]] = field(default_factory=list)
    variables: list[list[str]] = field(default_factory=list)
    substructures: list[list[str]] = field(default_factory=list)
    couplings: list[list[str]] = field(default_factory=list)
    placement: list[list[str]] = field(default_factory=list)
    chains: list[str] = field(default_factory=list)
    motions: list[str] = field(default_factory=list)
    graph: str = ""
    dh: list[dict] = field(default_factory=list)
    dh_note: str = ""
    has_dynamics: bool = False


def build_content(mech: Mechanism) -> Content:
    m = mech.model
    u = m.units
    c = Content(escape(m.name), f"{unit(u.length)}, {unit(u.angle)}, {unit(u.mass)}")
    for path, digest in zip(m.sources, m.digests, strict=True):
        c.sources.append([escape(path.name), r"\texttt{" + digest[:32] + "}"])
    c.has_dynamics = bool(m.inertials)
    zl, za = zero_length(m), zero_angle(m)
    for link in m.links:
        inertial = m.inertials.get(link.index)
        if inertial is None:
            c.links.append([str(link.index), escape(link.name), "--", "--", "--"])
            continue
        principal = np.linalg.eigvalsh(inertial.inertia) / (u.to_kg * u.to_m**2)
        c.links.append(
            [
                str(link.index),
                escape(link.name),
                quantity(inertial.mass / u.to_kg, u.mass),
                ", ".join(num(v / u.to_m, zero=zl) for v in inertial.com),
                ", ".join(num(v) for v in principal),
            ]
        )
    tree = set(m.tree)
    deviation = {d.joint: d for d in mech.frame_pairs()}
    for joint in m.joints:
        limits_model, limits_si = [], []
        for limit, v in zip(joint.limits, joint.variables, strict=True):
            if limit is None:
                limits_model.append("free")
                limits_si.append("free")
                continue
            f = u.factor(v.quantity)
            si_unit = "rad" if v.quantity == "angle" else "m"
            limits_model.append(
                f"{num(limit[0] / f)}..{quantity(limit[1] / f, u.symbol(v.quantity))}"
            )
            limits_si.append(f"{num(limit[0])}..{quantity(limit[1], si_unit)}")
        c.joints.append(
            [
                f"$J_{{{joint.key[0]},{joint.key[1]}}}$",
                escape(joint.type),
                ", ".join(f"${identifier(v.name)}$" for v in joint.variables) or "--",
                "; ".join(limits_model) or "--",
                "; ".join(limits_si) or "--",
                "tree" if joint.key in tree else "cut",
                quantity(deviation[joint.key].offset / u.to_rad, u.angle, zero=za),
            ]
        )
        d = deviation[joint.key]
        c.placement.append(
            [
                f"$J_{{{joint.key[0]},{joint.key[1]}}}$",
                quantity(d.distance / u.to_m, u.length, DEVIATION, zl),
                quantity(d.axis_angle / u.to_rad, u.angle, DEVIATION, za),
                "yes"
                if d.distance <= m.tolerances.position and d.axis_angle <= m.tolerances.angle
                else "NO",
            ]
        )
    for frame in m.frames:
        T = frame.pose
        angles = rpy(T[:3, :3])
        c.frames.append(
            [
                f"${identifier(frame.name)}$",
                escape(m.link[frame.link].name),
                ", ".join(num(v / u.to_m, zero=zl) for v in T[:3, 3]),
                ", ".join(num(a / u.to_rad, zero=za) for a in angles),
            ]
        )
    passive = {v for s in m.substructures for v in s.passive}
    followers = {c.follower for c in m.couplings}
    for v in m.variables:
        c.variables.append(
            [
                f"${identifier(v.name)}$",
                f"$J_{{{v.joint[0]},{v.joint[1]}}}$",
                escape(v.quantity),
                "passive"
                if v.name in passive
                else ("follower" if v.name in followers else "independent"),
            ]
        )
    quantity_of = {v.name: v.quantity for v in m.variables}
    for coupling in m.couplings:
        f_out, f_in = quantity_of[coupling.follower], quantity_of[coupling.leader]
        ratio = coupling.ratio * u.factor(f_in) / u.factor(f_out)
        ratio_unit = "" if f_out == f_in else f" {unit(u.symbol(f_out))}/{unit(u.symbol(f_in))}"
        c.couplings.append(
            [
                f"${identifier(coupling.follower)}$",
                f"${identifier(coupling.leader)}$",
                num(ratio) + ratio_unit,
                num(coupling.offset / u.factor(f_out)) + f" {unit(u.symbol(f_out))}",
            ]
        )
    for s in m.substructures:
        solver = s.solver_label
        c.substructures.append(
            [
                escape(s.name),
                ", ".join(f"{i}-{j}" for i, j in s.joints),
                ", ".join(f"{i}-{j}" for i, j in s.cut_joints),
                ", ".join(f"${identifier(v)}$" for v in s.inputs),
                ", ".join(f"${identifier(v)}$" for v in s.passive),
                escape(solver),
            ]
        )
    c.chains = _chains(mech)
    c.motions = _motions(mech)
    c.graph = _graph(mech)
    _, why = serial_chain(mech.model)
    if why is None:
        for convention in ("classic", "modified"):
            c.dh.append(_dh(dh_table(mech.model, convention), mech))
    else:
        c.dh_note = escape(f"No Denavit–Hartenberg parameters: {why}.")
    return c


def _chains(mech: Mechanism) -> list[str]:
    """Eq. 14/15 of the paper per frame: its pose as the product of displacements from the base."""
    m = mech.model
    out = []
    for frame in m.frames:
        _, path, _ = tree_path(m.tree, 1, frame.link)
        path = path[::-1]  # from the base down to the frame's link
        factors = []
        previous = None
        for i, j in path:
            joint = m.joint[(i, j)]
            leave = joint.frame(i)
            factors.append(
                r"\mathrm{D}_{" + identifier(leave) + "}"
                if previous is None
                else r"\mathrm{D}_{" + identifier(previous) + r"\to " + identifier(leave) + "}"
            )
            factors.append(
                rf"\mathrm{{D}}_{{{i},{j}}}\,\mathrm{{J}}_{{{i},{j}}}"
                + "("
                + ", ".join(identifier(v.name) for v in joint.variables)
                + ")"
            )
            previous = joint.frame(j)
        if previous is None:
            factors = [r"\mathrm{D}_{" + identifier(frame.name) + "}"]
        elif previous != frame.name:
            factors.append(
                r"\mathrm{D}_{" + identifier(previous) + r"\to " + identifier(frame.name) + "}"
            )
        lines = [r"\,".join(factors[k : k + 4]) for k in range(0, len(factors), 4)]
        out.append(f"P_{{{identifier(frame.name)}}}(q) &= " + r" \\ &\qquad ".join(lines))
    return out


def _motions(mech: Mechanism) -> list[str]:
    """The joint displacement J(q) of each one-variable joint type the mechanism uses."""
    types = sorted({j.type for j in mech.model.joints})
    out = []
    c, s = r"\cos q", r"\sin q"
    if "revolute" in types:
        out.append(
            r"\mathrm{J}_\mathrm{revolute}(q) &= "
            + _m4([[c, "-" + s, "0", "0"], [s, c, "0", "0"], ["0", "0", "1", "0"]])
        )
    if "prismatic" in types:
        out.append(
            r"\mathrm{J}_\mathrm{prismatic}(q) &= "
            + _m4([["1", "0", "0", "0"], ["0", "1", "0", "0"], ["0", "0", "1", "q"]])
        )
    if "screw" in types:
        out.append(
            r"\mathrm{J}_\mathrm{screw}(q) &= "
            + _m4(
                [
                    [c, "-" + s, "0", "0"],
                    [s, c, "0", "0"],
                    ["0", "0", "1", r"\frac{\ell\, q}{2\pi}"],
                ]
            )
        )
    return out


def _m4(rows: list[list[str]]) -> str:
    return (
        r"\begin{pmatrix}"
        + r" \\ ".join(" & ".join(r) for r in [*rows, ["0", "0", "0", "1"]])
        + r"\end{pmatrix}"
    )


def _graph(mech: Mechanism) -> str:
    """TikZ: links as nodes layered by tree depth, tree joints solid, cut joints dashed."""
    m = mech.model
    depth = {BASE: 0}
    for i, j in m.tree:
        depth[j] = depth[i] + 1
    layers: dict[int, list[int]] = {}
    for link in sorted(depth):
        layers.setdefault(depth[link], []).append(link)
    lines = [
        r"\begin{tikzpicture}[link/.style={draw, rounded corners, inner sep=3pt, "
        r"font=\small}, every edge quotes/.style={font=\scriptsize, auto}]"
    ]
    for level, links in layers.items():
        for k, link in enumerate(links):
            x = (k - (len(links) - 1) / 2) * 3.0
            lines.append(
                rf"\node[link] (L{link}) at ({x:.2f}, {-1.6 * level:.2f}) "
                rf"{{$L_{{{link}}}$ {escape(m.link[link].name)}}};"
            )
    tree = set(m.tree)
    for joint in m.joints:
        i, j = joint.key
        style = "" if joint.key in tree else "dashed, "
        lines.append(
            rf"\draw[{style}thick] (L{i}) -- node[midway, fill=white, font=\scriptsize]"
            rf" {{$J_{{{i},{j}}}$}} (L{j});"
        )
    lines.append(r"\end{tikzpicture}")
    return "\n".join(lines)


def _dh(table: DHTable, mech: Mechanism) -> dict:
    u = mech.model.units
    zl, za = zero_length(mech.model), zero_angle(mech.model)
    rows = []
    for n, row in enumerate(table.rows, start=1):
        rows.append(
            [
                str(n),
                f"$J_{{{row.joint.replace('-', ',')}}}$",
                "revolute" if row.kind == "revolute" else "prismatic",
                quantity(row.theta / u.to_rad, u.angle, zero=za)
                + (" $+\\,q$" if row.kind == "revolute" else ""),
                quantity(row.d / u.to_m, u.length, zero=zl)
                + (" $+\\,q$" if row.kind == "prismatic" else ""),
                quantity(row.a / u.to_m, u.length, zero=zl),
                quantity(row.alpha / u.to_rad, u.angle, zero=za),
            ]
        )
    base = table.base.copy()
    tool = table.tool.copy()
    base[:3, 3] /= u.to_m
    tool[:3, 3] /= u.to_m
    return {
        "convention": table.convention,
        "rows": rows,
        "base": pose_matrix(base),
        "tool": pose_matrix(tool),
        "tool_frame": identifier(table.tool_frame),
    }


def loads_content(loads: Loads, figure: str) -> dict:
    """The Loads section: one row per coordinate (peak and RMS force, its share of the effort
    limit, peak speed against the velocity limit), the conditions, what exceeds a limit."""
    units = loads.mechanism.model.units
    rows = []
    for k, name in enumerate(loads.coordinates):
        quantity_name = loads.quantities[k]
        force = r"\newton\metre" if quantity_name == "angle" else r"\newton"
        factor = units.factor(quantity_name)
        speed = UNITS[units.symbol(quantity_name)] + r"\per\second"
        effort, limit = loads.effort[k], loads.speed_limit[k]

        def share(value: float, bound: float) -> str:
            return (
                r"\SI{" + f"{100 * value / bound:.0f}" + r"}{\percent}"
                if np.isfinite(bound)
                else "--"
            )

        rows.append(
            [
                f"${identifier(name)}$",
                r"\SI{" + f"{loads.peak[k]:.4g}" + "}{" + force + "}",
                r"\SI{" + f"{loads.peak_time[k]:.3g}" + r"}{\second}",
                r"\SI{" + f"{loads.rms[k]:.4g}" + "}{" + force + "}",
                r"\SI{" + f"{effort:.4g}" + "}{" + force + "}" if np.isfinite(effort) else "--",
                share(loads.peak[k], effort),
                r"\SI{" + f"{loads.peak_speed[k] / factor:.4g}" + "}{" + speed + "}",
                r"\SI{" + f"{limit / factor:.4g}" + "}{" + speed + "}"
                if np.isfinite(limit)
                else "--",
                share(loads.peak_speed[k], limit),
            ]
        )
    span = loads.time[-1] - loads.time[0]
    return {
        "rows": rows,
        "figure": figure,
        "summary": escape(
            f"Along a path of {len(loads.time)} samples over {span:.3g} s; {conditions(loads)}; "
            f"{loads.derived}."
        )
        .replace("q̇", r"$\dot q$")
        .replace("q̈", r"$\ddot q$"),
        "exceeded": [escape(line) for line in loads.over_limits()],
    }
