"""What a loop solver plugin is given and what it must do (the paper's plugin mechanism).

A solver is a class made once per substructure from a :class:`LoopView` — the substructure as
the CAD shows it at the zero configuration, read-only — whose ``solve`` gives the passive
variables for any inputs::

    import numpy as np
    from cad2sim.kinematics.loops.protocol import LoopView

    class Rigid:
        name = "rigid"                      # optional: shown in messages
        def __init__(self, loop: LoopView):
            self.count = len(loop.passive)
        def solve(self, inputs: np.ndarray) -> np.ndarray:
            # inputs (N, len(loop.inputs)), SI, in the order of loop.inputs; return the passive
            # variables (N, len(loop.passive)) in the order of loop.passive, NaN rows where the
            # mechanism cannot be assembled
            return np.zeros((len(inputs), self.count))

cad2sim checks every answer against the closure equations (``loop.gaps``), so a solver that
does not close its loop is reported, never trusted.  A solver raises :class:`LoopSetupError` in
``__init__`` when the substructure is not one it can solve; that becomes a model problem.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

from cad2sim.ground.transforms import Array
from cad2sim.model.model import Joint, Tolerances
from cad2sim.model.naming import JointKey


@dataclass(frozen=True)
class LoopView:
    """A substructure for its solver: geometry at the zero configuration (world, m) and its
    closure equations.

    Attributes:
        name: The substructure's name.
        root: The loops' common tree ancestor (the link the loop stands on).
        joints: Its joints (SI), cut joints included.
        cut_joints: Keys of its cut joints.
        inputs, passive, idle: Names of its input, passive and idle (held at zero) variables.
        frames: Pose at the zero configuration of every frame of its joints.
        tolerances: The model's placement tolerances, which also decide when a loop closes.
        gaps: ``gaps(inputs, passive)`` -> (N, cut joints, 2): each cut joint's origin gap (m)
            and angle (rad) left open at those values.
    """

    name: str
    root: int
    joints: tuple[Joint, ...]
    cut_joints: tuple[JointKey, ...]
    inputs: tuple[str, ...]
    passive: tuple[str, ...]
    idle: tuple[str, ...]
    frames: Mapping[str, Array]
    tolerances: Tolerances
    gaps: Callable[[Array, Array], Array]


class LoopSetupError(ValueError):
    """A substructure whose loops or solver cannot work; reported as a model problem."""


class LoopSolver(Protocol):
    """A substructure's solver: passive variables (N, passive) for inputs (N, inputs), SI."""

    def solve(self, inputs: Array) -> Array: ...
