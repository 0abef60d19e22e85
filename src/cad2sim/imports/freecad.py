"""``cad2sim import-freecad``: an Assembly4 assembly as a draft model folder (a FreeCAD 1.0
built-in Assembly goes to :mod:`cad2sim.imports.freecad_builtin`).

Every App::Link becomes a link, numbered breadth-first from the assembly (link 1) along the
attachments, so the numbering is T-compatible.  An attachment (the child's ``AttachedBy`` LCS on
the parent's ``AttachedTo`` LCS) is exactly a two-frame joint pair: ``F_i_j_i`` is the parent's
LCS, ``F_i_j_j`` the child's.  Every other LCS becomes a frame of interest.  Each joint's type is
read, proposed or guessed (:mod:`cad2sim.io.freecad.attachments`) and the draft says which; meshes
are tessellated from the stored BRep shapes when OpenCASCADE (the ``cad2sim[cad]`` extra) is
installed.  The draft is data (:mod:`cad2sim.imports.draft`), written as every import's is.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache, partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.ground.transforms import Array, from_rt
from cad2sim.imports.cad import CAD_UNITS, cad_meshes
from cad2sim.imports.draft import Draft, Entry, MeshMaker
from cad2sim.imports.freecad_builtin import plan_builtin
from cad2sim.imports.freecad_parts import plan_parts
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.freecad.assembly import ASSEMBLY_TYPE
from cad2sim.io.freecad.attachments import motion, read_attachments
from cad2sim.io.freecad.document import PARENT_ASSEMBLY
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import link_shapes, loose_solids, shapes_mesh

if TYPE_CHECKING:
    import trimesh


def plan_freecad(path: Path) -> Draft:
    """The draft model folder of a FreeCAD assembly (read once: the document's Assembly4
    attachments, its FreeCAD 1.0 Assembly, or its plain parts).

    Raises:
        ModelError: the file cannot be read, or holds no parts to draft links from.
    """
    assembly = FcAssembly(path)
    if any(o.type == ASSEMBLY_TYPE for o in assembly.document.objects.values()):
        return plan_builtin(assembly)
    notes = list(assembly.warnings)
    if not assembly.links:
        return plan_parts(assembly)
    attachments = read_attachments(assembly)
    number = {"": 1} | {a.key: n for n, a in enumerate(attachments, start=2)}
    by_key = {a.key: a for a in attachments}
    names = unique(
        [identifier(Path(path).stem)] + [identifier("_".join(a.labels)) for a in attachments]
    )
    frames: dict[str, Array] = {}
    used: set[str] = set()
    joints = []
    decide: dict[str, str] = {}
    for a in attachments:
        i, j = number[a.parent], number[a.key]
        if a.frames is None:
            T = a.scope.stored(a.link)
            frames[f"F_{i}_{j}_{i}"] = frames[f"F_{i}_{j}_{j}"] = T
            joints.append(
                Entry(
                    f"{i}-{j}",
                    {"type": "fixed"},
                    f"GUESSED: fixed at its placement; {a.link.label} is {a.remark}",
                )
            )
            decide[f"joints.{i}-{j}"] = f"{a.link.label} is {a.remark}: give it its joint"
            notes.append(f"{a.link.label}: {a.remark}; its joint is written as fixed")
            continue
        move = motion(a, by_key.get(a.parent))
        turn = from_rt(move.turn, np.zeros(3))
        frames[f"F_{i}_{j}_{i}"] = a.frames[0] @ turn
        frames[f"F_{i}_{j}_{j}"] = a.frames[1] @ turn
        used.update(a.sources)
        joints.append(
            Entry(f"{i}-{j}", {"type": move.type}, f"{move.said}; {a.link.label} {a.remark}")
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
    loose = cache(partial(loose_solids, assembly))  # solids beside the links, read once
    meshes: dict[str, list[MeshMaker]] = {names[0]: [partial(_mesh, [], loose, "")]}
    for a in attachments:
        parts: list[Callable[[], list[object]]] = [
            partial(link_shapes, a.scope, a.link, a.expanded is None)
        ]
        meshes[names[number[a.key] - 1]] = [partial(_mesh, parts, loose, a.key)]
    links = [Entry(1, names[0], f"the assembly ({PARENT_ASSEMBLY})")]
    for a in attachments:
        source = a.link.linked[0] if a.link.linked and a.link.linked[0] else "this document"
        kind = ", a moving sub-assembly (its parts follow)" if a.expanded is not None else ""
        links.append(
            Entry(number[a.key], names[number[a.key] - 1], f"App::Link {a.key} -> {source}{kind}")
        )
    return Draft(
        names[0],
        dict(CAD_UNITS),
        [f"Draft written by cad2sim import-freecad from {Path(path).name}: complete it.", *HEADER],
        links,
        joints,
        frames,
        tree=[f"{number[a.parent]}-{number[a.key]}" for a in attachments],
        decide=decide,
        meshes=cad_meshes(meshes, notes),
        notes=notes,
        label=Path(path).name,
    )


HEADER = [
    "Each Assembly4 attachment (a part's AttachedBy LCS on its parent's AttachedTo LCS) is",
    "a two-frame joint pair in frames.csv, the AttachmentOffset folded into the parent's",
    "frame F_i_j_i so that each pair coincides. A joint's type and axis are READ from the",
    "expression of Variables that drives its offset, else PROPOSED from the pins and holes",
    "both parts share at the attachment, else GUESSED (revolute about the LCS z axis).",
    "Moving sub-assemblies (driven by Variables) are expanded into their parts; rigid ones",
    "are one link. Parts placed by expressions (cinematic models) are fixed here. To name",
    "joint frames from the CAD instead (an LCS, a circular edge, a sketch vertex):",
    "  cad: {file: <this assembly>, parts: {<link>: [<App::Link>, ...]}}",
    "  frames: {F_i_j_i: '<part>#<LCS>', F_i_j_j: '<part>#<object>#Edge12'}",
    "`cad2sim check` lists what is left to decide (the draft: section) until it is gone.",
]


def _mesh(
    parts: list[Callable[[], list[object]]],
    loose: Callable[[], dict[str, list[object]]],
    owner: str,
) -> trimesh.Trimesh | None:
    """One link's mesh: the solids its parts place and those placed beside the links but
    attached to it (``owner``: the link's key, ``""`` for the assembly)."""
    return shapes_mesh([s for part in parts for s in part()] + loose().get(owner, []))
