"""``cad2sim import-freecad`` on a FreeCAD 1.0 built-in Assembly: the mechanism
:mod:`cad2sim.io.freecad.kinematics` reads from it, written as a draft model folder (spec with
what was read and proposed in comments, frames.csv, a mesh per link)."""

from __future__ import annotations

from functools import partial
from pathlib import Path

from cad2sim.ground.errors import ModelError
from cad2sim.imports.cad import CAD_UNITS, cad_meshes
from cad2sim.imports.draft import Draft, Entry, MeshMaker
from cad2sim.imports.loop_inputs import propose_inputs
from cad2sim.io.cad_names import identifier
from cad2sim.io.freecad.assembly import COUPLINGS, JOINT_TYPE
from cad2sim.io.freecad.kinematics import CadKinematics, read_kinematics
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import component_mesh
from cad2sim.kinematics.loops.mobility import Choice


def plan_builtin(assembly: FcAssembly) -> Draft:
    """The draft model folder of a FreeCAD 1.0 Assembly (its documents read once, by the
    caller).

    Raises:
        ModelError: the file cannot be read, or its joints cannot be drafted.
    """
    kinematics = read_kinematics(assembly)
    label = assembly.path.name
    notes = list(kinematics.notes)
    choices = _loop_inputs(kinematics)
    meshes: dict[str, list[MeshMaker]] = {
        kinematics.labels[n - 1]: [partial(component_mesh, kinematics.assembly.files, part)]
        for n, part in kinematics.parts.items()
    }
    draft = _draft(label, kinematics, choices)
    draft.meshes = cad_meshes(meshes, notes)
    draft.notes = notes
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
    return draft


def _loop_inputs(kinematics: CadKinematics) -> dict[str, Choice]:
    """Each loop's inputs, as many as its mobility (else the single proposal of the reader,
    which the draft's own check then explains)."""
    spec = {"name": "draft", "units": {"length": "mm", "angle": "deg"}, **kinematics.spec()}
    try:
        return propose_inputs(spec, kinematics.frames)
    except ModelError:
        return {name: Choice([proposed], [], 1) for name, _, proposed in kinematics.substructures}


def _draft(label: str, kinematics: CadKinematics, choices: dict[str, Choice]) -> Draft:
    """The entries the CAD gives, each with what it came from in a comment."""
    k = kinematics
    entries = k.spec()
    tolerances = None
    if "tolerances" in entries:
        tolerances = Entry(
            None, entries["tolerances"], "widened: the CAD's joint frames disagree this much"
        )
    links = [
        Entry(n, name, "grounded" if n == 1 else "") for n, name in enumerate(k.labels, start=1)
    ]
    joints_spec = entries["joints"]
    assert isinstance(joints_spec, dict)
    decide: dict[str, str] = {}
    joints = []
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
                f"deactivated in FreeCAD: kept as {joints_spec[f'{p.i}-{p.j}']['type']}"
            )
        joints.append(Entry(f"{p.i}-{p.j}", joints_spec[f"{p.i}-{p.j}"], remark))
    substructures = []
    for n, (name, keys, _) in enumerate(k.substructures):
        choice = choices[name]
        plural = "s" * (len(choice.inputs) != 1)
        decide[f"substructures[{n}].inputs"] = (
            f"PROPOSED {', '.join(choice.inputs)}: the actuated joint{plural}?"
        )
        value: dict[str, object] = {"name": name, "joints": keys, "inputs": choice.inputs}
        remarks = {
            "inputs": f"PROPOSED: the actuated joint{plural} ({choice.mobility} degree"
            f"{'s' * (choice.mobility != 1)} of freedom)"
        }
        if choice.idle:
            decide[f"substructures[{n}].idle"] = (
                f"PROPOSED {', '.join(choice.idle)}: motions that move nothing (a rod's "
                f"spin about itself), held at zero"
            )
            value["idle"] = choice.idle
            remarks["idle"] = "PROPOSED: spins that move nothing, held at zero"
        value["solver"] = "auto"
        substructures.append(Entry(None, value, remarks=remarks))
    couplings = []
    for n, (body, remark) in enumerate(k.couplings):
        couplings.append(Entry(None, body, remark))
        if "PROPOSED" in remark:
            decide[f"couplings[{n}]"] = remark
    footer = []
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
        footer.append(f"not imported: FreeCAD {joint.type} {joint.label} ({why})")
    return Draft(
        identifier(Path(label).stem),
        dict(CAD_UNITS),
        _header(label),
        links,
        joints,
        k.frames,
        tree=list(entries["tree"]),  # type: ignore[call-overload]
        substructures=substructures,
        couplings=couplings,
        tolerances=tolerances,
        footer=footer,
        decide=decide,
        label=label,
    )


def _header(label: str) -> list[str]:
    return [
        f"Draft written by cad2sim import-freecad from {label} (FreeCAD Assembly).",
        "Each FreeCAD joint is a two-frame pair in frames.csv: F_i_j_i is its JCS on link i,",
        "F_i_j_j its JCS on link j (turned 180 deg about x where FreeCAD's z points the other",
        "way; for slides moved along z onto F_i_j_i). The saved pose is q = 0. To read the",
        "CAD at every load instead, use cad: {file: <the .FCStd>, joints: from-cad}.",
    ]
