"""Joint types as one table: each type's variables and its motion J(q) as elementary motions.

J(q) moves ``F_i_j_j`` relative to its zero pose along and about its own axes (method.md).  Every
type is a product of elementary rotations/translations about coordinate axes, so one table drives
both the matrix J(q) and the fast right-multiplication ``B @ J(q)`` used by the traversal.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from cad2sim.ground.transforms import Array, identity

X, Y, Z = 0, 1, 2

JointTypeName = Literal[
    "fixed", "revolute", "prismatic", "screw", "cylindrical", "spherical", "planar"
]
MotionKind = Literal["rot", "trans"]
Quantity = Literal["angle", "length"]  # of a joint variable: rad or m


@dataclass(frozen=True)
class Motion:
    """An elementary motion: rotate about (``"rot"``) or translate along (``"trans"``) ``axis`` by
    ``scale * q[variable]``."""

    kind: MotionKind
    axis: int
    variable: int
    scale: float = 1.0


@dataclass(frozen=True)
class JointType:
    """A joint type: the quantity of each variable and its motion given the type's parameters.

    ``parameters`` names the required parameters (all lengths, SI) that ``motions`` takes.
    ``input_rank`` orders the types whose variables a draft proposes as a loop's inputs (pins
    first: a crank turns fully; then slides, then cylinders...); None: never proposed (a ball's
    angles, a fixed joint).
    """

    name: JointTypeName
    quantities: tuple[Quantity, ...]
    motions: Callable[[Mapping[str, float]], tuple[Motion, ...]]
    parameters: tuple[str, ...] = ()
    input_rank: int | None = None

    @property
    def dof(self) -> int:
        return len(self.quantities)


def _fixed(_: Mapping[str, float]) -> tuple[Motion, ...]:
    return ()


def _revolute(_: Mapping[str, float]) -> tuple[Motion, ...]:
    return (Motion("rot", Z, 0),)


def _prismatic(_: Mapping[str, float]) -> tuple[Motion, ...]:
    return (Motion("trans", Z, 0),)


def _screw(p: Mapping[str, float]) -> tuple[Motion, ...]:
    return (Motion("rot", Z, 0), Motion("trans", Z, 0, p["lead"] / (2 * math.pi)))


def _cylindrical(_: Mapping[str, float]) -> tuple[Motion, ...]:
    return (Motion("rot", Z, 0), Motion("trans", Z, 1))


def _spherical(_: Mapping[str, float]) -> tuple[Motion, ...]:
    return (Motion("rot", Z, 0), Motion("rot", Y, 1), Motion("rot", X, 2))


def _planar(_: Mapping[str, float]) -> tuple[Motion, ...]:
    return (Motion("trans", X, 0), Motion("trans", Y, 1), Motion("rot", Z, 2))


JOINT_TYPES: dict[JointTypeName, JointType] = {
    t.name: t
    for t in (
        JointType("fixed", (), _fixed),
        JointType("revolute", ("angle",), _revolute, input_rank=0),
        JointType("prismatic", ("length",), _prismatic, input_rank=1),
        JointType("screw", ("angle",), _screw, ("lead",), input_rank=3),
        JointType("cylindrical", ("angle", "length"), _cylindrical, input_rank=2),
        JointType("spherical", ("angle", "angle", "angle"), _spherical),
        JointType("planar", ("length", "length", "angle"), _planar, input_rank=4),
    )
}
assert set(JOINT_TYPES) == set(get_args(JointTypeName))  # one list of names

# Plane (a, b) of a rotation about each axis: column a turns towards column b.
ROTATION_PLANE = {X: (1, 2), Y: (2, 0), Z: (0, 1)}


def zero_twists(name: str, frame: Array, parameters: Mapping[str, float] | None = None) -> Array:
    """The twists (6, dof) a joint of type ``name`` allows at its zero pose, its frame ``frame``
    (z along its axis): per variable (ω, v) in ``frame``'s parent axes, v the velocity of the
    point at the origin — derived from the type's motions, so a new type brings its own."""
    kind = JOINT_TYPES[name]  # type: ignore[index]
    out = np.zeros((6, kind.dof))
    R, p = frame[:3, :3], frame[:3, 3]
    for m in kind.motions(parameters or dict.fromkeys(kind.parameters, 1.0)):
        axis = R[:, m.axis] * m.scale
        if m.kind == "rot":
            out[:, m.variable] += np.concatenate([axis, np.cross(p, axis)])
        else:
            out[3:, m.variable] += axis
    return out


def apply_motions(P: Array, motions: tuple[Motion, ...], q: Array) -> Array:
    """``P @ J(q)`` in place, for poses laid out configuration-last and joint variables ``q``.

    ``P`` has shape (rows, 4, N): row, column, configuration (rows is 3 when the constant last row
    is left out); ``q`` is (N, dof).  Right-multiplying by an elementary rotation mixes two columns;
    by a translation it adds a multiple of one column to the last.  With the configuration last,
    each column is a contiguous block, so these are a few fast vector operations.
    """
    s_a = np.empty(P.shape[::2])  # in-place arithmetic with two reused temporaries is about
    s_b = np.empty(P.shape[::2])  # twice as fast as building new column arrays
    for m in motions:
        value = q[:, m.variable] * m.scale if m.scale != 1.0 else q[:, m.variable]
        if m.kind == "rot":
            a, b = ROTATION_PLANE[m.axis]
            c, s = np.cos(value), np.sin(value)
            col_a, col_b = P[:, a], P[:, b]
            np.multiply(col_a, s, out=s_a)
            np.multiply(col_b, s, out=s_b)
            col_a *= c
            col_a += s_b  # c·a + s·b
            col_b *= c
            col_b -= s_a  # c·b - s·a
        else:
            np.multiply(P[:, m.axis], value, out=s_a)
            P[:, 3] += s_a
    return P


def apply_motions_recording(
    P: Array, motions: tuple[Motion, ...], q: Array, columns: tuple[int, ...], twists: Array
) -> Array:
    """:func:`apply_motions`, recording each variable's spatial twist.

    Before each elementary motion, its axis and origin are read off the moving frame: a rotation
    adds (v, ω) = (p × a, a) to its variable's twist, a translation (a, 0), times the motion's
    scale (so a screw joint's one variable gets both).  ``twists`` is (variables, 6, N) in the
    axes P is expressed in; ``columns`` gives the row of each of the joint's variables.
    """
    for m in motions:
        axis = P[:, m.axis]
        row = columns[m.variable]
        if m.kind == "rot":
            twists[row, 3:] += m.scale * axis
            twists[row, :3] += m.scale * np.cross(P[:, 3], axis, axis=0)
        else:
            twists[row, :3] += m.scale * axis
        apply_motions(P, (m,), q)
    return P


def motion_matrix(motions: tuple[Motion, ...], q: Array) -> Array:
    """J(q) as (N, 4, 4) matrices for joint variables ``q`` (N, dof)."""
    P = np.repeat(identity()[:, :, None], q.shape[0], axis=2)
    return apply_motions(P, motions, q).transpose(2, 0, 1)
