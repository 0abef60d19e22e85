"""``cad2sim import-freecad`` on a FreeCAD 1.0 built-in Assembly: the mechanism
:mod:`cad2sim.io.freecad_kinematics` reads from it, written as a draft model folder (spec with
what was read and proposed in comments, frames.csv, a mesh per link)."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import yaml

from cad2sim.drafts.loop_inputs import propose_inputs
from cad2sim.drafts.writing import (
    comment,
    draft_section,
    entry,
    finish_draft,
    write_frames,
    yaml_line,
)
from cad2sim.errors import ModelError
from cad2sim.io.cad_names import identifier
from cad2sim.io.freecad_assembly import COUPLINGS, JOINT_TYPE
from cad2sim.io.freecad_kinematics import CadKinematics, read_kinematics
from cad2sim.io.freecad_shapes import component_mesh
from cad2sim.kinematics.loops.mobility import Choice
from cad2sim.staging import staged
from cad2sim.text import inert


def import_builtin(path: Path, folder: Path, force: bool = False) -> list[str]:
    """Write the draft model folder of a FreeCAD 1.0 Assembly; returns notes for the user.

    Raises:
        ModelError: the file cannot be read, or its joints cannot be drafted.
        ExportError: files cad2sim did not write are in the way (without ``force``).
    """
    kinematics = read_kinematics(path)
    label = Path(path).name
    notes = list(kinematics.notes)
    choices = _loop_inputs(kinematics)
    folder.parent.mkdir(parents=True, exist_ok=True)
    with staged(folder.parent, ".cad2sim-import-") as staging:
        write_frames(staging / "frames.csv", kinematics.frames)
        (staging / "mechanism.yaml").write_text(_spec(label, kinematics, choices))
        meshes = {
            kinematics.labels[n - 1]: partial(component_mesh, kinematics.assembly.files, part)
            for n, part in kinematics.parts.items()
        }
        finish_draft(staging, folder, force, label, meshes, notes)
    if kinematics.tolerances is not None:
        position, angle = kinematics.tolerances
        notes.append(
            f"tolerances widened to {position:.3g} mm and {angle:.3g} deg: the CAD's joint "
            f"frames disagree that much (was the assembly saved unsolved?)"
        )
    for name, _, _ in kinematics.substructures:
        choice = choices[name]
        inputs = ", ".join(choice.inputs)
        idle = f" (idle, held at 0: {', '.join(choice.idle)})" if choice.idle else ""
        if choice.mobility == 0:
            notes.append(
                f"substructure {name}: no degree of freedom, the CAD's joints lock it (a part "
                f"grounded twice, or a joint too many?)"
            )
            continue
        notes.append(
            f"substructure {name}: {choice.mobility} degree{'s' * (choice.mobility != 1)} of "
            f"freedom, input{'s' * (len(choice.inputs) != 1)} {inputs}{idle} proposed: "
            f"choose the actuated {'ones' if len(choice.inputs) != 1 else 'one'}"
        )
    return notes


def _loop_inputs(kinematics: CadKinematics) -> dict[str, Choice]:
    """Each loop's inputs, as many as its mobility (else the single proposal of the reader,
    which the draft's own check then explains)."""
    spec = {"name": "draft", "units": {"length": "mm", "angle": "deg"}, **kinematics.spec()}
    try:
        return propose_inputs(spec, kinematics.frames)
    except ModelError:
        return {name: Choice([proposed], [], 1) for name, _, proposed in kinematics.substructures}


def _yaml_flow(value: object) -> str:
    return yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=1000).strip()


def _spec(label: str, kinematics: CadKinematics, choices: dict[str, Choice]) -> str:
    """The draft mechanism.yaml: the entries the CAD gives, each with what it came from in a
    comment; values from the YAML emitter, CAD names only in comments."""
    k = kinematics
    entries = k.spec()
    lines = [
        f"# Draft written by cad2sim import-freecad from {inert(label)} (FreeCAD Assembly).",
        "# Each FreeCAD joint is a two-frame pair in frames.csv: F_i_j_i is its JCS on link i,",
        "# F_i_j_j its JCS on link j (turned 180 deg about x where FreeCAD's z points the other",
        "# way; for slides moved along z onto F_i_j_i). The saved pose is q = 0. To read the",
        "# CAD at every load instead, use cad: {file: <the .FCStd>, joints: from-cad}.",
        yaml_line("name", identifier(Path(label).stem)),
        yaml_line("units", {"length": "mm", "angle": "deg", "mass": "kg"}),
    ]
    if "tolerances" in entries:
        lines.append(yaml_line("tolerances", entries["tolerances"]))
        lines[-1] += comment("widened: the CAD's joint frames disagree this much")
    lines.append("links:")
    for n, name in enumerate(k.labels, start=1):
        lines.append(entry(n, name) + (comment("grounded") if n == 1 else ""))
    lines.append("joints:")
    joints = entries["joints"]
    assert isinstance(joints, dict)
    decide: dict[str, str] = {}
    for p in k.pairs:
        if not p.joint.name and p.joint.label.startswith("grounded_"):
            remark = "READ: FreeCAD grounds this part too; fixed where it was saved"
        elif not p.joint.name:  # not in the CAD
            remark = "GUESSED: no joint in the CAD ties this part; fixed where it was saved"
            decide[f"joints.{p.i}-{p.j}"] = "GUESSED fixed (no joint in the CAD): give it one"
        else:
            remark = f"FreeCAD {p.joint.type} {p.joint.label}: "
            remark += f"{p.joint.first.element} / {p.joint.second.element}"
        if p.note:
            remark += f"; {p.note}"
        if not p.joint.activated:
            decide[f"joints.{p.i}-{p.j}"] = (
                f"deactivated in FreeCAD: kept as {joints[f'{p.i}-{p.j}']['type']}"
            )
        lines.append(entry(f"{p.i}-{p.j}", joints[f"{p.i}-{p.j}"]) + comment(remark))
    lines.append(yaml_line("tree", entries["tree"]))
    if k.substructures:
        lines.append("substructures:")
        for n, (name, keys, _) in enumerate(k.substructures):
            choice = choices[name]
            listed = ", ".join(choice.inputs)
            decide[f"substructures[{n}].inputs"] = (
                f"PROPOSED {listed}: the actuated joint{'s' * (len(choice.inputs) != 1)}?"
            )
            lines.append(f"  - {yaml_line('name', name)}")
            lines.append(f"    {yaml_line('joints', keys)}")
            lines.append(
                f"    {yaml_line('inputs', choice.inputs)}"
                + comment(
                    f"PROPOSED: the actuated joint{'s' * (len(choice.inputs) != 1)} "
                    f"({choice.mobility} degree{'s' * (choice.mobility != 1)} of freedom)"
                )
            )
            if choice.idle:
                decide[f"substructures[{n}].idle"] = (
                    f"PROPOSED {', '.join(choice.idle)}: motions that move nothing (a rod's "
                    f"spin about itself), held at zero"
                )
                lines.append(
                    f"    {yaml_line('idle', choice.idle)}"
                    + comment("PROPOSED: spins that move nothing, held at zero")
                )
            lines.append(f"    {yaml_line('solver', 'auto')}")
    if k.couplings:
        lines.append("couplings:")
        for n, (body, remark) in enumerate(k.couplings):
            lines.append(f"  - {_yaml_flow(body)}" + comment(remark))
            if "PROPOSED" in remark:
                decide[f"couplings[{n}]"] = remark
    for joint in k.skipped:
        why = (
            "a coupling of joints cad2sim could not tie (see the import's notes)"
            if joint.type in COUPLINGS and joint.activated
            else "deactivated"
            if not joint.activated
            else "no lower pair"
            if joint.type not in JOINT_TYPE
            else "repeats a joint between the same parts"
        )
        lines.append(f"# not imported: FreeCAD {joint.type} {inert(joint.label)} ({why})")
    lines += draft_section(decide)
    return "\n".join(lines) + "\n"
