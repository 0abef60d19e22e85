"""The ``cad2sim`` command's shared parts: the app, consoles, error handling, unit helpers.

Exit codes: 0 success, 2 the model is invalid (every problem printed), 1 any other failure
(one line, never a traceback).
"""

from __future__ import annotations

import json
import re
import signal
import sys
import warnings
from collections.abc import Callable
from enum import Enum
from pathlib import Path
from typing import Annotated, TypeVar

import numpy as np
import typer
from rich import box
from rich.console import Console
from rich.markup import escape
from rich.table import Table

from cad2sim.display import value_text, zero_of
from cad2sim.ground.errors import Cad2SimError, Cad2SimWarning, InputError, ModelError
from cad2sim.ground.staging import terminate
from cad2sim.ground.text import inert
from cad2sim.ground.units import SI, Units
from cad2sim.mechanism import Mechanism, load
from cad2sim.model.model import Variable
from cad2sim.version import __version__

app = typer.Typer(
    help="From CAD frames (two-frame convention) to validated kinematics, dynamics and "
    "simulator models.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain click help: flags read as flags (rich's panels show "<bool>")
)
# Piped output is not cut at 80 columns: tables take the width they need.


out = Console(highlight=False, soft_wrap=True, width=None if sys.stdout.isatty() else 200)


err = Console(
    stderr=True, highlight=False, soft_wrap=True, width=None if sys.stderr.isatty() else 200
)


ModelArg = Annotated[
    Path,
    typer.Argument(metavar="MODEL", help="Model folder (mechanism.yaml or .py, frames.csv)."),
]


T = TypeVar("T")


class UnitsChoice(str, Enum):
    model = "model"
    si = "si"


_said: set[str] = set()  # warnings printed by this command


def table(title: str) -> Table:
    """A table as every command prints them: a rule under the header, no padding at the edges."""
    return Table(
        box=box.SIMPLE_HEAD,
        title=title,
        title_justify="left",
        show_edge=False,
        pad_edge=False,
    )


def _run(action: Callable[[], T]) -> T:
    """Run an action, turning cad2sim's errors into plain messages and exit codes."""
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", Cad2SimWarning)  # recorded and said, never raised
            result = action()
        for message in dict.fromkeys(str(w.message) for w in caught):
            if message not in _said:  # once per command, however many calls it makes
                _said.add(message)
                err.print("[yellow]warning:[/] ", end="")
                err.print(inert(message), markup=False)
        return result
    except ModelError as error:
        count = len(error.problems)
        err.print(f"[bold red]error:[/] the model has {count} problem{'s' * (count != 1)}:")
        for problem in error.problems:
            err.print(f"  - {inert(str(problem))}", markup=False)
        raise typer.Exit(2) from None
    except (Cad2SimError, OSError) as error:
        err.print("[bold red]error:[/] ", end="")
        err.print(inert(str(error)), markup=False)
        raise typer.Exit(1) from None
    except Exception as error:
        err.print("[bold red]internal error:[/] ", end="")
        err.print(
            inert(f"{type(error).__name__}: {error} (please report this with the model)"),
            markup=False,
        )
        raise typer.Exit(1) from None


ForceOption = Annotated[
    bool, typer.Option("--force", help="Replace files in the folder cad2sim did not write.")
]
TrustOption = Annotated[
    bool,
    typer.Option(
        "--trust",
        help="Run solver code that came with the model folder (module:Class beside a YAML "
        "spec). Only for models you trust.",
    ),
]


def load_model(folder: Path, trust: bool = False) -> Mechanism:
    """Load a model folder for a command, with a status line while it reads (a CAD model's
    first load tessellates its shapes: seconds)."""
    with err.status(f"reading {escape(inert(str(folder)))}"):
        return _run(lambda: load(folder, trust))


def _version(value: bool) -> None:
    if value:
        out.print(f"cad2sim {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    """cad2sim: check a CAD model's frames and compute its forward kinematics."""
    _said.clear()
    # SIGTERM leaves nothing behind: staging folders are removed, an install in progress
    # finishes or is put back first (cad2sim.ground.staging)
    signal.signal(signal.SIGTERM, terminate)


def _factors(variables: tuple[Variable, ...], u: Units, si: bool) -> np.ndarray:
    """SI factor of each variable's value as typed: 1 in SI, else the model's unit."""
    return np.array([1.0 if si else u.factor(v.quantity) for v in variables])


def _parse_q(text: str, mech: Mechanism, si: bool) -> np.ndarray:
    items = [t for t in re.split(r"[\s,]+", text.strip()) if t]
    if not items:
        return np.zeros(mech.dof)
    try:
        values = np.array([float(t) for t in items])
    except ValueError:
        raise InputError(f"--q must be numbers, found {text!r}") from None
    if len(values) != mech.dof or not np.isfinite(values).all():
        raise InputError(
            f"--q needs {mech.dof} finite values for {_q_names(mech, si)}; "
            f"found {len(values)}: {text!r}"
        )
    return values


def _unit(quantity: str, u: Units, si: bool) -> str:
    return (SI.symbol(quantity)) if si else u.symbol(quantity)


def _q_names(mech: Mechanism, si: bool) -> str:
    return ", ".join(
        f"{v.name} [{_unit(v.quantity, mech.model.units, si)}]" for v in mech.model.coordinates
    )


def _q_text(values: np.ndarray, mech: Mechanism, si: bool) -> str:
    u = mech.model.units
    zero = {
        v.name: zero_of(mech.model, v.quantity) * (u.factor(v.quantity) if si else 1.0)
        for v in mech.model.coordinates
    }
    return ", ".join(
        f"{value_text(value, zero[v.name])} {_unit(v.quantity, u, si)}"
        for value, v in zip(values, mech.model.coordinates, strict=True)
    )


def _json_text(document: dict) -> str:
    """Indented JSON with each matrix row on one line."""
    text = json.dumps(document, indent=2)
    return re.sub(
        r"\[\s+([^\[\]{}]*?)\s+\]",
        lambda m: "[" + ", ".join(x.strip() for x in m[1].split(",")) + "]",
        text,
    )


def _clean(value: float) -> float:
    """Round-off dust (|v| < 1e-12) and -0.0 printed as 0."""
    return 0.0 if abs(value) < 1e-12 else float(value)
