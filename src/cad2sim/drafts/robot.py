"""A robot description's model folder (URDF, MJCF): the draft every import of one builds, its
spec lines, and its writing (frames, spec, dynamics, meshes, the check, the install)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from cad2sim.drafts.writing import comment, draft_section, entry, write_frames, yaml_line
from cad2sim.errors import Cad2SimError, ModelError
from cad2sim.staging import install, staged
from cad2sim.text import inert
from cad2sim.transforms import Array
from cad2sim.validation import load_model

if TYPE_CHECKING:
    import trimesh

MeshMaker = Callable[[], "trimesh.Trimesh | None"]  # one shape of a link, in model coordinates


@dataclass
class Draft:
    """A robot's model folder, before it is written (SI)."""

    spec: list[str]
    frames: dict[str, Array]
    dynamics: dict[str, dict[str, object]]
    meshes: dict[str, list[MeshMaker]]  # link name -> its shapes
    link_frames: dict[str, str]  # the source's link (body) -> the model frame at its pose
    joint_keys: dict[str, str]  # the source's joint -> the model's joint (``i-j``)
    link_names: dict[str, str]  # the source's link (body) -> the model's link name
    notes: list[str] = field(default_factory=list)

    def in_memory(self) -> tuple[dict[str, Any], dict[str, Array]]:
        """The spec as a mapping and the frames, for :func:`cad2sim.build`."""
        spec = yaml.safe_load("\n".join(self.spec))
        spec.pop("draft", None)
        return spec, self.frames


def dynamics_entry(mass: float, com: Array, inertia: Array) -> dict[str, object]:
    """A link's dynamics.yaml entry: kg, the COM and the inertia about it (model axes, SI), the
    inertia as [ixx, iyy, izz, ixy, ixz, iyz]."""
    I = np.asarray(inertia, dtype=float)
    return {
        "mass": float(mass),
        "com": [float(x) for x in np.asarray(com)[:3]],
        "inertia": [float(I[i, j]) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))],
    }


def robot_spec(
    title: str,
    name: str,
    links: list[str],
    joints: Sequence[tuple[int, int, Mapping[str, object], str]],
    couplings: list[dict[str, object]],
    decide: Mapping[str, str],
    loops: Sequence[str] = (),
) -> list[str]:
    """mechanism.yaml's lines: ``links`` by number from 1, ``joints`` as (i, j, body, remark),
    and ``loops`` (the ``tree:`` and ``substructures:`` lines) as given."""
    spec = [
        f"# {inert(title)}",
        "# Links numbered along the tree; each joint's frame pair at its anchor, z along its",
        "# axis; SI units.",
        yaml_line("name", name),
        yaml_line("units", {"length": "m", "angle": "rad", "mass": "kg"}),
        "links:",
        *(entry(k, link) for k, link in enumerate(links, start=1)),
    ]
    if joints:
        spec.append("joints:")
        spec += [entry(f"{i}-{j}", dict(body)) + comment(remark) for i, j, body, remark in joints]
    if couplings:
        spec += ["couplings:", *(f"  - {yaml_line('c', c)[3:]}" for c in couplings)]
    return [*spec, *loops, *draft_section(decide)]


def write_draft(draft: Draft, folder: Path, force: bool, label: str, meshes: bool) -> None:
    """Write ``draft`` into ``folder``, whole or not at all: it must pass its own check.

    Raises:
        Cad2SimError: the folder would fail check (nothing is written).
    """
    folder.parent.mkdir(parents=True, exist_ok=True)
    with staged(folder.parent, ".cad2sim-import-") as staging:
        write_frames(staging / "frames.csv", draft.frames)  # in m, the spec's unit
        (staging / "mechanism.yaml").write_text("\n".join(draft.spec) + "\n")
        if draft.dynamics:
            (staging / "dynamics.yaml").write_text(
                f"# Mass properties from {inert(label)}: kg, m, kg*m^2; COM and inertia about it\n"
                "# in the model's axes at the zero pose.\n"
                + yaml.safe_dump(draft.dynamics, sort_keys=False, default_flow_style=None)
            )
        if meshes and draft.meshes:
            _write_meshes(staging / "meshes", draft)
        try:
            load_model(staging)
        except ModelError as error:
            raise Cad2SimError(
                f"{label}: its model folder would fail check, so nothing was written: "
                f"{'; '.join(map(str, error.problems))}"
            ) from None
        install(staging, folder, force)


def _write_meshes(folder: Path, draft: Draft) -> None:
    """One STL per link with shapes; a shape that cannot be made is a note (made by its maker)."""
    import trimesh

    folder.mkdir()
    for link, makers in draft.meshes.items():
        parts = [shape for make in makers if (shape := make()) is not None]
        if parts:  # stacked as they are: merging vertices costs seconds and changes nothing
            offsets = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
            vertices = np.vstack([p.vertices for p in parts])
            faces = np.vstack([p.faces + offset for p, offset in zip(parts, offsets, strict=True)])
            trimesh.Trimesh(vertices, faces, process=False).export(folder / f"{link}.stl")
