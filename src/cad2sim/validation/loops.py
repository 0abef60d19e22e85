"""The loops' last checks, which need the model's geometry: their mobility and zero-pose
singularity (made when their closure equations are set up) and their solvers (resolved to
classes and made once, so that a solver refusing its substructure is a model problem now, not an
error when a Mechanism is built later)."""

from __future__ import annotations

import dataclasses

from cad2sim.ground.errors import Problem
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.protocol import LoopSetupError
from cad2sim.kinematics.loops.registry import make_solver, solver_class
from cad2sim.model.model import Model


def resolve_loops(model: Model, label: str, trust: bool) -> tuple[Model, list[Problem]]:
    """The model with every substructure's solver class resolved, and the problems found.

    ``trust``: whether code that came with the model folder (a ``module:Class`` solver file
    beside a YAML spec) may be imported.
    """
    problems = []
    resolved = []
    for sub in model.substructures:
        try:
            cls = solver_class(sub.solver, model.folder, trust)
            make_solver(cls, LoopClosure(model, sub))
        except LoopSetupError as error:
            problems.append(Problem(label, f"substructure {sub.name}", str(error)))
            continue
        resolved.append(dataclasses.replace(sub, solver_class=cls))
    return dataclasses.replace(model, substructures=tuple(resolved)), problems
