"""``cad2sim import-freecad``: an Assembly4 assembly as a draft model folder (a FreeCAD 1.0
built-in Assembly goes to :mod:`cad2sim.drafts.freecad_builtin`).

Every App::Link becomes a link, numbered breadth-first from the assembly (link 1) along the
attachments, so the numbering is T-compatible.  An attachment (the child's ``AttachedBy`` LCS on
the parent's ``AttachedTo`` LCS) is exactly a two-frame joint pair: ``F_i_j_i`` is the parent's
LCS, ``F_i_j_j`` the child's.  Every other LCS becomes a frame of interest.  Each joint's type is
read, proposed or guessed (:mod:`cad2sim.io.freecad_attachments`) and the draft says which; meshes
are tessellated from the stored BRep shapes when OpenCASCADE (the ``cad2sim[cad]`` extra) is
installed.  Writing the folder is :mod:`cad2sim.drafts.writing`, shared by every import.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache, partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.drafts.freecad_builtin import import_builtin
from cad2sim.drafts.freecad_parts import import_parts
from cad2sim.drafts.writing import (
    comment,
    draft_section,
    entry,
    finish_draft,
    write_frames,
    yaml_line,
)
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.freecad import PARENT_ASSEMBLY
from cad2sim.io.freecad_assembly import ASSEMBLY_TYPE
from cad2sim.io.freecad_attachments import Attachment, motion, read_attachments
from cad2sim.io.freecad_links import FcAssembly
from cad2sim.io.freecad_shapes import link_shapes, loose_solids, shapes_mesh
from cad2sim.staging import staged
from cad2sim.text import inert
from cad2sim.transforms import Array, from_rt

if TYPE_CHECKING:
    import trimesh


def import_freecad(path: Path, folder: Path, force: bool = False) -> list[str]:
    """Write the draft model folder; returns notes for the user (what was guessed or skipped).

    The draft is installed whole (:mod:`cad2sim.staging`): into an existing folder only
    over files an earlier draft wrote, unless ``force``; nothing else there is touched.

    Raises:
        ModelError: the file cannot be read, or holds no parts to draft links from.
        ExportError: files cad2sim did not write are in the way (without ``force``).
    """
    assembly = FcAssembly(path)
    if any(o.type == ASSEMBLY_TYPE for o in assembly.document.objects.values()):
        return import_builtin(path, folder, force)
    notes = list(assembly.warnings)
    if not assembly.links:
        return import_parts(assembly, folder, force)
    attachments = read_attachments(assembly)
    number = {"": 1} | {a.key: n for n, a in enumerate(attachments, start=2)}
    by_key = {a.key: a for a in attachments}
    names = unique(
        [identifier(Path(path).stem)] + [identifier("_".join(a.labels)) for a in attachments]
    )
    frames: dict[str, Array] = {}
    used: set[str] = set()
    joint_lines = []
    decide: dict[str, str] = {}
    for a in attachments:
        i, j = number[a.parent], number[a.key]
        if a.frames is None:
            T = a.scope.stored(a.link)
            frames[f"F_{i}_{j}_{i}"] = frames[f"F_{i}_{j}_{j}"] = T
            joint_lines.append(
                entry(f"{i}-{j}", {"type": "fixed"})
                + comment(f"GUESSED: fixed at its placement; {a.link.label} is {a.remark}")
            )
            decide[f"joints.{i}-{j}"] = f"{a.link.label} is {a.remark}: give it its joint"
            notes.append(f"{a.link.label}: {a.remark}; its joint is written as fixed")
            continue
        move = motion(a, by_key.get(a.parent))
        turn = from_rt(move.turn, np.zeros(3))
        frames[f"F_{i}_{j}_{i}"] = a.frames[0] @ turn
        frames[f"F_{i}_{j}_{j}"] = a.frames[1] @ turn
        used.update(a.sources)
        joint_lines.append(
            entry(f"{i}-{j}", {"type": move.type})
            + comment(f"{move.said}; {a.link.label} {a.remark}")
        )
        if move.guessed:
            decide[f"joints.{i}-{j}"] = f"{move.said.split(':')[0]}: set its type and limits"
    for a in [None, *attachments]:  # frames of interest: every other LCS
        if a is not None and a.expanded is None:
            continue
        scope = assembly if a is None else a.expanded
        owner = "" if a is None else a.key
        prefix = f"{owner}/" if owner else ""
        assert scope is not None
        for key, pose in scope.frames().items():
            lcs_owner, _, lcs = key.partition("#")
            node = owner if lcs_owner == PARENT_ASSEMBLY else prefix + lcs_owner
            source = f"{node or PARENT_ASSEMBLY}#{lcs}"
            if source in used:
                continue
            used.add(source)
            label = frame_suffix(lcs)
            frame = f"F_{number.get(node, 1)}_{label}"
            while frame in frames:
                frame += "_"
            frames[frame] = pose
    staging_parent = folder.parent
    staging_parent.mkdir(parents=True, exist_ok=True)
    with staged(staging_parent, ".cad2sim-import-") as staging:
        write_frames(staging / "frames.csv", frames)
        (staging / "mechanism.yaml").write_text(
            _spec(path, names, attachments, joint_lines, number, decide)
        )
        loose = cache(partial(loose_solids, assembly))  # solids beside the links, read once
        meshes = {names[0]: partial(_mesh, [], loose, "")} | {
            names[number[a.key] - 1]: partial(
                _mesh,
                [partial(link_shapes, a.scope, a.link, a.expanded is None)],
                loose,
                a.key,
            )
            for a in attachments
        }
        finish_draft(staging, folder, force, Path(path).name, meshes, notes)
    return notes


def _mesh(
    parts: list[Callable[[], list[object]]],
    loose: Callable[[], dict[str, list[object]]],
    owner: str,
) -> trimesh.Trimesh | None:
    """One link's mesh: the solids its parts place and those placed beside the links but
    attached to it (``owner``: the link's key, ``""`` for the assembly)."""
    return shapes_mesh([s for part in parts for s in part()] + loose().get(owner, []))


def _spec(
    path: Path,
    names: list[str],
    attachments: list[Attachment],
    joint_lines: list[str],
    number: dict[str, int],
    decide: dict[str, str],
) -> str:
    """The draft mechanism.yaml: every value emitted by the YAML emitter, names from the CAD
    only in comments (control characters escaped), so no label can add YAML of its own."""
    lines = [
        f"# Draft written by cad2sim import-freecad from {inert(Path(path).name)}: complete it.",
        "# Each Assembly4 attachment (a part's AttachedBy LCS on its parent's AttachedTo LCS) is",
        "# a two-frame joint pair in frames.csv, the AttachmentOffset folded into the parent's",
        "# frame F_i_j_i so that each pair coincides. A joint's type and axis are READ from the",
        "# expression of Variables that drives its offset, else PROPOSED from the pins and holes",
        "# both parts share at the attachment, else GUESSED (revolute about the LCS z axis).",
        "# Moving sub-assemblies (driven by Variables) are expanded into their parts; rigid ones",
        "# are one link. Parts placed by expressions (cinematic models) are fixed here. To name",
        "# joint frames from the CAD instead (an LCS, a circular edge, a sketch vertex):",
        "#   cad: {file: <this assembly>, parts: {<link>: [<App::Link>, ...]}}",
        "#   frames: {F_i_j_i: '<part>#<LCS>', F_i_j_j: '<part>#<object>#Edge12'}",
        "# `cad2sim check` lists what is left to decide (the draft: section) until it is gone.",
        yaml_line("name", names[0]),
        yaml_line("units", {"length": "mm", "angle": "deg", "mass": "kg"}),
        "links:",
        entry(1, names[0]) + comment(f"the assembly ({PARENT_ASSEMBLY})"),
    ]
    for a in attachments:
        source = a.link.linked[0] if a.link.linked and a.link.linked[0] else "this document"
        kind = ", a moving sub-assembly (its parts follow)" if a.expanded is not None else ""
        lines.append(
            entry(number[a.key], names[number[a.key] - 1])
            + comment(f"App::Link {a.key} -> {source}{kind}")
        )
    lines.append("joints:")
    lines += joint_lines
    tree = [f"{number[a.parent]}-{number[a.key]}" for a in attachments]
    lines.append(yaml_line("tree", tree))
    lines += draft_section(decide)
    return "\n".join(lines) + "\n"
