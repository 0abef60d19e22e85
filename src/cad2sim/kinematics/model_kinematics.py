"""A model's kinematics on numpy: the reference every backend is tested against, and the fallback.

:class:`Kinematics` bundles what the traversals of one validated Model need (the tree kernel,
the loops' assembly) with the names and limits of its coordinates.  The Mechanism answers
through it or through a compiled backend (:mod:`cad2sim.kinematics.backend`), and the C
generator (:mod:`cad2sim.codegen`) is a function of it, so nothing below the Mechanism needs
the Mechanism.
"""

from __future__ import annotations

from functools import cached_property

import numpy as np

from cad2sim.ground.transforms import Array
from cad2sim.kinematics.assembly import Assembly, OnFailure
from cad2sim.kinematics.jacobian import frame_jacobian
from cad2sim.kinematics.loops.closure import LoopClosure
from cad2sim.kinematics.loops.protocol import LoopSolver
from cad2sim.kinematics.tree import TreeKinematics
from cad2sim.model.model import Model


class Kinematics:
    """The numpy kinematics of ``model``: batches (N, dof) in, SI."""

    def __init__(self, model: Model):
        self.model = model
        self.tree = TreeKinematics(model)
        self.assembly = Assembly(model)

    @cached_property
    def coordinates(self) -> list[str]:
        """Independent coordinates, lexicographic by (i, j, k): the columns of ``q``."""
        return [v.name for v in self.model.coordinates]

    @cached_property
    def variables(self) -> list[str]:
        """Every joint variable, lexicographic: the columns of :meth:`solve`'s result."""
        return [v.name for v in self.model.variables]

    @property
    def dof(self) -> int:
        return len(self.coordinates)

    @cached_property
    def frames(self) -> list[str]:
        """Every frame name, in the order of the CAD export."""
        return [f.name for f in self.model.frames]

    @cached_property
    def limits(self) -> Array:
        """(dof, 2) lower/upper limit of each coordinate, SI; ±inf where the spec gives none."""
        limit = {v.name: j.limits[v.k] for j in self.model.joints for v in j.variables}
        out = np.array([limit[name] or (-np.inf, np.inf) for name in self.coordinates], float)
        out = out.reshape(-1, 2)
        out.setflags(write=False)
        return out

    def solve(self, Q: Array, on_failure: OnFailure = "raise") -> Array:
        """Full configuration vectors (N, variables) for coordinates ``Q`` (N, dof)."""
        return self.assembly.solve(Q, on_failure)

    def fk(self, Q: Array, frames: list[str] | None, on_failure: OnFailure) -> dict[str, Array]:
        """Frame name -> (N, 4, 4) poses; NaN where a configuration cannot be assembled."""
        full = self.assembly.solve(Q, on_failure)
        poses = self.tree.fk(full, frames)
        failed = np.isnan(full).any(axis=1)
        if failed.any():
            for T in poses.values():
                T[failed] = np.nan
        return poses

    def jacobian(self, Q: Array, frame: str) -> Array:
        """(N, 6, dof) geometric Jacobians of ``frame``, loops included."""
        return frame_jacobian(self.tree, self.assembly, self.assembly.solve(Q), frame)

    def loop(self, name: str) -> LoopClosure:
        """The closure equations and zero-configuration geometry of substructure ``name``."""
        for loop in self.assembly.loops:
            if loop.closure.name == name:
                return loop.closure
        raise KeyError(f"no substructure {name!r}")

    def loop_solver(self, name: str) -> LoopSolver:
        """The solver of substructure ``name`` (the generated C reads the auto solver's table)."""
        for loop in self.assembly.loops:
            if loop.closure.name == name:
                return loop.solver
        raise KeyError(f"no substructure {name!r}")
