"""``cad2sim import`` and ``cad2sim import-<format>``: one command, made for each entry of
:data:`cad2sim.imports.IMPORTERS` (its file argument and the options it reads) and once for
any format, told by the suffix or ``--format``."""

from __future__ import annotations

import inspect
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape

from cad2sim.cli.app import ForceOption, _run, app, err, out
from cad2sim.ground.text import inert
from cad2sim.imports import IMPORTERS, Imported, Importer, import_

OPTIONS: dict[str, tuple[str, Any, Any]] = {  # ImportOptions field -> (parameter, type, default)
    "package_dirs": (
        "package_dir",
        Annotated[
            list[Path] | None,
            typer.Option(
                "--package-dir",
                help="A folder holding ROS packages (or a package itself) that package:// "
                "mesh references name; the file's own ancestors are searched too.",
            ),
        ],
        None,
    ),
    "meshes": (
        "meshes",
        Annotated[
            bool, typer.Option("--meshes/--no-meshes", help="Write the shapes as meshes (default).")
        ],
        True,
    ),
}
OUTPUT = Annotated[Path, typer.Option("-o", "--output", help="Model folder to write.")]


def _command(importer: Importer | None) -> None:
    """Register the command of ``importer`` (None: of every format)."""
    several = importer is None or importer.several
    argument = typer.Argument(
        metavar="FILE..." if importer is None else importer.metavar,
        help="The file to import (several STEP files: in one coordinate system); its format "
        f"from its suffix: {', '.join(s for i in IMPORTERS.values() for s in i.suffixes)}."
        if importer is None
        else importer.argument,
    )
    parameters = [
        _parameter("files", Annotated[list[Path] if several else Path, argument]),
        _parameter("output", OUTPUT),
    ]
    if importer is None:
        parameters.append(
            _parameter(
                "format",
                Annotated[
                    str | None,
                    typer.Option(
                        "--format",
                        metavar="|".join(IMPORTERS),
                        help="The format (default: suffix).",
                    ),
                ],
                None,
            )
        )
    read = (
        set().union(*(i.options for i in IMPORTERS.values()))
        if importer is None
        else importer.options
    )
    for name in sorted(read):
        parameter, kind, default = OPTIONS[name]
        parameters.append(_parameter(parameter, kind, default))
    parameters.append(_parameter("force", ForceOption, False))

    def command(**given: Any) -> None:
        files = given["files"] if isinstance(given["files"], list) else [given["files"]]
        output: Path = given["output"]
        with err.status(f"reading {', '.join(f.name for f in files)}"):
            result = _run(
                lambda: import_(
                    files,
                    output,
                    format=given.get("format") or (importer.format if importer else None),
                    force=given["force"],
                    meshes=given.get("meshes", True),
                    package_dirs=tuple(given.get("package_dir") or ()),
                )
            )
        _say(result, output)

    command.__signature__ = inspect.Signature(parameters)  # type: ignore[attr-defined]
    command.__doc__ = (
        "Import a robot description or draft a model folder from CAD, whatever the format."
        if importer is None
        else importer.summary
    )
    name = "import" if importer is None else f"import-{importer.format}"
    command.__name__ = name.replace("-", "_")
    app.command(name)(command)


def _parameter(name: str, kind: Any, default: Any = inspect.Parameter.empty) -> inspect.Parameter:
    return inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default, annotation=kind)


def _say(result: Imported, output: Path) -> None:
    """What an import says: its notes, then the folder and what to do next."""
    for note in result.notes:
        err.print(f"[yellow]note:[/] {escape(inert(note))}")
    where = escape(inert(str(output)))
    files = [f for f in ("mechanism.yaml", "frames.csv", "dynamics.yaml") if (output / f).is_file()]
    if (output / "meshes").is_dir():
        files.append("meshes/")
    if result.importer.drafts:
        out.print(
            f"model draft: {where} ({', '.join(files)}); review what its comments say was "
            f"guessed, then: cad2sim check {where}"
        )
        return
    left = "; what the file holds that a model folder cannot is listed in its draft: section"
    out.print(
        f"model: {where} ({', '.join(files)}), which passes cad2sim check {where}"
        f"{left if result.draft.decide else ''}"
    )


_command(None)
for _importer in IMPORTERS.values():
    _command(_importer)
