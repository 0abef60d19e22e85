"""``cad2sim torques``: the actuators' forces and speeds along a path, against their limits."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.markup import escape
from rich.progress import Progress

from cad2sim.cli.app import ForceOption, ModelArg, TrustOption, _run, app, err, load_model, out
from cad2sim.cli.app import table as new_table
from cad2sim.ground.errors import InputError
from cad2sim.ground.text import inert, shown
from cad2sim.io.path_csv import read_path
from cad2sim.kinematics.dynamics import Payload
from cad2sim.loads import CHUNK, FORCE_UNIT, Loads, actuator_loads, conditions, write_loads
from cad2sim.mechanism import Mechanism

PathOption = Annotated[
    Path,
    typer.Option(
        "--path",
        help="CSV of configurations (model units; header: coordinates, optional t [s], "
        "name_dot, name_ddot).",
    ),
]
RateOption = Annotated[
    float | None, typer.Option("--rate", metavar="HZ", help="Sample rate of a path without t.")
]
PayloadOption = Annotated[
    str, typer.Option("--payload", metavar="KG@FRAME", help="A point mass at a frame.")
]
GravityOption = Annotated[
    str, typer.Option("--gravity", metavar="GX,GY,GZ", help="m/s^2 in model axes.")
]


@app.command()
def torques(
    model: ModelArg,
    path: PathOption,
    rate: RateOption = None,
    payload: PayloadOption = "",
    gravity: GravityOption = "0,0,-9.81",
    trust: TrustOption = False,
    output: Annotated[Path, typer.Option("-o", "--output", help="Folder to write into.")] = Path(
        "loads"
    ),
    force: ForceOption = False,
) -> None:
    """Actuator forces along a path (loops: the actuated inputs'): table, CSV and plot."""
    mech = load_model(model, trust)
    loads = path_loads(mech, path, rate, payload, gravity)
    out.print(_table(loads))
    out.print(conditions(loads))
    out.print(loads.derived)
    problems = loads.over_limits()
    for problem in problems:
        out.print(f"[bold red]exceeds:[/] {escape(inert(problem))}")
    if not problems:
        out.print("every actuator stays within its effort, velocity and position limits")
    for file in _run(lambda: write_loads(loads, output, force)):
        out.print(f"{file.suffix[1:]}: {escape(inert(str(file)))}")


def path_loads(
    mech: Mechanism, path: Path, rate: float | None, payload: str, gravity: str
) -> Loads:
    """The loads along the path file as the options give it, with a progress bar for long
    paths; errors as every command says them."""
    motion = _run(lambda: read_path(path, mech.model))
    load = _run(lambda: _payload(payload))
    g = _run(lambda: _gravity(gravity))
    with Progress(console=err, transient=True) as progress:
        task = progress.add_task("inverse dynamics", total=len(motion.q))
        return _run(
            lambda: actuator_loads(
                mech,
                motion,
                rate,
                load,
                g,
                (lambda done, _: progress.update(task, completed=done))
                if len(motion.q) > CHUNK
                else None,
            )
        )


def _table(loads: Loads) -> object:
    units = loads.mechanism.model.units
    span = loads.time[-1] - loads.time[0]
    title = (
        f"actuator loads of {loads.mechanism.name} over {span:.3g} s ({len(loads.time)} samples)"
    )
    table = new_table(escape(inert(title)))
    for column in (
        "coordinate",
        "peak",
        "at t [s]",
        "RMS",
        "effort",
        "use",
        "peak speed",
        "limit",
        "use",
    ):
        table.add_column(column, justify="left" if column == "coordinate" else "right")
    for k, name in enumerate(loads.coordinates):
        quantity = loads.quantities[k]
        force = FORCE_UNIT[quantity]
        speed_unit = f"{units.symbol(quantity)}/s"
        factor = units.factor(quantity)
        effort, limit = loads.effort[k], loads.speed_limit[k]
        table.add_row(
            name,
            f"{loads.peak[k]:.4g} {force}",
            f"{loads.peak_time[k]:.3g}",
            f"{loads.rms[k]:.4g} {force}",
            f"{effort:.4g} {force}" if np.isfinite(effort) else "-",
            _use(loads.peak[k], effort),
            f"{loads.peak_speed[k] / factor:.4g} {speed_unit}",
            f"{limit / factor:.4g} {speed_unit}" if np.isfinite(limit) else "-",
            _use(loads.peak_speed[k], limit),
        )
    return table


def _use(value: float, limit: float) -> str:
    """The share of a limit used, red past 100 %."""
    if not np.isfinite(limit) or limit <= 0:
        return "-"
    share = value / limit
    if share > 1:
        return f"[bold red]{share:.0%}[/]"
    return "<1%" if 0 < share < 0.005 else f"{share:.0%}"


def _payload(text: str) -> Payload:
    """``KG@FRAME`` as (kg, frame); empty: none."""
    if not text.strip():
        return None
    mass, at, frame = text.partition("@")
    try:
        kg = float(mass)
    except ValueError:
        kg = float("nan")
    if not at or not frame.strip() or not np.isfinite(kg):
        raise InputError(f"--payload must be KG@FRAME, e.g. 2.5@F_7_tool; found {shown(text)}")
    return kg, frame.strip()


def _gravity(text: str) -> np.ndarray:
    parts = [p for p in text.replace(" ", ",").split(",") if p]
    try:
        g = np.array([float(p) for p in parts])
    except ValueError:
        g = np.array([])
    if g.shape != (3,) or not np.isfinite(g).all():
        raise InputError(f"--gravity must be three numbers GX,GY,GZ in m/s^2; found {shown(text)}")
    return g
