"""``cad2sim export`` and ``cad2sim verify``: writing the mechanism for other tools, and proving
the written files in their engines."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.markup import escape

from cad2sim.cli.app import (
    ForceOption,
    ModelArg,
    TrustOption,
    _factors,
    _parse_q,
    _run,
    app,
    err,
    load_model,
    out,
    table,
)
from cad2sim.cli.loads import GravityOption, PayloadOption, RateOption, path_loads
from cad2sim.export import FORMATS, parse_formats
from cad2sim.export import export as export_model
from cad2sim.ground.text import inert
from cad2sim.verify import verify as verify_formats

OutputFolder = Annotated[Path, typer.Option("-o", "--output", help="Folder to write into.")]


def _formats_option(known: list[str]) -> object:
    return typer.Option(
        "--to",
        metavar="FORMATS",
        help=f"Formats: {', '.join(known)} or all; a comma list, or --to repeated.",
        show_default="all",
    )


@app.command()
def export(
    model: ModelArg,
    trust: TrustOption = False,
    to: Annotated[list[str] | None, _formats_option(list(FORMATS))] = None,
    output: OutputFolder = Path("out"),
    force: ForceOption = False,
) -> None:
    """Write the model for simulators (URDF, MJCF, ...) with its meshes, SI units."""
    formats = _run(lambda: parse_formats(to or ["all"]))
    mech = load_model(model, trust)
    with err.status(f"exporting {mech.name} as {', '.join(formats)}"):
        result = _run(lambda: export_model(mech, formats, output, force))
    for warning in result.warnings:
        err.print(f"[yellow]warning:[/] {escape(inert(warning))}")
    for fmt, lines in result.inexpressible.items():
        for line in lines:
            err.print(f"[yellow]warning:[/] {fmt}: {escape(inert(line))}")
    for fmt, path in result.main.items():
        out.print(f"{fmt}: {escape(inert(str(path)))}")
    meshes = [p for p in result.files if p.parent.name == "meshes"]
    if meshes:
        out.print(f"meshes: {len(set(meshes))} files in {escape(inert(str(meshes[0].parent)))}")


@app.command()
def verify(
    model: ModelArg,
    trust: TrustOption = False,
    to: Annotated[list[str] | None, _formats_option(list(FORMATS))] = None,
    n: Annotated[int, typer.Option("--n", help="Random configurations to compare.", min=1)] = 200,
    tolerance: Annotated[float, typer.Option(help="Largest error accepted (m and rad).")] = 1e-9,
    dynamics_tolerance: Annotated[
        float, typer.Option(help="Largest relative error of forces and mass matrices.")
    ] = 1e-9,
) -> None:
    """Export, load each file in its engine, and compare its FK and dynamics with cad2sim's.

    Every format gets a row: pass, FAIL, error, skipped (engine missing) or not expressible
    (the format cannot state part of the model).  The inertials column is the worst relative
    error of the engine's inverse dynamics and mass matrix of the spanning tree at random
    states (models with inertials; "-" where the engine computes none).  Exits 1 on a FAIL or
    an error.
    """
    formats = _run(lambda: parse_formats(to or ["all"]))
    mech = load_model(model, trust)
    with err.status(f"verifying {mech.name}: {', '.join(formats)} at {n} configurations"):
        checks = _run(
            lambda: verify_formats(
                mech, formats, n=n, tolerance=tolerance, dynamics_tolerance=dynamics_tolerance
            )
        )
    results = table(f"{mech.name}: exports against cad2sim's FK and dynamics")
    for column in (
        "format",
        "engine",
        "configurations",
        "worst position [m]",
        "worst rotation [rad]",
        "loop closure [m]",
        "inertials [rel.]",
        "result",
    ):
        results.add_column(escape(column))
    for c in checks:
        results.add_row(
            c.format,
            c.engine,
            str(c.configurations) if c.configurations else "-",
            _error_text(c.position),
            _error_text(c.rotation),
            _error_text(c.closure),
            _error_text(c.dynamics),
            STATUS_STYLE[c.status].format(escape(c.status)),
        )
    out.print(results)
    for c in checks:
        if c.reason:
            out.print(f"{c.format}: {c.status}: {escape(inert(c.reason))}")
    if any(c.failed for c in checks):
        raise typer.Exit(1)


PICTURE_SUFFIXES = (".png", ".pdf", ".svg")

STATUS_STYLE = {
    "pass": "[green]{}[/]",
    "FAIL": "[bold red]{}[/]",
    "error": "[bold red]{}[/]",
    "skipped": "[yellow]{}[/]",
    "not expressible": "[yellow]{}[/]",
}


def _error_text(value: float | None) -> str:
    return "-" if value is None else f"{value:.2e}"


@app.command()
def doc(
    model: ModelArg,
    trust: TrustOption = False,
    output: OutputFolder = Path("doc"),
    pdf: Annotated[bool, typer.Option("--pdf", help="Also compile it with pdflatex.")] = False,
    force: ForceOption = False,
    path: Annotated[
        Path | None,
        typer.Option("--path", help="Add a Loads section for this path (a CSV as for torques)."),
    ] = None,
    rate: RateOption = None,
    payload: PayloadOption = "",
    gravity: GravityOption = "0,0,-9.81",
) -> None:
    """Write a LaTeX report of the mechanism (tables, FK equations, DH, pictures; with --path,
    the actuator loads along it)."""
    from cad2sim.report.latex import write_report

    mech = load_model(model, trust)
    loads = None if path is None else path_loads(mech, path, rate, payload, gravity)
    with err.status(f"writing the report of {mech.name}" + (" and compiling it" if pdf else "")):
        report = _run(lambda: write_report(mech, output, pdf=pdf, force=force, loads=loads))
    out.print(f"tex: {escape(inert(str(report.tex)))}")
    out.print(f"figures: {len(report.figures)} in {escape(inert(str(report.tex.parent)))}")
    if report.pdf is not None:
        out.print(f"pdf: {escape(inert(str(report.pdf)))}")


@app.command()
def show(
    model: ModelArg,
    trust: TrustOption = False,
    q: Annotated[
        str, typer.Option("--q", help="Coordinates in the model's units, as for fk.")
    ] = "",
    output: Annotated[
        Path, typer.Option("-o", "--output", help="Picture file (.png, .pdf).")
    ] = Path("picture.png"),
) -> None:
    """Draw the mechanism at a configuration into a picture."""
    from cad2sim.render import picture

    if output.suffix.lower() not in PICTURE_SUFFIXES:
        err.print(
            f"[bold red]error:[/] {escape(inert(str(output)))}: a picture is written as "
            f"{', '.join(PICTURE_SUFFIXES)}; found {escape(inert(output.suffix or 'no suffix'))}"
        )
        raise typer.Exit(1)
    if output.is_dir():
        err.print(f"[bold red]error:[/] {escape(inert(str(output)))} is a folder, not a file")
        raise typer.Exit(1)
    mech = load_model(model, trust)
    values = _run(lambda: _parse_q(q, mech, si=False))
    config = values * _factors(mech.model.coordinates, mech.model.units, si=False)
    _run(lambda: mech.solve(config))  # a configuration that cannot be assembled: one line
    out.print(f"picture: {escape(inert(str(_run(lambda: picture(mech, [config], output)))))}")


@app.command()
def view(
    model: ModelArg,
    trust: TrustOption = False,
    q: Annotated[
        str, typer.Option("--q", help="Start at these coordinates (model units, as for fk).")
    ] = "",
    host: Annotated[str, typer.Option(help="Address to serve on.")] = "127.0.0.1",
    port: Annotated[int, typer.Option(help="Port to serve on.")] = 8080,
    no_browser: Annotated[
        bool, typer.Option("--no-browser", help="Do not open a browser tab.")
    ] = False,
    path: Annotated[
        Path | None,
        typer.Option("--path", help="Animate the configurations of this CSV (model units)."),
    ] = None,
    record: Annotated[
        Path, typer.Option("--record", help="Where the record button appends poses.")
    ] = Path("poses.csv"),
) -> None:
    """Show the mechanism in the browser: a slider per coordinate, loops solved live."""
    import webbrowser

    from cad2sim.ground.errors import ModelError
    from cad2sim.io.path_csv import read_path
    from cad2sim.mechanism import Mechanism
    from cad2sim.validation import load_model as read_model
    from cad2sim.view import ProblemView, Viewer

    try:
        mech = Mechanism(read_model(model, trust))
    except ModelError as error:  # show the problems where they are
        for problem in error.problems:
            err.print(f"[bold red]problem:[/] {escape(inert(str(problem)))}")
        failure = error
        viewer: Viewer | ProblemView = _run(lambda: ProblemView(model, failure, host, port))
        viewer.watch(model, trust)  # fixed in CAD or the spec: the live viewer takes over
    else:
        values = _run(lambda: _parse_q(q, mech, si=False))
        config = values * _factors(mech.model.coordinates, mech.model.units, si=False)
        viewer = _run(lambda: Viewer(mech, host=host, port=port, q=config))
        viewer.watch(model, trust)  # the CAD exported again: the viewer follows
        if path is not None:
            configurations = _run(lambda: read_path(path, mech.model).q)
            viewer.play(configurations, record)
        else:
            viewer.play(np.zeros((1, mech.dof)), record)
    out.print(f"viewer: {viewer.url} (Ctrl-C to stop)")
    if not no_browser:
        webbrowser.open(viewer.url)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        viewer.close()


@app.command()
def codegen(
    model: ModelArg,
    trust: TrustOption = False,
    output: OutputFolder = Path("kinematics"),
    frames: Annotated[
        str, typer.Option(metavar="F,...", help="Frames to generate (default all).")
    ] = "",
    lang: Annotated[
        str, typer.Option("--lang", metavar="c|cpp", help="C99 (.h + .c) or header-only C++17.")
    ] = "c",
    force: ForceOption = False,
) -> None:
    """Write the model's kinematics, Jacobians and dynamics as dependency-free C or C++."""
    from cad2sim.codegen import write_c

    mech = load_model(model, trust)
    wanted = [f.strip() for f in frames.split(",") if f.strip()] or None
    with err.status(f"generating the kinematics of {mech.name}"):
        written = _run(lambda: write_c(mech, output, wanted, lang, force))
    for path in written:
        out.print(f"{path.suffix[1:]}: {escape(inert(str(path)))}")
