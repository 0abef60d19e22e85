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

from collections import deque
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from cad2sim.errors import Cad2SimError, ModelError
from cad2sim.io.freecad import PARENT_ASSEMBLY, FcAssembly, FcObject
from cad2sim.io.freecad_assembly import ASSEMBLY_TYPE
from cad2sim.io.freecad_kinematics import identifier, unique
from cad2sim.io.freecad_shapes import link_mesh, ocp_available
from cad2sim.staging import install, staged
from cad2sim.text import inert
from cad2sim.transforms import Array, matrix_to_quat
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
    links = assembly.links
    if not links:
        from cad2sim.drafts.freecad_parts import import_parts  # imports this module

        return import_parts(assembly, folder, force)
    parent_of: dict[str, str] = {}
    for link in links:
        owner = (link.attached_to or "").partition("#")[0]
        parent_of[link.name] = owner if owner in {o.name for o in links} else PARENT_ASSEMBLY
    order = [PARENT_ASSEMBLY]
    queue = deque([PARENT_ASSEMBLY])
    while queue:
        owner = queue.popleft()
        for link in links:
            if parent_of[link.name] == owner and link.name not in order:
                order.append(link.name)
                queue.append(link.name)
    number = {name: n + 1 for n, name in enumerate(order)}
    by_name = {o.name: o for o in links}
    names = unique(
        [identifier(Path(path).stem)] + [identifier(by_name[n].label) for n in order[1:]]
    )
    frames: dict[str, Array] = {}
    used: set[str] = set()
    joint_lines = []
    for name in order[1:]:
        link = by_name[name]
        i, j = number[parent_of[name]], number[name]
        attachment = _attachment_frames(assembly, link) if link.attached_to else None
        if isinstance(attachment, str):  # attached, but through a file that is missing
            T = assembly.stored(link)
            frames[f"F_{i}_{j}_{i}"] = frames[f"F_{i}_{j}_{j}"] = T
            joint_lines.append(
                _entry(f"{i}-{j}", {"type": "fixed"})
                + _comment(f"GUESSED: fixed at its placement; {attachment}")
            )
            notes.append(f"{link.label}: {attachment}; its joint is written as fixed")
        elif attachment is not None:
            (F_i, key_parent), (F_j, own) = attachment
            frames[f"F_{i}_{j}_{i}"], frames[f"F_{i}_{j}_{j}"] = F_i, F_j
            used.update({key_parent, own})
            joint_lines.append(
                _entry(f"{i}-{j}", {"type": "revolute"})
                + _comment(
                    f"GUESSED revolute about z: {link.label} attached by "
                    f"{own.split('#')[1]} to {link.attached_to}"
                )
            )
        else:
            T = assembly.stored(link)
            frames[f"F_{i}_{j}_{i}"] = T
            frames[f"F_{i}_{j}_{j}"] = T
            joint_lines.append(
                _entry(f"{i}-{j}", {"type": "fixed"})
                + _comment(
                    f"{link.label} is not attached in the CAD (placed by its own Placement): "
                    f"choose its joint and frames"
                )
            )
            notes.append(
                f"{link.label} is not attached by Assembly4 LCS pairs (a cinematic "
                f"model?): its joint is written as fixed at its placement"
            )
    for key, pose in assembly.frames().items():
        if key in used:
            continue
        owner, _, lcs = key.partition("#")
        k = number.get(owner, 1)
        label = identifier(lcs)
        if not label[0].isalpha():
            label = f"lcs_{label}"
        frame = f"F_{k}_{label}"
        while frame in frames:
            frame += "_"
        frames[frame] = pose
    staging_parent = folder.parent
    staging_parent.mkdir(parents=True, exist_ok=True)
    with staged(staging_parent, ".cad2sim-import-") as staging:
        _write_frames(staging / "frames.csv", frames)
        (staging / "mechanism.yaml").write_text(
            _spec(path, names, order, by_name, joint_lines, number, parent_of)
        )
        meshes = {
            names[number[name] - 1]: partial(link_mesh, assembly, by_name[name])
            for name in order[1:]
        }
        finish_draft(staging, folder, force, Path(path).name, meshes, notes)
    return notes


def _attachment_frames(
    assembly: FcAssembly, link: FcObject
) -> tuple[tuple[Array, str], tuple[Array, str]] | str:
    """An attachment's two frames (mm) with the LCS each comes from, or why they cannot be
    read (the parent's LCS is in a missing file)."""
    assert link.attached_to is not None
    parent_lcs = link.attached_to if "#" in link.attached_to else f"#{link.attached_to}"
    own = f"{link.name}#{(link.attached_by or '').split('#', 1)[-1]}"
    owner = parent_lcs.partition("#")[0] or PARENT_ASSEMBLY
    # the AttachmentOffset belongs to the parent's side: with it, the pair coincides
    offset = link.offset if link.offset is not None else np.eye(4)
    try:
        F_i = assembly.resolve(link.attached_to) @ offset
        F_j = assembly.resolve(own)
    except ModelError as error:
        return f"its attachment {link.attached_to} cannot be read: {error.problems[0].message}"
    return (F_i, f"{owner}#{parent_lcs.partition('#')[2]}"), (F_j, own)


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
            f"the draft of {label} does not pass its own check (please report this with the "
            f"file): {'; '.join(map(str, error.problems))}"
        ) from None
    install(staging, folder, force)


def _spec(
    path: Path,
    names: list[str],
    order: list[str],
    by_name: dict[str, FcObject],
    joint_lines: list[str],
    number: dict[str, int],
    parent_of: dict[str, str],
) -> str:
    """The draft mechanism.yaml: every value emitted by the YAML emitter, names from the CAD
    only in comments (control characters escaped), so no label can add YAML of its own."""
    lines = [
        f"# Draft written by cad2sim import-freecad from {inert(Path(path).name)}: complete it.",
        "# Each Assembly4 attachment (a part's AttachedBy LCS on its parent's AttachedTo LCS) is",
        "# a two-frame joint pair in frames.csv. The joint types are GUESSED (revolute about the",
        "# LCS z axis): set each joint's type and limits. Every other LCS is a frame of interest.",
        "# An AttachmentOffset is folded into the parent's frame F_i_j_i, so each pair coincides.",
        "# Parts placed by expressions (cinematic models) are fixed here, and parts attached to",
        "# assembly-level LCS form a star around link 1: give them their joints, naming each",
        "# joint's two frames from the CAD with a mapping, as examples/v4_engine does:",
        "#   cad: {file: <this assembly>, parts: {<link>: [<App::Link>, ...]}}",
        "#   frames: {F_i_j_i: '<part>#<LCS>', F_i_j_j: '<part>#<LCS>'}",
        _yaml("name", names[0]),
        _yaml("units", {"length": "mm", "angle": "deg", "mass": "kg"}),
        "links:",
        _entry(1, names[0]) + _comment(f"the assembly ({PARENT_ASSEMBLY})"),
    ]
    for name in order[1:]:
        link = by_name[name]
        source = link.linked[0] if link.linked and link.linked[0] else "this document"
        lines.append(
            _entry(number[name], names[number[name] - 1])
            + _comment(f"App::Link {link.name} -> {source}")
        )
    lines.append("joints:")
    lines += joint_lines
    tree = [f"{number[parent_of[n]]}-{number[n]}" for n in order[1:]]
    lines.append(_yaml("tree", tree))
    return "\n".join(lines) + "\n"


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
