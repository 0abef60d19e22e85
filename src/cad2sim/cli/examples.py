"""``cad2sim examples``: the shipped example models, listed or copied out."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from cad2sim.catalog import REPOSITORY_ONLY, copy_example, examples
from cad2sim.cli.app import ForceOption, _run, app, out, table
from cad2sim.ground.text import inert


@app.command("examples")
def examples_command(
    name: Annotated[str | None, typer.Argument(help="The example to copy out.")] = None,
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder to copy it into.")] = Path(
        "."
    ),
    every: Annotated[
        bool, typer.Option("--all", help="Copy every example (as the documentation's paths).")
    ] = False,
    force: ForceOption = False,
) -> None:
    """List the shipped example models, or copy one (or --all) into a folder to try the
    commands on: `cad2sim examples --all -o examples` makes the documentation's paths work."""
    if every:
        for example in examples():
            out.print(f"{example.name}: {escape(inert(str(_copy(example.name, output, force))))}")
        return
    if name is None:
        listing = table("shipped examples (cad2sim examples NAME copies one out)")
        listing.add_column("name")
        listing.add_column("what it is")
        for example in examples():
            listing.add_row(example.name, escape(inert(example.summary)))
        out.print(listing)
        missing = [n for n in REPOSITORY_ONLY if n not in {e.name for e in examples()}]
        for other in missing:
            out.print(f"{other}: {REPOSITORY_ONLY[other]}")
        return
    out.print(f"{name}: {escape(inert(str(_copy(name, output, force))))}")


def _copy(name: str, output: Path, force: bool) -> Path:
    return _run(lambda: copy_example(name, output, force))
