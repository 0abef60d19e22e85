"""``cad2sim workspace``: where a frame gets, how well, and where the loops lock up."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.markup import escape
from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

from cad2sim.cli.app import ForceOption, ModelArg, TrustOption, _run, app, err, load_model, out
from cad2sim.ground.text import inert


@app.command()
def workspace(
    model: ModelArg,
    frame: Annotated[str, typer.Option("--frame", help="The frame whose origin is mapped.")],
    samples: Annotated[
        float, typer.Option("--samples", help="Configurations to sample (1e7 is fine).")
    ] = 1e6,
    voxel: Annotated[
        float, typer.Option("--voxel", help="Voxel edge in the model's length unit.")
    ] = 10.0,
    orientations: Annotated[
        int, typer.Option("--orientations", help="Bins of the frame's approach direction.")
    ] = 200,
    seed: Annotated[int, typer.Option("--seed", help="Seed of the samples.")] = 0,
    threshold: Annotated[
        float,
        typer.Option(
            "--threshold", help="Relative singular value below which a sample counts as singular."
        ),
    ] = 1e-3,
    scheduler: Annotated[
        str | None,
        typer.Option("--scheduler", metavar="ADDRESS", help="A Dask scheduler, tcp://host:8786."),
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option("--workers", help="Run on a local Dask cluster of this many processes."),
    ] = None,
    tls: Annotated[
        list[Path] | None,
        typer.Option(
            "--tls",
            metavar="CA CERT KEY",
            help="For a tls:// scheduler: its CA file, then this client's certificate and key "
            "(give --tls three times). Connecting to a scheduler means trusting it.",
        ),
    ] = None,
    trust: TrustOption = False,
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder to write into.")] = Path(
        "workspace"
    ),
    force: ForceOption = False,
) -> None:
    """Map the reachable workspace, dexterity and (loops) singularities of a frame."""
    from cad2sim.reach import workspace as run
    from cad2sim.reach.output import write_workspace

    if tls is not None and len(tls) != 3:
        err.print(f"[bold red]error:[/] --tls takes the CA, certificate and key: found {len(tls)}")
        raise typer.Exit(1)
    mech = load_model(model, trust)
    units = mech.model.units
    count = int(samples) if math.isfinite(samples) and samples == int(samples) else samples
    start = time.perf_counter()
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:,.0f}/{task.total:,.0f} samples, {task.fields[rate]}"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=err, transient=True) as progress:
        task = progress.add_task(
            "sampling", total=max(count, 1) if isinstance(count, int) else 1, rate=""
        )

        def advance(done: int, total: int) -> None:
            rate = done / max(time.perf_counter() - start, 1e-9)
            progress.update(task, completed=done, rate=f"{rate:,.0f}/s")

        result = _run(
            lambda: run(
                mech,
                frame,
                count,  # type: ignore[arg-type]
                voxel * units.to_m,
                orientations,
                seed,
                threshold=threshold,
                scheduler=scheduler,
                workers=workers,
                tls=None if tls is None else (tls[0], tls[1], tls[2]),
                trust=trust,
                progress=advance,
            )
        )
    seconds = time.perf_counter() - start
    L = units.length
    out.print(
        f"{mech.name}: {result.settings.samples:,} samples of {frame} in {seconds:.1f} s "
        f"({result.settings.samples / seconds:,.0f}/s)"
    )
    out.print(
        f"reached {result.reached:,} voxels of {voxel:g} {L} ({result.volume / units.to_m**3:.4g} "
        f"{L}^3); best reachability index {np.nanmax(result.reachability, initial=0):.2f}"
    )
    if mech.model.substructures:
        out.print(
            f"loops: {result.unassembled:,} samples cannot be assembled; "
            f"{int(result.constraint_singular.sum()):,} near a constraint singularity, "
            f"{int(result.io_singular.sum()):,} near an input-output singularity"
        )
    files = _run(lambda: write_workspace(result, units, output, mech.model.folder, force))
    for file in files:
        out.print(f"{file.suffix[1:]}: {escape(inert(str(file)))}")
