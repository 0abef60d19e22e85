"""A draft model folder as data, for every import: the spec's entries (each with what it came
from), the ``draft:`` section of guesses, the frames, dynamics and shapes.  It is built in memory
as a mapping (:meth:`Draft.spec`) and rendered as YAML with comments only when it is written
(:meth:`Draft.text`); :func:`write_draft` writes it whole or not at all and validates it once.

Every value in the YAML comes from the YAML emitter and names from a file appear in comments
only through :func:`cad2sim.ground.text.inert`, so no label can add YAML of its own.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml

from cad2sim.ground.errors import Cad2SimError, ModelError
from cad2sim.ground.staging import install, staged
from cad2sim.ground.text import inert
from cad2sim.ground.transforms import Array, matrix_to_quat
from cad2sim.model.model import Model
from cad2sim.validation import load_model

if TYPE_CHECKING:
    import trimesh

MeshMaker = Callable[[], "trimesh.Trimesh | None"]  # a link's shape, model coordinates


@dataclass
class Entry:
    """One entry of a spec section with what it came from (a comment beside it); ``remarks``
    comment the fields of a multi-line entry (a substructure's inputs, say)."""

    key: object
    value: Any
    remark: str = ""
    remarks: dict[str, str] = field(default_factory=dict)


@dataclass
class Draft:
    """A model folder before it is written.  Lengths in ``units``; dynamics SI."""

    name: str
    units: dict[str, str]
    header: list[str]  # comment lines opening mechanism.yaml
    links: list[Entry]  # number -> name
    joints: list[Entry]  # "i-j" -> the joint's fields
    frames: dict[str, Array]
    tree: list[str] | None = None
    substructures: list[Entry] = field(default_factory=list)  # key unused
    couplings: list[Entry] = field(default_factory=list)  # key unused
    tolerances: Entry | None = None
    footer: list[str] = field(default_factory=list)  # comment lines after the entries
    decide: dict[str, str] = field(default_factory=dict)  # spec place -> what to decide
    dynamics: dict[str, dict[str, object]] = field(default_factory=dict)
    meshes: dict[str, list[MeshMaker]] = field(default_factory=dict)  # link name -> shapes
    notes: list[str] = field(default_factory=list)
    link_frames: dict[str, str] = field(default_factory=dict)  # source link -> model frame
    joint_keys: dict[str, str] = field(default_factory=dict)  # source joint -> ``i-j``
    link_names: dict[str, str] = field(default_factory=dict)  # source link -> model link
    label: str = ""  # the source, as messages name it

    def spec(self) -> dict[str, Any]:
        """mechanism.yaml as a mapping (the ``draft:`` section included), for
        :func:`cad2sim.build` and the loop proposals."""
        spec: dict[str, Any] = {"name": self.name, "units": dict(self.units)}
        if self.tolerances is not None:
            spec["tolerances"] = self.tolerances.value
        spec["links"] = {e.key: e.value for e in self.links}
        if self.joints:
            spec["joints"] = {e.key: e.value for e in self.joints}
        if self.tree is not None:
            spec["tree"] = list(self.tree)
        if self.substructures:
            spec["substructures"] = [dict(e.value) for e in self.substructures]
        if self.couplings:
            spec["couplings"] = [dict(e.value) for e in self.couplings]
        if self.decide:
            spec["draft"] = dict(self.decide)
        return spec

    def text(self) -> str:
        """mechanism.yaml as written: the entries with their comments, then ``draft:``."""
        lines = [f"# {inert(line)}" for line in self.header]
        lines += [_line("name", self.name), _line("units", self.units)]
        if self.tolerances is not None:
            lines.append(
                _line("tolerances", self.tolerances.value) + comment(self.tolerances.remark)
            )
        lines.append("links:")
        lines += [_entry(e.key, e.value) + comment(e.remark) for e in self.links]
        if self.joints:
            lines.append("joints:")
            lines += [_entry(e.key, e.value) + comment(e.remark) for e in self.joints]
        if self.tree is not None:
            lines.append(_line("tree", self.tree))
        if self.substructures:
            lines.append("substructures:")
            for e in self.substructures:
                for n, (key, value) in enumerate(e.value.items()):
                    lead = "  - " if n == 0 else "    "
                    lines.append(lead + _line(key, value) + comment(e.remarks.get(key, "")))
        if self.couplings:
            lines.append("couplings:")
            lines += [f"  - {_flow(e.value)}" + comment(e.remark) for e in self.couplings]
        lines += [f"# {inert(line)}" for line in self.footer]
        if self.decide:
            lines.append(
                "draft:   # decide each, then delete its line (and this section when empty)"
            )
            lines += [_entry(where, inert(what)) for where, what in self.decide.items()]
        return "\n".join(lines) + "\n"


def dynamics_entry(mass: float, com: Array, inertia: Array) -> dict[str, object]:
    """A link's dynamics.yaml entry: kg, the COM and the inertia about it (model axes, SI), the
    inertia as [ixx, iyy, izz, ixy, ixz, iyz]."""
    I = np.asarray(inertia, dtype=float)
    return {
        "mass": float(mass),
        "com": [float(x) for x in np.asarray(com)[:3]],
        "inertia": [float(I[i, j]) for i, j in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))],
    }


def write_draft(draft: Draft, folder: Path, force: bool = False, meshes: bool = True) -> Model:
    """Write ``draft`` into ``folder`` whole or not at all — it must pass its own check — and
    return the validated Model of the written folder (validated once, in the staging folder).

    Raises:
        Cad2SimError: the draft would fail check (nothing is written).
        ExportError: files cad2sim did not write are in the way (without ``force``).
    """
    folder = Path(folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    with staged(folder.parent, ".cad2sim-import-") as staging:
        _write_frames(staging / "frames.csv", draft.frames)
        (staging / "mechanism.yaml").write_text(draft.text())
        if draft.dynamics:
            (staging / "dynamics.yaml").write_text(
                f"# Mass properties from {inert(draft.label)}: kg, m, kg*m^2; COM and inertia "
                "about it\n# in the model's axes at the zero pose.\n"
                + yaml.safe_dump(draft.dynamics, sort_keys=False, default_flow_style=None)
            )
        if meshes and draft.meshes:
            _write_meshes(staging / "meshes", draft.meshes)
        try:
            model = load_model(staging)
        except ModelError as error:
            raise Cad2SimError(
                f"{draft.label}: its draft would fail check, so nothing was written: "
                f"{'; '.join(map(str, error.problems))}"
            ) from None
        install(staging, folder, force)
        return model.moved(staging, folder)


def _write_meshes(folder: Path, meshes: dict[str, list[MeshMaker]]) -> None:
    """One STL per link with shapes; a shape that cannot be made is a note (made by its maker)."""
    import trimesh

    folder.mkdir()
    for link, makers in meshes.items():
        parts = [shape for make in makers if (shape := make()) is not None]
        if parts:  # stacked as they are: merging vertices costs seconds and changes nothing
            offsets = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
            vertices = np.vstack([p.vertices for p in parts])
            faces = np.vstack([p.faces + offset for p, offset in zip(parts, offsets, strict=True)])
            trimesh.Trimesh(vertices, faces, process=False).export(folder / f"{link}.stl")


def _write_frames(path: Path, frames: dict[str, Array]) -> None:
    rows = ["frame,x,y,z,qw,qx,qy,qz"]
    for name, T in frames.items():
        values = [*T[:3, 3], *matrix_to_quat(T[:3, :3])]
        rows.append(",".join([name, *(f"{0.0 if abs(v) < 1e-12 else v:.12f}" for v in values)]))
    path.write_text("\n".join(rows) + "\n")


def comment(text: str) -> str:
    """A comment beside an entry (nothing for no text)."""
    return f"   # {inert(text)}" if text else ""


def _flow(value: object) -> str:
    return yaml.safe_dump(value, default_flow_style=True, sort_keys=False, width=1000).strip()


def _line(key: object, value: object) -> str:
    """``key: value`` as one line, emitted (a one-entry flow mapping without its braces)."""
    return _flow({key: value})[1:-1]


def _entry(key: object, value: object) -> str:
    """An entry of a block mapping: ``  key: value``."""
    return "  " + _line(key, value)
