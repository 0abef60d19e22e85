"""Assembling a mechanism: from independent coordinates to the full configuration vector.

Every substructure's solver fills in its passive variables; every answer is checked against the
closure equations, so a plugin that does not close, or an input the mechanism cannot reach, is
caught here and reported with the substructure, the inputs and the residual left.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from cad2sim.ground.errors import AssemblyError
from cad2sim.ground.transforms import Array
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.protocol import LoopSolver
from cad2sim.kinematics.loops.registry import BUILTIN, make_solver, solver_name
from cad2sim.model.model import Model

OnFailure = Literal["raise", "nan"]
ON_FAILURE = get_args(OnFailure)


@dataclass(frozen=True)
class Loop:
    """One substructure as the assembly solves it: its closure equations, its solver, and where
    its inputs and passive variables sit in the full configuration vector."""

    closure: LoopClosure
    solver: LoopSolver
    inputs: NDArray[np.intp]
    passive: NDArray[np.intp]


class Assembly:
    """The solvers of a model's substructures and the index maps between coordinate vectors.

    The model comes from the validation layer, which has resolved and tried every solver, so
    building this cannot fail.
    """

    def __init__(self, model: Model):
        self.model = model
        names = [v.name for v in model.variables]
        self.index = {name: n for n, name in enumerate(names)}
        self.independent = np.array([self.index[v.name] for v in model.coordinates], dtype=int)
        # (follower, leader, ratio, offset) columns, leaders first
        self.couplings = [
            (self.index[c.follower], self.index[c.leader], c.ratio, c.offset)
            for c in model.couplings
        ]
        self.loops: list[Loop] = []
        for sub in model.substructures:
            assert sub.solver_class is not None, "models come from the validation layer"
            closure = LoopClosure(model, sub)
            self.loops.append(
                Loop(
                    closure,
                    make_solver(sub.solver_class, closure),
                    np.array([self.index[v] for v in sub.inputs], dtype=int),
                    np.array([self.index[v] for v in sub.passive], dtype=int),
                )
            )

    def solve(self, q: Array, on_failure: OnFailure = "raise") -> Array:
        """Full configuration vectors (N, variables) for independent coordinates q (N, dof)."""
        if on_failure not in ON_FAILURE:
            raise ValueError(f"on_failure must be one of {ON_FAILURE}, found {on_failure!r}")
        full = np.zeros((q.shape[0], len(self.index)))
        full[:, self.independent] = q
        for follower, leader, ratio, offset in self.couplings:
            full[:, follower] = ratio * full[:, leader] + offset
        for loop in self.loops:
            closure, solver, inputs, passive = loop.closure, loop.solver, loop.inputs, loop.passive
            u = full[:, inputs]
            x = np.asarray(solver.solve(u), dtype=np.float64)
            if x.shape != (len(u), len(passive)):
                raise AssemblyError(
                    f"solver {solver_name(solver)} of substructure "
                    f"{closure.name} returned shape {x.shape}; expected "
                    f"{(len(u), len(passive))} for {', '.join(closure.passive)}"
                )
            failed, residual = self._check(closure, u, x)
            if failed.any():
                if on_failure == "raise":
                    raise AssemblyError(self._message(closure, solver, u, x, failed, residual))
                x[failed] = np.nan
            full[:, passive] = x
        return full

    def _check(self, closure: LoopClosure, u: Array, x: Array) -> tuple[NDArray[np.bool_], Array]:
        """Rows that do not close within the CAD tolerances, and each row's worst residual
        (m, rad) per cut joint: (N, cuts, 2)."""
        gaps = closure.gaps(u, x)
        return ~closure.closes(gaps), gaps

    def _message(
        self,
        closure: LoopClosure,
        solver: object,
        u: Array,
        x: Array,
        failed: NDArray[np.bool_],
        residual: Array,
    ) -> str:
        units = self.model.units
        rows = np.flatnonzero(failed)
        shown = []
        for row in rows[:3]:
            values = ", ".join(
                self._value_text(name, value)
                for name, value in zip(closure.inputs, u[row], strict=True)
            )
            if np.isfinite(x[row]).all():
                worst = int(
                    np.nanargmax(
                        residual[row, :, 0] / closure.tolerances.position
                        + residual[row, :, 1] / closure.tolerances.angle
                    )
                )
                cut = closure.cut_joints[worst]
                gap = residual[row, worst, 0] / units.to_m
                angle = residual[row, worst, 1] / units.to_rad
                left = (
                    f"cut joint {cut[0]}-{cut[1]} left open by {gap:.3g} {units.length} and "
                    f"{angle:.3g} {units.angle}"
                )
            else:
                left = "no solution found"
            shown.append(f"at {values}: {left}")
        more = f" (and {len(rows) - 3} more configurations)" if len(rows) > 3 else ""
        name = solver_name(solver)
        if type(solver) not in BUILTIN.values() and np.isfinite(x[rows]).all():
            return (
                f"substructure {closure.name}: plugin solver {name} returned passive "
                f"variables that do not close the loop {'; '.join(shown)}{more}"
            )
        return (
            f"substructure {closure.name} cannot be assembled ({name} solver) "
            f"{'; '.join(shown)}{more}"
        )

    def _value_text(self, name: str, value: float) -> str:
        variable = self.model.variables[self.index[name]]
        units = self.model.units
        return (
            f"{name} = {value / units.factor(variable.quantity):.6g} "
            f"{units.symbol(variable.quantity)}"
        )
