"""Exporters: the validated mechanism written for the simulators and tools that load it.

``export(mech, formats, folder)`` builds what every format shares once — the bodies and one-axis
joints (:mod:`structure`), the export names (:mod:`names`), each body's mass properties and mesh
(:mod:`assets`, each mesh written once into ``meshes/``) — then runs each format's writer.  It
writes into a temporary folder and moves the files into ``folder`` only when everything
succeeded, so a failed export leaves nothing behind.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from cad2sim.errors import ExportError
from cad2sim.export.assets import BodyAssets, body_assets
from cad2sim.export.mjcf import write_mjcf
from cad2sim.export.notes import Notes
from cad2sim.export.openrave import write_openrave
from cad2sim.export.sdf import write_sdf
from cad2sim.export.structure import Structure, build_structure
from cad2sim.export.urdf import write_urdf

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism

Writer = Callable[["Mechanism", Structure, dict[str, BodyAssets], Path, Notes], Path]
FORMATS: dict[str, Writer] = {
    "openrave": write_openrave,
    "urdf": write_urdf,
    "mjcf": write_mjcf,
    "sdf": write_sdf,
}


@dataclass
class ExportResult:
    """What an export wrote: its main file per format, every file, the warnings (each once),
    per format what its file cannot reproduce of cad2sim's kinematics, and the names that had to
    change for the formats' rules (model name -> exported name)."""

    main: dict[str, Path] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    inexpressible: dict[str, list[str]] = field(default_factory=dict)
    renamed: dict[str, str] = field(default_factory=dict)


def parse_formats(formats: str | Iterable[str], known: Iterable[str] = FORMATS) -> list[str]:
    """Format names from ``"all"``, ``"urdf,mjcf"`` or a list of such, in registry order."""
    known = list(known)
    items = [formats] if isinstance(formats, str) else list(formats)
    wanted = {n.strip().lower() for item in items for n in item.split(",") if n.strip()}
    if not wanted:
        raise ExportError(f"no format given; available: {', '.join(known)}, all")
    if "all" in wanted:
        return known
    unknown = sorted(wanted - set(known))
    if unknown:
        raise ExportError(
            f"unknown format{'s' * (len(unknown) > 1)} {', '.join(map(repr, unknown))}; "
            f"available: {', '.join(known)}, all"
        )
    return [n for n in known if n in wanted]


def export(mech: Mechanism, formats: str | Iterable[str], folder: str | Path) -> ExportResult:
    """Write ``mech`` as ``formats`` (``"all"``, ``"urdf"``, ``"urdf,mjcf"`` or a list) into
    ``folder``.

    Raises:
        ExportError: an unknown format, or a model a format cannot be written for.
    """
    names = parse_formats(formats)
    folder = Path(folder)
    structure = build_structure(mech)
    result = ExportResult(renamed=dict(structure.names.renamed))
    if result.renamed:
        result.warnings.append(
            "renamed for the formats' reserved names and clashes: "
            + ", ".join(f"{a} -> {b}" for a, b in result.renamed.items())
        )
    folder.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder.parent, prefix=".cad2sim-export-") as tmp:
        staging = Path(tmp)
        shared = Notes()
        assets = {
            b.name: body_assets(mech.model, b, staging, shared.warnings) for b in structure.bodies
        }
        result.warnings += list(dict.fromkeys(shared.warnings))
        for name in names:
            notes = Notes()
            main = FORMATS[name](mech, structure, assets, staging, notes)
            result.main[name] = folder / main.relative_to(staging)
            result.warnings += [f"{name}: {w}" for w in dict.fromkeys(notes.warnings)]
            if notes.inexpressible:
                result.inexpressible[name] = list(dict.fromkeys(notes.inexpressible))
        folder.mkdir(parents=True, exist_ok=True)
        for path in sorted(staging.rglob("*")):
            if path.is_file():
                target = folder / path.relative_to(staging)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.move(str(path), target)
                result.files.append(target)
    return result
