"""Imports: every format a model folder is drafted from, in one table (:data:`IMPORTERS`).

Each importer is a reader and a planner: the reader (in ``io/``) reads the file once, through
:mod:`cad2sim.ground.files`, into a record; the planner turns the record into a :class:`Draft`
(data) — one planner for every robot description (:mod:`cad2sim.imports.robot`), one per kind
of CAD assembly.  :func:`import_` is the one route after that: the draft is written whole
(:func:`~cad2sim.imports.draft.write_draft`, validated once) or built in memory, and returned as
an :class:`Imported`: the Mechanism, the draft's notes and the folder.  The CLI's ``import-*``
commands and the per-format functions are made from the table; adding a format is its reader,
its table entry and its test.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from cad2sim.ground.errors import InputError
from cad2sim.ground.text import shown_name
from cad2sim.imports.draft import Draft, write_draft
from cad2sim.mechanism import Mechanism
from cad2sim.validation import build_model


@dataclass(frozen=True)
class ImportOptions:
    """What an import may be told besides its files; each importer lists those it reads."""

    package_dirs: tuple[Path, ...] = ()  # folders holding ROS packages (package:// meshes)
    meshes: bool = True  # write the shapes as meshes/


@dataclass(frozen=True)
class Importer:
    """One format: how its files are recognised, read and planned, and how its command reads.

    ``plan`` takes the files (one, or several where ``several``) and the options.  ``drafts``:
    the result is a draft for a person to complete (CAD), not a model that is ready (robots).
    """

    format: str
    title: str
    suffixes: tuple[str, ...]
    plan: Callable[[list[Path], ImportOptions], Draft]
    metavar: str
    argument: str  # the command's help for its file argument
    summary: str  # the command's help
    options: frozenset[str] = frozenset()  # the ImportOptions fields it reads
    several: bool = False
    drafts: bool = False


@dataclass
class Imported:
    """An import's result: the Mechanism, what the import says (notes), the folder written
    (None for an import in memory), the draft it came from and the importer that made it."""

    mechanism: Mechanism
    notes: list[str]
    folder: Path | None
    draft: Draft = field(repr=False)
    importer: Importer = field(repr=False)


def _urdf(paths: list[Path], options: ImportOptions) -> Draft:
    from cad2sim.imports.robot import plan_robot
    from cad2sim.io.robots.urdf import urdf_record

    return plan_robot(urdf_record(paths[0], options.package_dirs))


def _mjcf(paths: list[Path], options: ImportOptions) -> Draft:
    from cad2sim.imports.robot import plan_robot
    from cad2sim.io.robots.mjcf import mjcf_record

    return plan_robot(mjcf_record(paths[0]))


def _sdf(paths: list[Path], options: ImportOptions) -> Draft:
    from cad2sim.imports.robot import plan_robot
    from cad2sim.io.robots.sdf import sdf_record

    return plan_robot(sdf_record(paths[0]))


def _freecad(paths: list[Path], options: ImportOptions) -> Draft:
    from cad2sim.imports.freecad import plan_freecad

    return plan_freecad(paths[0])


def _step(paths: list[Path], options: ImportOptions) -> Draft:
    from cad2sim.imports.step import plan_step

    return plan_step(paths)


IMPORTERS: dict[str, Importer] = {
    importer.format: importer
    for importer in (
        Importer(
            "urdf",
            "URDF",
            (".urdf",),
            _urdf,
            "ROBOT.urdf",
            "A URDF file (xacro expanded).",
            "Import a URDF robot as a model folder (frames.csv, mechanism.yaml, dynamics, meshes).",
            frozenset({"package_dirs", "meshes"}),
        ),
        Importer(
            "mjcf",
            "MJCF",
            (".xml", ".mjcf"),
            _mjcf,
            "MODEL.xml",
            "A MuJoCo MJCF file.",
            "Import a MuJoCo model as a model folder (frames.csv, mechanism.yaml, dynamics, "
            "meshes).",
            frozenset({"meshes"}),
        ),
        Importer(
            "sdf",
            "SDFormat",
            (".sdf",),
            _sdf,
            "MODEL.sdf",
            "An SDFormat file.",
            "Import an SDFormat model as a model folder (frames.csv, mechanism.yaml, dynamics).",
        ),
        Importer(
            "freecad",
            "FreeCAD",
            (".fcstd",),
            _freecad,
            "ASSEMBLY",
            "A FreeCAD 1.0 Assembly or an Assembly4 assembly (.FCStd).",
            "Draft a model folder (frames.csv, mechanism.yaml, meshes) from a FreeCAD assembly.",
            drafts=True,
        ),
        Importer(
            "step",
            "STEP",
            (".step", ".stp"),
            _step,
            "STEP...",
            "A STEP assembly (.step, .stp), or several files in one coordinate system (a robot "
            "published as one file per link).",
            "Draft a model folder (frames.csv, mechanism.yaml, meshes) from STEP files.",
            several=True,
            drafts=True,
        ),
    )
}


def format_of(path: Path) -> str:
    """The importer a file's suffix names.

    Raises:
        InputError: no importer reads such files.
    """
    suffix = path.suffix.lower()
    for importer in IMPORTERS.values():
        if suffix in importer.suffixes:
            return importer.format
    known = ", ".join(f"{s} ({i.title})" for i in IMPORTERS.values() for s in i.suffixes)
    found = shown_name(suffix or "files without a suffix")
    raise InputError(f"{shown_name(path.name)}: no importer reads {found}; it reads {known}")


def import_(
    path: str | Path | Sequence[str | Path],
    folder: str | Path | None = None,
    *,
    format: str | None = None,
    force: bool = False,
    meshes: bool = True,
    package_dirs: Sequence[str | Path] = (),
) -> Imported:
    """Import a file (several for STEP) in any format :data:`IMPORTERS` holds, the format
    from the suffix unless given: with ``folder``, its model folder written there (frames,
    spec, dynamics, meshes) and loaded; without, built in memory (the same kinematics, limits,
    names and inertials; no meshes).

    Raises:
        InputError: an unknown format, or several files for a format that takes one.
        ModelError: the file cannot be read, or holds what a model folder cannot express.
        Cad2SimError: the draft would fail check (nothing is written).
        ExportError: files cad2sim did not write are in ``folder`` (without ``force``).
    """
    paths = [Path(path)] if isinstance(path, str | Path) else [Path(p) for p in path]
    if not paths:
        raise InputError("import: no file given")
    importer = IMPORTERS.get(format or format_of(paths[0]))
    if importer is None:
        raise InputError(
            f"format {shown_name(str(format))}: expected one of {', '.join(IMPORTERS)}"
        )
    if len(paths) > 1 and not importer.several:
        raise InputError(f"{importer.title} import takes one file, found {len(paths)}")
    options = ImportOptions(tuple(Path(p) for p in package_dirs), meshes)
    draft = importer.plan(paths, options)
    if folder is None:
        model = build_model(draft.spec(), draft.frames, dynamics=draft.dynamics)
        return Imported(Mechanism(model), draft.notes, None, draft, importer)
    model = write_draft(draft, Path(folder), force, meshes)
    return Imported(Mechanism(model), draft.notes, Path(folder), draft, importer)


def import_urdf(
    path: str | Path,
    folder: str | Path | None = None,
    *,
    package_dirs: Sequence[str | Path] = (),
    meshes: bool = True,
    force: bool = False,
) -> Imported:
    """A URDF robot (:func:`import_` with ``format="urdf"``)."""
    return import_(
        path, folder, format="urdf", package_dirs=package_dirs, meshes=meshes, force=force
    )


def import_mjcf(
    path: str | Path, folder: str | Path | None = None, *, meshes: bool = True, force: bool = False
) -> Imported:
    """A MuJoCo MJCF model (:func:`import_` with ``format="mjcf"``)."""
    return import_(path, folder, format="mjcf", meshes=meshes, force=force)


def import_sdf(
    path: str | Path, folder: str | Path | None = None, *, force: bool = False
) -> Imported:
    """An SDFormat model (:func:`import_` with ``format="sdf"``)."""
    return import_(path, folder, format="sdf", force=force)


def import_freecad(
    path: str | Path, folder: str | Path | None = None, *, force: bool = False
) -> Imported:
    """A FreeCAD assembly's draft (:func:`import_` with ``format="freecad"``)."""
    return import_(path, folder, format="freecad", force=force)


def import_step(
    paths: str | Path | Sequence[str | Path],
    folder: str | Path | None = None,
    *,
    force: bool = False,
) -> Imported:
    """A STEP assembly's draft, from one file or several (:func:`import_` with
    ``format="step"``)."""
    return import_(paths, folder, format="step", force=force)
