"""``cad2sim check`` and ``cad2sim fk``: the model's report and its forward kinematics."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.markup import escape
from rich.table import Table

from cad2sim.cli.app import (
    ModelArg,
    TrustOption,
    UnitsChoice,
    _clean,
    _factors,
    _json_text,
    _parse_q,
    _q_text,
    _run,
    _unit,
    app,
    err,
    load_model,
    out,
    table,
)
from cad2sim.display import (
    deviation_text,
    fixed_text,
    value_text,
    zero_angle,
    zero_length,
    zero_of,
)
from cad2sim.ground.text import inert
from cad2sim.ground.transforms import matrix_to_quat
from cad2sim.ground.units import Units
from cad2sim.mechanism import Mechanism
from cad2sim.model.model import Coupling, Joint, Model
from cad2sim.model.naming import JointFrameName, parse_frame_name
from cad2sim.validation.plausibility import inertial_warnings


@app.command()
def check(model: ModelArg, trust: TrustOption = False) -> None:
    """Validate a model and report links, joints, tree, coordinates and frame placement."""
    mech = load_model(model, trust)
    m = mech.model
    u = m.units
    out.print(
        f"[bold]{m.name}[/]: {len(m.links)} link{'s' * (len(m.links) != 1)}, "
        f"{len(m.joints)} joint{'s' * (len(m.joints) != 1)}, "
        f"{mech.dof} coordinate{'s' * (mech.dof != 1)}; units {u.length}, {u.angle}, {u.mass}"
    )

    links = table("Links")
    for column in ("link", "name", "entered by", "frames", "mesh", f"mass [{u.mass}]"):
        links.add_column(escape(column))
    frames_on = {link.index: 0 for link in m.links}
    for frame in m.frames:
        frames_on[frame.link] += 1
    for link in m.links:
        key = m.parent.get(link.index)
        inertial = m.inertials.get(link.index)
        links.add_row(
            str(link.index),
            escape(link.name),
            "base" if key is None else f"J {key[0]}-{key[1]}",
            str(frames_on[link.index]),
            _mesh_text(mech, link.index),
            value_text(inertial.mass / u.to_kg, 0.0) if inertial else "-",
        )
    out.print(links)

    joints = table(
        f"Joints and frame pairs (tolerance {m.tolerances.position / u.to_m:g} "
        f"{u.length}, {m.tolerances.angle / u.to_rad:g} {u.angle})"
    )
    for column in (
        "joint",
        "name",
        "type",
        "variables",
        "limits",
        "in tree",
        f"origin gap [{u.length}]",
        f"z angle [{u.angle}]",
        f"offset D [{u.angle}]",
    ):
        joints.add_column(escape(column))
    tree = set(m.tree)
    for joint, dev in zip(m.joints, mech.frame_pairs(), strict=True):
        joints.add_row(
            joint.label,
            joint.name,
            joint.type,
            ", ".join(v.name for v in joint.variables) or "-",
            _limits_text(joint, u),
            "yes" if joint.key in tree else "cut",
            deviation_text(dev.distance / u.to_m, zero_length(m)),
            deviation_text(dev.axis_angle / u.to_rad, zero_angle(m)),
            value_text(dev.offset / u.to_rad, zero_angle(m)),
        )
    out.print(joints)
    out.print(f"tree: {', '.join(f'{i}-{j}' for i, j in m.tree)}")
    if m.substructures:
        out.print(_substructure_table(mech))
    out.print(f"coordinates: {', '.join(mech.coordinates)}")
    if m.couplings:
        out.print("couplings: " + "; ".join(_coupling_text(m, c) for c in m.couplings))
    interest = [f.name for f in m.frames if not _is_joint_frame(f.name)]
    out.print(f"frames of interest: {', '.join(interest) or '-'}")
    missing = [
        link.name + (f" ({m.no_mesh[link.index]})" if link.index in m.no_mesh else "")
        for link in m.links
        if link.index not in m.meshes
    ]
    if missing:
        out.print(f"links without a mesh: {escape(', '.join(missing))}")
    no_mass = [link.name for link in m.links if link.index not in m.inertials]
    if no_mass:
        out.print(f"links without dynamics: {', '.join(no_mass)}")
    for warning in inertial_warnings(m):
        err.print(f"[yellow]warning:[/] {escape(inert(warning))}")
    out.print("[green]ok[/]: every frame is named by the rules and every joint's frames agree")
    if m.draft:
        out.print(
            f"[yellow]draft[/]: {len(m.draft)} guess{'es' if len(m.draft) != 1 else ''} to "
            f"decide (then delete the draft: section of the spec):"
        )
        for where, what in m.draft:
            out.print(f"  {escape(inert(where))}: {escape(inert(what))}")


@app.command()
def fk(
    model: ModelArg,
    trust: TrustOption = False,
    q: Annotated[
        str,
        typer.Option(
            "--q", help="Coordinates, space or comma separated, in the order 'check' lists them."
        ),
    ] = "",
    units: Annotated[
        UnitsChoice,
        typer.Option(
            help="Units of --q and of the printed positions: the model's (e.g. mm, deg) or SI."
        ),
    ] = UnitsChoice.model,
    frames: Annotated[
        str, typer.Option(help="Comma-separated frames to report (default all).")
    ] = "",
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON with 4x4 poses.")] = False,
) -> None:
    """Poses of the frames at configuration --q (zero configuration when omitted)."""
    mech = load_model(model, trust)
    m, u = mech.model, mech.model.units
    si = units is UnitsChoice.si
    values = _run(lambda: _parse_q(q, mech, si))
    wanted = [f.strip() for f in frames.split(",") if f.strip()] or None
    config = values * _factors(m.coordinates, u, si)
    full = _run(lambda: mech.solve(config))
    poses = _run(lambda: mech.fk(config, frames=wanted))
    passive = [
        (v, value / _factors((v,), u, si)[0])
        for v, value in zip(m.variables, full, strict=True)
        if v.name not in mech.coordinates
    ]
    length = 1.0 if si else u.to_m
    length_unit = "m" if si else u.length
    if as_json:
        frames_json = {}
        for name, T in poses.items():
            P = T.copy()
            P[:3, 3] /= length
            frames_json[name] = [[_clean(v) for v in row] for row in P.tolist()]
        document = {
            "units": {  # length: of the frames' translations (4x4 world poses)
                "length": length_unit,
                "q": {v.name: _unit(v.quantity, u, si) for v in m.coordinates},
                "passive": {v.name: _unit(v.quantity, u, si) for v, _ in passive},
            },
            "q": dict(zip(mech.coordinates, (_clean(v) for v in values), strict=True)),
            "passive": {v.name: _clean(value) for v, value in passive},
            "frames": frames_json,
        }
        print(_json_text(document))  # plain JSON: never wrapped or styled
        return
    zero = zero_length(m) * (u.to_m if si else 1.0)
    pose_table = table(f"{escape(mech.name)} at q = ({_q_text(values, mech, si)})")
    for column in (
        "frame",
        "link",
        f"x [{length_unit}]",
        f"y [{length_unit}]",
        f"z [{length_unit}]",
        "qw",
        "qx",
        "qy",
        "qz",
    ):
        pose_table.add_column(
            escape(column), justify="left" if column in ("frame", "link") else "right"
        )
    for name, T in poses.items():
        position = T[:3, 3] / length
        quaternion = matrix_to_quat(T[:3, :3])
        pose_table.add_row(
            escape(name),
            escape(m.link[m.frame[name].link].name),
            *(fixed_text(v, zero) for v in position),
            *(fixed_text(v, QUATERNION_ZERO) for v in quaternion),
        )
    out.print(pose_table)
    if passive:
        out.print(
            f"passive ({'closed loops' if m.substructures else 'couplings'}"
            f"{' and couplings' if m.substructures and m.couplings else ''}): "
            + ", ".join(
                f"{v.name} = {value_text(value, _zero(m, v.quantity, si))} "
                f"{_unit(v.quantity, u, si)}"
                for v, value in passive
            )
        )


QUATERNION_ZERO = 5e-7  # below the last printed decimal


def _coupling_text(m: Model, c: Coupling) -> str:
    """``q_1_3 = -0.4 · q_1_2`` in the model's units."""
    quantity = {v.name: v.quantity for v in m.variables}
    u = m.units
    f_out, f_in = quantity[c.follower], quantity[c.leader]
    ratio = c.ratio * u.factor(f_in) / u.factor(f_out)
    unit = "" if f_out == f_in else f" {u.symbol(f_out)}/{u.symbol(f_in)}"
    text = f"{c.follower} = {ratio:.6g}{unit} · {c.leader}"
    if c.offset:
        text += f" + {c.offset / u.factor(f_out):.6g} {u.symbol(f_out)}"
    return text


def _zero(m: Model, quantity: str, si: bool) -> float:
    return zero_of(m, quantity) * (m.units.factor(quantity) if si else 1.0)


def _mesh_text(mech: Mechanism, link: int) -> str:
    """The mesh file of a link, or "CAD" when its shape is tessellated from the CAD file."""
    m = mech.model
    if link not in m.meshes:
        return "-"
    path = m.meshes[link]
    inside = m.folder is not None and path.resolve().is_relative_to(m.folder.resolve())
    return escape(path.name) if inside else "CAD"


def _substructure_table(mech: Mechanism) -> Table:
    """Each closed-loop substructure: its joints, inputs, passive variables and how well its cut
    joints close at the CAD configuration."""
    m, u = mech.model, mech.model.units
    deviation = {d.joint: d for d in mech.frame_pairs()}
    subs = table("Substructures (closed loops)")
    for column in (
        "name",
        "solver",
        "joints",
        "cut joints",
        "inputs",
        "passive",
        f"closure at CAD pose [{u.length}, {u.angle}]",
    ):
        subs.add_column(escape(column))
    for sub in m.substructures:
        gap = max(deviation[k].distance for k in sub.cut_joints) / u.to_m
        angle = max(deviation[k].axis_angle for k in sub.cut_joints) / u.to_rad
        solver = sub.solver_label
        subs.add_row(
            sub.name,
            solver,
            ", ".join(f"{i}-{j}" for i, j in sub.joints),
            ", ".join(f"{i}-{j}" for i, j in sub.cut_joints),
            ", ".join(sub.inputs),
            ", ".join(sub.passive),
            f"{deviation_text(gap, zero_length(m))}, {deviation_text(angle, zero_angle(m))}",
        )
    return subs


def _limits_text(joint: Joint, u: Units) -> str:
    parts = []
    for limit, v in zip(joint.limits, joint.variables, strict=True):
        if limit is None:
            parts.append("free")
        else:
            f = u.factor(v.quantity)
            parts.append(f"{limit[0] / f:g}..{limit[1] / f:g} {u.symbol(v.quantity)}")
    return "; ".join(parts) or "-"


def _is_joint_frame(name: str) -> bool:
    return isinstance(parse_frame_name(name), JointFrameName)
