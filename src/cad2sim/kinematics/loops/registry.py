"""Finding a substructure's solver: built-ins, entry points, ``module:Class`` plugins, classes.

The protocol a solver follows is in :mod:`cad2sim.kinematics.loops.protocol`.  ``module:Class``
names either a module file beside the spec in the model folder — imported from its path under a
name of its own (``cad2sim_plugin_<hash>``), so two model folders with a ``solver.py`` each never
share one — or an installed module.  A module in the model folder is code that came with the
model: loading it runs it, so it is only imported when the model is trusted (``trust=True``,
``--trust``; a ``mechanism.py`` spec is code already and implies it).  Installed packages can also
register solvers under the entry-point group ``cad2sim.loop_solvers``.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from importlib.metadata import entry_points
from pathlib import Path

from cad2sim.kinematics.loops.closed_form import CLOSED_FORMS
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.numeric import AutoSolver
from cad2sim.kinematics.loops.protocol import LoopSetupError, LoopSolver

BUILTIN: dict[str, type] = {"auto": AutoSolver} | {
    cls.name: cls for cls in sorted(CLOSED_FORMS, key=lambda cls: cls.name)
}
ENTRY_POINTS = "cad2sim.loop_solvers"


def solver_class(spec: object, folder: Path | None, trust: bool = True) -> type:
    """The solver class a substructure's ``solver`` field names.

    Raises:
        LoopSetupError: unknown, not importable, refused (untrusted code), or not a solver.
    """
    if isinstance(spec, type):
        cls = spec
    elif isinstance(spec, str) and spec in BUILTIN:
        cls = BUILTIN[spec]
    elif isinstance(spec, str) and ":" in spec:
        cls = _import(spec, folder, trust)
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


def make_solver(cls: type, closure: LoopClosure) -> LoopSolver:
    """An instance of a solver class for a substructure.  The numeric solver is part of the
    kinematics and works on the closure equations themselves; every other solver, built-in
    closed forms included, gets the plugin's read-only view."""
    solver: LoopSolver = cls(closure) if cls is AutoSolver else cls(closure.view)
    return solver


def solver_name(solver: object) -> str:
    return str(getattr(solver, "name", type(solver).__name__))


def _import(spec: str, folder: Path | None, trust: bool) -> type:
    module_name, _, class_name = spec.partition(":")
    local = folder / (module_name.replace(".", "/") + ".py") if folder is not None else None
    try:
        if local is not None and local.is_file():
            if not trust:
                raise LoopSetupError(
                    f"solver {spec!r} is {local.name} in the model folder, and loading it "
                    f"runs its code; if you trust this model, pass --trust (cad2sim.load(..., "
                    f"trust=True)), or install the solver as a package"
                )
            module = _module_from_path(local)
        else:
            module = importlib.import_module(module_name)
    except LoopSetupError:
        raise
    except KeyboardInterrupt:
        raise
    except BaseException as error:  # sys.exit and the like in a plugin: reported, not obeyed
        raise LoopSetupError(
            f"solver {spec!r}: cannot import {module_name}: {type(error).__name__}: {error}"
        ) from None
    cls = getattr(module, class_name, None)
    if not isinstance(cls, type):
        raise LoopSetupError(f"solver {spec!r}: module {module_name} has no class {class_name}")
    return cls


def _module_from_path(path: Path) -> object:
    """Import a model folder's module from its file, under a name unique to that file."""
    resolved = path.resolve()
    name = f"cad2sim_plugin_{hashlib.sha256(str(resolved).encode()).hexdigest()[:16]}"
    spec = importlib.util.spec_from_file_location(name, resolved)
    assert spec is not None and spec.loader is not None  # a .py file always has a loader
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses and pickling look modules up by name
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    return module
