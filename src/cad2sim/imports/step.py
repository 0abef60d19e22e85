"""``cad2sim import-step``: a STEP assembly, or several STEP files, as a draft model folder.

STEP holds parts and their placements, not joints: every component of the assembly's top level
becomes a link (a part, or a sub-assembly with all its parts: one moving unit), named after the
instance, or its product where the CAD generated the instance's name, fixed to link 1 at its
saved placement, with its solids as the link's mesh; every named
coordinate system (AXIS2_PLACEMENT_3D) becomes a frame of interest on link 1 for the user to
move to its link or to turn into a joint pair.  Several files are taken in one coordinate
system (as a CAD exports an assembly's parts one per file); the draft says so, and how to
place each file instead (``cad: {files: [...]}``).
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import inert
from cad2sim.ground.transforms import Array
from cad2sim.imports.cad import fixed_draft
from cad2sim.imports.draft import Draft
from cad2sim.io.cad.occ import ocp_available
from cad2sim.io.cad.step import StepPart, named_placements, read_step
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.freecad.shapes import shapes_mesh

INSTALL = "pip install 'cad2sim[cad]'"


def plan_step(paths: Path | list[Path]) -> Draft:
    """The draft model folder of STEP files.

    Raises:
        ModelError: OpenCASCADE is missing, or a file cannot be read or none holds parts
            (every file's problems at once).
    """
    paths = [Path(p) for p in (paths if isinstance(paths, list) else [paths])]
    label = ", ".join(p.name for p in paths)
    if not ocp_available():
        raise ModelError([Problem(label, "", f"reading STEP needs OpenCASCADE: {INSTALL}")])
    instances: dict[tuple[int, int], list[StepPart]] = {}  # (file, top-level component)
    placed: dict[str, Array] = {}
    titles: list[str] = []  # each file's prefix of names
    problems: list[Problem] = []
    for path in paths:
        try:
            parts = read_step(path)
            named = named_placements(path)
        except ModelError as error:
            problems += error.problems
            continue
        prefix = f"{path.stem}_" if len(paths) > 1 else ""
        for part in parts:  # a top-level component's parts together; files kept apart
            instances.setdefault((len(titles), part.top), []).append(part)
        titles.append(prefix)
        placed.update({prefix + name: pose for name, pose in named.items()})
    if problems:
        raise ModelError(problems)
    if not instances:
        raise ModelError([Problem(label, "", "holds no parts: nothing to draft")])
    component = {
        key: titles[key[0]] + (same[0].top_name or same[0].name or "part")
        for key, same in instances.items()
    }
    names = unique([identifier(paths[0].stem)] + [identifier(component[key]) for key in instances])
    interest: dict[str, Array] = {}
    used = {f"F_1_{k}_{j}" for k in range(2, len(names) + 1) for j in (1, k)}
    for name, pose in placed.items():
        frame = f"F_1_{frame_suffix(name, 'cs')}"
        while frame in used:
            frame += "_"
        used.add(frame)
        interest[frame] = pose
    comments = [
        f"Draft written by cad2sim import-step from {inert(label)}: complete it.",
        "STEP holds parts, not joints: every component of the assembly's top level (a part,",
        "or a sub-assembly with all its parts) is a link fixed at its saved placement, every",
        "named coordinate system a frame of interest on link 1. Give each moving link its",
        "joint: its type here and its two",
        "frames F_i_j_i, F_i_j_j in frames.csv (at the joint's anchor, z along its axis);",
        "move frames of interest to the link they belong to (F_<link>_<name>).",
    ]
    if len(paths) > 1:
        comments += [
            "GUESSED: the files share one coordinate system (as an assembly's parts exported",
            "one per file). If each is drawn about its own origin, place them instead with",
            "  cad: {files: [a.step, {file: b.step, placement: {xyz: [...], rpy: [...]}}]}",
        ]
    notes = [
        f"{label}: {len(instances)} component{'s' * (len(instances) != 1)} drafted as "
        f"{'fixed links' if len(instances) != 1 else 'a fixed link'} and {len(placed)} named "
        f"coordinate system{'s' * (len(placed) != 1)} as frames of interest: give each "
        f"moving part its joint"
    ]
    if len(paths) > 1:
        notes.append(f"the {len(paths)} files are taken in one coordinate system (GUESSED)")
    parts_of = [
        (
            same[0].pose,
            f"STEP component {inert(component[key])} ({len(same)} part{'s' * (len(same) > 1)})",
            partial(shapes_mesh, [p.shape for p in same]),
        )
        for key, same in instances.items()
    ]
    return fixed_draft(label, comments, names, parts_of, interest, notes)
