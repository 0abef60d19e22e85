"""Writing a draft model folder, for every import: spec lines with what each entry came from
in a comment, the ``draft:`` section of guesses, frames.csv, a draft of parts fixed where the
CAD placed them, and the end of every draft: its meshes, its own check, the install."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import yaml

from cad2sim.errors import Cad2SimError, ModelError
from cad2sim.io.freecad_shapes import ocp_available
from cad2sim.staging import install, staged
from cad2sim.text import inert
from cad2sim.transforms import Array, matrix_to_quat
from cad2sim.validation import load_model

if TYPE_CHECKING:
    import trimesh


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
        joints.append(entry(f"1-{k}", {"type": "fixed"}) + comment(remark))
    frames.update(interest)
    decide = {
        f"joints.1-{k}": f"GUESSED fixed ({remark}): give it its joint"
        for k, (_, remark, _) in enumerate(parts, start=2)
    }
    spec = [
        *(f"# {line}" for line in comments),
        yaml_line("name", names[0]),
        yaml_line("units", {"length": "mm", "angle": "deg", "mass": "kg"}),
        "links:",
        entry(1, names[0]),
        *(entry(k, names[k - 1]) for k in range(2, len(names) + 1)),
        "joints:",
        *joints,
        yaml_line("tree", [f"1-{k}" for k in range(2, len(names) + 1)]),
        *draft_section(decide),
    ]
    folder.parent.mkdir(parents=True, exist_ok=True)
    with staged(folder.parent, ".cad2sim-import-") as staging:
        write_frames(staging / "frames.csv", frames)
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


def draft_section(decide: Mapping[str, str]) -> list[str]:
    """The ``draft:`` section: each place of the spec that holds a guess, and what to decide
    there (``check`` repeats it until the section is deleted)."""
    if not decide:
        return []
    return ["draft:   # decide each, then delete its line (and this section when empty)"] + [
        entry(where, inert(what)) for where, what in decide.items()
    ]


def yaml_line(key: object, value: object) -> str:
    """``key: value`` as one line, emitted (a one-entry flow mapping without its braces)."""
    text = yaml.safe_dump({key: value}, default_flow_style=True, sort_keys=False, width=1000)
    return text.strip()[1:-1]


def entry(key: object, value: object) -> str:
    """An entry of a block mapping: ``  key: value``."""
    return "  " + yaml_line(key, value)


def comment(text: str) -> str:
    return "   # " + inert(text)


def write_frames(path: Path, frames: dict[str, Array]) -> None:
    rows = ["frame,x,y,z,qw,qx,qy,qz"]
    for name, T in frames.items():
        values = [*T[:3, 3], *matrix_to_quat(T[:3, :3])]
        rows.append(",".join([name, *(f"{0.0 if abs(v) < 1e-12 else v:.12f}" for v in values)]))
    path.write_text("\n".join(rows) + "\n")
