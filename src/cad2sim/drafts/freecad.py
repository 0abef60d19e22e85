"""``cad2sim import-freecad``: an Assembly4 assembly as a draft model folder (a FreeCAD 1.0
built-in Assembly goes to :mod:`cad2sim.drafts.freecad_builtin`).

Every App::Link becomes a link, numbered breadth-first from the assembly (link 1) along the
attachments, so the numbering is T-compatible.  An attachment (the child's ``AttachedBy`` LCS on
the parent's ``AttachedTo`` LCS) is exactly a two-frame joint pair: ``F_i_j_i`` is the parent's
LCS, ``F_i_j_j`` the child's.  Every other LCS becomes a frame of interest.  The draft spec guesses
revolute joints and says so; meshes are tessellated from the stored BRep shapes when OpenCASCADE
(the ``cad2sim[cad]`` extra) is installed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from functools import cache, partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from cad2sim.errors import Cad2SimError, ModelError
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.freecad import PARENT_ASSEMBLY
from cad2sim.io.freecad_assembly import ASSEMBLY_TYPE
from cad2sim.io.freecad_attachments import Attachment, motion, read_attachments
from cad2sim.io.freecad_links import FcAssembly
from cad2sim.io.freecad_shapes import link_shapes, loose_solids, ocp_available, shapes_mesh
from cad2sim.staging import install, staged
from cad2sim.text import inert
from cad2sim.transforms import Array, from_rt, matrix_to_quat
from cad2sim.validation import load_model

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
        from cad2sim.drafts.freecad_builtin import import_builtin  # imports this module

        return import_builtin(path, folder, force)
    notes = list(assembly.warnings)
    if not assembly.links:
        from cad2sim.drafts.freecad_parts import import_parts  # imports this module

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
                _entry(f"{i}-{j}", {"type": "fixed"})
                + _comment(f"GUESSED: fixed at its placement; {a.link.label} is {a.remark}")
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
            _entry(f"{i}-{j}", {"type": move.type})
            + _comment(f"{move.said}; {a.link.label} {a.remark}")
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
        _write_frames(staging / "frames.csv", frames)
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


def fixed_draft(
    folder: Path,
    force: bool,
    label: str,
    comments: list[str],
    names: list[str],
    parts: Sequence[tuple[Array, str, Callable[[], trimesh.Trimesh | None]]],
    interest: Mapping[str, Array],
    notes: list[str],
) -> None:
    """A draft whose links 2.. are fixed to link 1 (``names[0]``) at their saved poses: for
    CAD that places parts without joints.  ``parts``: (pose in mm, comment, mesh maker) of
    links 2..; ``interest``: frames of interest (mm)."""
    frames: dict[str, Array] = {}
    joints = []
    for k, (pose, remark, _) in enumerate(parts, start=2):
        frames[f"F_1_{k}_1"] = frames[f"F_1_{k}_{k}"] = pose
        joints.append(_entry(f"1-{k}", {"type": "fixed"}) + _comment(remark))
    frames.update(interest)
    decide = {
        f"joints.1-{k}": f"GUESSED fixed ({remark}): give it its joint"
        for k, (_, remark, _) in enumerate(parts, start=2)
    }
    spec = [
        *(f"# {line}" for line in comments),
        _yaml("name", names[0]),
        _yaml("units", {"length": "mm", "angle": "deg", "mass": "kg"}),
        "links:",
        _entry(1, names[0]),
        *(_entry(k, names[k - 1]) for k in range(2, len(names) + 1)),
        "joints:",
        *joints,
        _yaml("tree", [f"1-{k}" for k in range(2, len(names) + 1)]),
        *draft_section(decide),
    ]
    folder.parent.mkdir(parents=True, exist_ok=True)
    with staged(folder.parent, ".cad2sim-import-") as staging:
        _write_frames(staging / "frames.csv", frames)
        (staging / "mechanism.yaml").write_text("\n".join(spec) + "\n")
        meshes = {names[k - 1]: make for k, (_, _, make) in enumerate(parts, start=2)}
        finish_draft(staging, folder, force, label, meshes, notes)


def finish_draft(
    staging: Path,
    folder: Path,
    force: bool,
    label: str,
    meshes: Mapping[str, Callable[[], trimesh.Trimesh | None]],
    notes: list[str],
) -> None:
    """The end of every draft: a mesh per link (with OpenCASCADE, else a note), the draft's
    own check (a draft that does not pass it is not written), and the install."""
    if ocp_available():
        (staging / "meshes").mkdir()
        for link, make in meshes.items():
            mesh = make()
            if mesh is not None:
                mesh.export(staging / "meshes" / f"{link}.stl")
    else:
        notes.append("OpenCASCADE is not installed: no meshes (pip install 'cad2sim[cad]')")
    try:
        load_model(staging)
    except ModelError as error:
        raise Cad2SimError(
            f"{label} holds something cad2sim cannot draft as a model yet, so nothing was "
            f"written; its draft would fail check with: {'; '.join(map(str, error.problems))}"
        ) from None
    install(staging, folder, force)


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
        _yaml("name", names[0]),
        _yaml("units", {"length": "mm", "angle": "deg", "mass": "kg"}),
        "links:",
        _entry(1, names[0]) + _comment(f"the assembly ({PARENT_ASSEMBLY})"),
    ]
    for a in attachments:
        source = a.link.linked[0] if a.link.linked and a.link.linked[0] else "this document"
        kind = ", a moving sub-assembly (its parts follow)" if a.expanded is not None else ""
        lines.append(
            _entry(number[a.key], names[number[a.key] - 1])
            + _comment(f"App::Link {a.key} -> {source}{kind}")
        )
    lines.append("joints:")
    lines += joint_lines
    tree = [f"{number[a.parent]}-{number[a.key]}" for a in attachments]
    lines.append(_yaml("tree", tree))
    lines += draft_section(decide)
    return "\n".join(lines) + "\n"


def draft_section(decide: Mapping[str, str]) -> list[str]:
    """The ``draft:`` section: each place of the spec that holds a guess, and what to decide
    there (``check`` repeats it until the section is deleted)."""
    if not decide:
        return []
    return ["draft:   # decide each, then delete its line (and this section when empty)"] + [
        _entry(where, inert(what)) for where, what in decide.items()
    ]


def _yaml(key: object, value: object) -> str:
    """``key: value`` as one line, emitted (a one-entry flow mapping without its braces)."""
    text = yaml.safe_dump({key: value}, default_flow_style=True, sort_keys=False, width=1000)
    return text.strip()[1:-1]


def _entry(key: object, value: object) -> str:
    """An entry of a block mapping: ``  key: value``."""
    return "  " + _yaml(key, value)


def _comment(text: str) -> str:
    return "   # " + inert(text)


def _write_frames(path: Path, frames: dict[str, Array]) -> None:
    rows = ["frame,x,y,z,qw,qx,qy,qz"]
    for name, T in frames.items():
        values = [*T[:3, 3], *matrix_to_quat(T[:3, :3])]
        rows.append(",".join([name, *(f"{0.0 if abs(v) < 1e-12 else v:.12f}" for v in values)]))
    path.write_text("\n".join(rows) + "\n")
