"""What the Mechanism asks a fast backend (the compiled kernel, :mod:`cad2sim.codegen`): kinematics
and, where it has them, dynamics.

A backend answers for configurations it can compute and returns None where it cannot (an
unknown frame, an input of the wrong shape): the Mechanism then asks the numpy
:class:`~cad2sim.kinematics.model_kinematics.Kinematics`, which is the reference and explains
errors.  Every answer carries status bits: :data:`OUTSIDE` (a coordinate is beyond its limits:
the Mechanism warns) and :data:`FAILED` (a loop cannot be assembled: its values are NaN, and
numpy says why where the caller asked to raise).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any, NamedTuple, Protocol

from numpy.typing import NDArray

from cad2sim.ground.transforms import Array

OUTSIDE, FAILED = 1, 2

Q = Array | Iterable[float]


class Answer(NamedTuple):
    """A backend's answer: its status bits, the value (shaped for one configuration where
    ``single``, else for the batch)."""

    status: int
    value: Array
    single: bool = False


class Poses(NamedTuple):
    """A backend's poses: status bits, the frames' names, their poses — (len, 4, 4) for one
    configuration (``single``), (N, len, 4, 4) for a batch."""

    status: int
    frames: tuple[str, ...]
    poses: Array
    single: bool


class Backend(Protocol):
    """A model's kinematics, answered fast or not at all."""

    solves: bool  # whether solve() gives the joint variables as the model's own solvers do

    def fk(self, q: Q, frames: list[str] | None, out: Array | None = None) -> Poses | None:
        """The poses of ``frames`` (all when None); ``out`` (N, len, 4, 4) is written instead
        of a new array."""
        ...

    def pose(self, q: Q, frame: str) -> Answer | None:
        """The (4, 4) pose of one frame for one configuration: the lean call."""
        ...

    def jacobian(self, q: Q, frame: str) -> Answer | None:
        """The Jacobians (6, dof) or (N, 6, dof)."""
        ...

    def solve(self, q: Q) -> Answer | None:
        """The full configuration vectors."""
        ...

    def inverse_dynamics(self, q: Q, qd: Q, qdd: Q, g: Array) -> Answer | None:
        """The coordinates' forces (dof,) or (N, dof); ``g`` gravity (3,) m/s²."""
        ...

    def mass_matrix(self, q: Q) -> Answer | None:
        """The mass matrices (dof, dof) or (N, dof, dof)."""
        ...

    def reach_samples(
        self, T: Array, J: Array, voxel: float, rank: int, lookup: NDArray[Any]
    ) -> tuple[NDArray[Any], NDArray[Any], Array, Array]:
        """Per workspace sample (:mod:`cad2sim.reach.maps`): voxel ids, direction bins,
        manipulability and inverse condition, from the frame's poses and Jacobians."""
        ...
