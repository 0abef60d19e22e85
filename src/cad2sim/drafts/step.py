"""``cad2sim import-step``: a STEP assembly as a draft model folder.

STEP holds parts and their placements, not joints: every part name becomes a link (all
instances of one name together, as the model's ``cad.parts`` reads them), fixed to link 1 at
the saved placement of its first instance, with its solids as the link's mesh; every named
coordinate system (AXIS2_PLACEMENT_3D) becomes a frame of interest on link 1 for the user to
move to its link or to turn into a joint pair.  The draft says so in its comments.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

from cad2sim.drafts.freecad import fixed_draft
from cad2sim.errors import ModelError, Problem
from cad2sim.io.freecad_kinematics import identifier, unique
from cad2sim.io.freecad_shapes import shapes_mesh
from cad2sim.io.occ import ocp_available
from cad2sim.io.step import StepPart, named_placements, read_step
from cad2sim.text import inert
from cad2sim.transforms import Array

if TYPE_CHECKING:
    pass

INSTALL = "pip install 'cad2sim[cad]'"


def import_step(path: Path, folder: Path, force: bool = False) -> list[str]:
    """Write the draft model folder of a STEP assembly; returns notes for the user.

    Raises:
        ModelError: OpenCASCADE is missing, or the file cannot be read or holds no parts.
    """
    path = Path(path)
    label = path.name
    if not ocp_available():
        raise ModelError([Problem(label, "", f"reading STEP needs OpenCASCADE: {INSTALL}")])
    parts = read_step(path)
    if not parts:
        raise ModelError([Problem(label, "", "holds no parts: nothing to draft")])
    instances: dict[str, list[StepPart]] = {}
    for part in parts:
        instances.setdefault(part.name or "part", []).append(part)
    names = unique([identifier(path.stem)] + [identifier(name) for name in instances])
    placed = named_placements(path)
    interest: dict[str, Array] = {}
    used = {f"F_1_{k}_{j}" for k in range(2, len(names) + 1) for j in (1, k)}
    for name, pose in placed.items():
        frame = f"F_1_{identifier(name)}"
        while frame in used:
            frame += "_"
        used.add(frame)
        interest[frame] = pose
    comments = [
        f"Draft written by cad2sim import-step from {inert(label)}: complete it.",
        "STEP holds parts, not joints: every part name is a link fixed at its saved",
        "placement (all its instances together), every named coordinate system a frame of",
        "interest on link 1. Give each moving part its joint: its type here and its two",
        "frames F_i_j_i, F_i_j_j in frames.csv (at the joint's anchor, z along its axis);",
        "move frames of interest to the link they belong to (F_<link>_<name>).",
    ]
    notes = [
        f"{label}: {len(instances)} parts drafted as fixed links and {len(placed)} named "
        f"coordinate systems as frames of interest: give each moving part its joint"
    ]
    parts_of = [
        (
            same[0].pose,
            f"STEP part {inert(name)} ({len(same)} instance{'s' * (len(same) > 1)})",
            partial(shapes_mesh, [p.shape for p in same]),
        )
        for name, same in instances.items()
    ]
    fixed_draft(folder, force, label, comments, names, parts_of, interest, notes)
    return notes
