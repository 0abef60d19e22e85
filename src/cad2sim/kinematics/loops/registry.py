"""Finding a substructure's solver: built-ins, ``module:Class`` plugins, entry points, classes.

A solver is a class with this protocol (the paper's plugin mechanism)::

    class MySolver:
        name = "my_solver"                        # optional, used in messages
        def __init__(self, loop: LoopClosure): ...   # the substructure at the zero configuration
        def solve(self, inputs: ndarray) -> ndarray: ...
            # inputs (N, k) in SI, ordered as loop.inputs; returns the passive variables (N, m)
            # ordered as loop.passive, NaN rows where the mechanism cannot be assembled

cad2sim checks every answer against the closure equations.  ``module:Class`` is imported by
name with the model folder searched first, so a model can ship its solver beside its spec.
Installed packages can also register solvers under the entry-point group ``cad2sim.loop_solvers``.
"""

from __future__ import annotations

import importlib
import sys
from importlib.metadata import entry_points
from pathlib import Path

from cad2sim.kinematics.loops.closed_form import FourBar, Parallelogram, SliderCrank
from cad2sim.kinematics.loops.closure import LoopSetupError
from cad2sim.kinematics.loops.numeric import AutoSolver

BUILTIN: dict[str, type] = {
    "auto": AutoSolver,
    "fourbar": FourBar,
    "parallelogram": Parallelogram,
    "slider_crank": SliderCrank,
}
ENTRY_POINTS = "cad2sim.loop_solvers"


def solver_class(spec: object, folder: Path | None) -> type:
    """The solver class a substructure's ``solver`` field names."""
    if isinstance(spec, type):
        cls = spec
    elif isinstance(spec, str) and spec in BUILTIN:
        cls = BUILTIN[spec]
    elif isinstance(spec, str) and ":" in spec:
        cls = _import(spec, folder)
    else:
        installed = {ep.name: ep for ep in entry_points(group=ENTRY_POINTS)}
        if spec not in installed:
            known = ", ".join([*BUILTIN, *installed])
            raise LoopSetupError(
                f"unknown solver {spec!r}; available: {known}, or 'package.module:Class'"
            )
        cls = installed[str(spec)].load()
    if not callable(getattr(cls, "solve", None)):
        raise LoopSetupError(
            f"solver {getattr(cls, '__name__', cls)!r} has no solve(inputs) method"
        )
    return cls


def solver_name(solver: object) -> str:
    return str(getattr(solver, "name", type(solver).__name__))


def _import(spec: str, folder: Path | None) -> type:
    module_name, _, class_name = spec.partition(":")
    added = folder is not None and str(folder) not in sys.path
    if added:
        sys.path.insert(0, str(folder))
    try:
        module = importlib.import_module(module_name)
    except Exception as error:
        raise LoopSetupError(
            f"solver {spec!r}: cannot import {module_name}: {type(error).__name__}: {error}"
        ) from None
    finally:
        if added:
            sys.path.remove(str(folder))
    cls = getattr(module, class_name, None)
    if not isinstance(cls, type):
        raise LoopSetupError(f"solver {spec!r}: module {module_name} has no class {class_name}")
    return cls
