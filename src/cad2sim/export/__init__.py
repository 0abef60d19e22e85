"""Exporters: the validated mechanism written for the simulators and tools that load it.

``export(mech, formats, folder)`` builds what every format shares once, the plan
(:mod:`plan`: the bodies and one-axis joints, the export names, each body's mass properties and
mesh written once into ``meshes/``, the loops' follower equations), then runs each format's
writer on it.  ``FORMATS`` is the one registry of formats: writer and verifying engine.  It
writes into a temporary folder and moves the files into ``folder`` only when everything
succeeded, so a failed export leaves nothing behind.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from cad2sim.export.mjcf import write_mjcf
from cad2sim.export.notes import Notes
from cad2sim.export.openrave import write_openrave
from cad2sim.export.plan import ExportPlan, build_plan
from cad2sim.export.sdf import write_sdf
from cad2sim.export.urdf import write_urdf
from cad2sim.ground.errors import ExportError
from cad2sim.ground.staging import check_output, install, staged

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism

Writer = Callable[[ExportPlan, Path, Notes], Path]


@dataclass(frozen=True)
class Format:
    """One export format: its writer, and the engine :mod:`cad2sim.verify` proves it in."""

    writer: Writer
    engine: str  # a key of cad2sim.verify.engines.ENGINES


FORMATS: dict[str, Format] = {
    "openrave": Format(write_openrave, "openrave-reader"),
    "urdf": Format(write_urdf, "pinocchio"),
    "mjcf": Format(write_mjcf, "mujoco"),
    "sdf": Format(write_sdf, "drake"),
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


def write_format(plan: ExportPlan, fmt: str, folder: Path) -> tuple[Path, Notes]:
    """Write one format of a plan into ``folder`` (where the plan put its meshes)."""
    notes = Notes()
    return FORMATS[fmt].writer(plan, folder, notes), notes


def export(
    mech: Mechanism, formats: str | Iterable[str], folder: str | Path, force: bool = False
) -> ExportResult:
    """Write ``mech`` as ``formats`` (``"all"``, ``"urdf"``, ``"urdf,mjcf"`` or a list) into
    ``folder``, whole or not at all (:mod:`cad2sim.ground.staging`): a re-export replaces the
    files of the previous one; files cad2sim did not write are replaced only with ``force``.

    Raises:
        ExportError: an unknown format, a model a format cannot be written for, an output inside
            the model folder, or files in the way.
    """
    names = parse_formats(formats)
    folder = Path(folder)
    check_output(folder, mech.model.folder)
    folder.parent.mkdir(parents=True, exist_ok=True)
    with staged(folder.parent, ".cad2sim-export-") as staging:
        plan = build_plan(mech, staging)
        result = ExportResult(renamed=dict(plan.structure.names.renamed))
        if result.renamed:
            result.warnings.append(
                "renamed for the formats' reserved names and clashes: "
                + ", ".join(f"{a} -> {b}" for a, b in result.renamed.items())
            )
        result.warnings += plan.warnings
        for name in names:
            main, notes = write_format(plan, name, staging)
            result.main[name] = folder / main.relative_to(staging)
            result.warnings += [f"{name}: {w}" for w in dict.fromkeys(notes.warnings)]
            if notes.inexpressible:
                result.inexpressible[name] = list(dict.fromkeys(notes.inexpressible))
        result.files = install(staging, folder, force)
    return result
