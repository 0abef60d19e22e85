"""Exporters: the validated mechanism written for the simulators and tools that load it.

``export(mech, fmt, folder)`` writes into a temporary folder and moves the files into ``folder``
only when everything succeeded, so a failed export leaves nothing behind.
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from cad2sim.errors import ExportError
from cad2sim.export.mjcf import write_mjcf
from cad2sim.export.openrave import write_openrave
from cad2sim.export.sdf import write_sdf
from cad2sim.export.structure import Structure, build_structure
from cad2sim.export.urdf import write_urdf

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism

Writer = Callable[["Mechanism", Structure, Path, list[str]], Path]
FORMATS: dict[str, Writer] = {
    "openrave": write_openrave,
    "urdf": write_urdf,
    "mjcf": write_mjcf,
    "sdf": write_sdf,
}


@dataclass
class ExportResult:
    """What an export wrote: its main file per format, every file, and the warnings."""

    main: dict[str, Path] = field(default_factory=dict)
    files: list[Path] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)


def export(mech: Mechanism, fmt: str, folder: str | Path) -> ExportResult:
    """Write ``mech`` as ``fmt`` (a format name or ``"all"``) into ``folder``."""
    names = list(FORMATS) if fmt == "all" else [fmt]
    unknown = [n for n in names if n not in FORMATS]
    if unknown:
        raise ExportError(f"unknown format {fmt!r}; available: {', '.join(FORMATS)}, all")
    folder = Path(folder)
    structure = build_structure(mech)
    result = ExportResult()
    folder.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=folder.parent, prefix=".cad2sim-export-") as tmp:
        staging = Path(tmp)
        for name in names:
            warnings: list[str] = []
            main = FORMATS[name](mech, structure, staging, warnings)
            result.main[name] = folder / main.relative_to(staging)
            result.warnings += [f"{name}: {w}" for w in dict.fromkeys(warnings)]
        folder.mkdir(parents=True, exist_ok=True)
        for path in sorted(staging.rglob("*")):
            if path.is_file():
                target = folder / path.relative_to(staging)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.move(str(path), target)
                result.files.append(target)
    return result
