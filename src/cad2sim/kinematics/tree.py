"""Forward kinematics on the spanning tree: the paper's initial and regular traversals, batched.

Each link j has an *entering frame* E_j, its body frame (:mod:`cad2sim.model.graph`): ``F_i_j_j``
of its tree joint J_ij (the world origin for the base).  The initial traversal computes, once,
the constant displacements

    K_ij = P_{E_i}(0)^-1 · P_{E_j}(0)     (= D_{F_i_j_i} · D_ij: from E_i through the joint)
    D_F  = P_{E_j}(0)^-1 · P_F(0)         (every other frame F on link j)

and the regular traversal evaluates, for a batch of configurations, from the base to the leaves,

    P_{E_j}(q) = P_{E_i}(q) · K_ij · J_ij(q_ij)          P_F(q) = P_{E_j}(q) · D_F.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from cad2sim.ground.errors import InputError
from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array, identity, invert
from cad2sim.model.graph import BASE, body_pose
from cad2sim.model.joints import Motion, apply_motions, apply_motions_recording
from cad2sim.model.model import Model, frozen
from cad2sim.model.naming import JointKey


@dataclass(frozen=True)
class Step:
    """One tree joint of a traversal: link ``child`` entered from link ``parent``."""

    parent: int
    child: int
    K_T: Array  # (4, 4): E_parent(0)^-1 · E_child(0), transposed (configuration-last product)
    motions: tuple[Motion, ...]
    columns: slice  # the joint's variables in the traversal's configuration vector (contiguous)
    entering: str  # name of F_i_j_j, the child's body frame


def tree_steps(model: Model, keys: Iterable[JointKey], column: Mapping[str, int]) -> list[Step]:
    """The steps of the tree joints ``keys``, parents before children; ``column`` places each
    variable in the configuration vector the traversal is given (the model's, or a loop's)."""
    out = []
    for i, j in sorted(keys, key=lambda key: key[1]):  # T-compatible: parents come first
        joint = model.joint[(i, j)]
        start = column[joint.variables[0].name] if joint.variables else 0
        K = invert(body_pose(model, i)) @ body_pose(model, j)
        out.append(
            Step(
                i,
                j,
                frozen(K.T),
                joint.motions,
                slice(start, start + len(joint.variables)),
                joint.frame(j),
            )
        )
    return out


def walk(
    steps: Sequence[Step], q: Array, start: int, twists: Array | None = None
) -> dict[int, Array]:
    """Poses (3, 4, N) of every step's child relative to link ``start``'s body frame, for
    configurations ``q`` (N, variables); with ``twists`` (variables, 6, N), each variable's
    spatial twist in ``start``'s axes is recorded into it."""
    n = q.shape[0]
    poses = {start: np.repeat(identity()[:3, :, None], n, axis=2)}
    for step in steps:
        P = np.matmul(step.K_T, poses[step.parent])
        poses[step.child] = move(P, step.motions, q, step.columns, twists)
    return poses


def chains(steps: Sequence[Step], n_variables: int) -> tuple[Array, Array]:
    """Which variables move what, for steps from one start link: ``path`` (steps, variables),
    True where the variable moves step k's child; ``before`` (variables, variables), True where
    u comes before v on v's path, so u moves the axis of v (the other variables of v's own joint
    that act first included)."""
    path = np.zeros((len(steps), n_variables), dtype=bool)
    before = np.zeros((n_variables, n_variables), dtype=bool)
    order: dict[int, list[int]] = {}
    for k, step in enumerate(steps):
        own: list[int] = []
        for motion in step.motions:
            v = step.columns.start + motion.variable
            if v not in own:
                own.append(v)
        chain = order.get(step.parent, [])
        for m, v in enumerate(own):
            before[v, chain + own[:m]] = True
        order[step.child] = chain + own
        path[k, order[step.child]] = True
    return path, before


def move(
    P: Array, motions: tuple[Motion, ...], q: Array, columns: slice, twists: Array | None
) -> Array:
    """Apply a joint's motions to P (3, 4, N) in place, recording twists when asked."""
    if twists is None:
        return apply_motions(P, motions, q[:, columns])
    rows = tuple(range(columns.start, columns.stop))
    return apply_motions_recording(P, motions, q[:, columns], rows, twists)


class TreeKinematics:
    """Batched forward kinematics of a model's spanning tree, in the full configuration vector.

    Internally a batch of poses is laid out configuration-last, (3, 4, N): the constant last row
    is left out and every matrix entry is a contiguous run over the configurations, so products
    with constants are single BLAS calls and joint motions are vector operations.
    """

    def __init__(self, model: Model):
        self.model = model
        self.variables = tuple(v.name for v in model.variables)
        column = {name: n for n, name in enumerate(self.variables)}
        self._steps = {step.child: step for step in tree_steps(model, model.tree, column)}
        self._frame_link = {f.name: f.link for f in model.frames}
        body_inverse = np.array([invert(body_pose(model, link.index)) for link in model.links])
        slot = {link.index: k for k, link in enumerate(model.links)}
        poses = np.array([f.pose for f in model.frames]).reshape(-1, 4, 4)
        links = np.array([slot[f.link] for f in model.frames], dtype=int)
        # every frame's offset from its link's body frame, transposed, in one read-only block
        block = frozen(np.swapaxes(body_inverse[links] @ poses, 1, 2))
        self._offsets_T = block
        self._offset_index = {f.name: k for k, f in enumerate(model.frames)}

    @property
    def dof(self) -> int:
        return len(self.variables)

    def fk(self, q: Array, frames: Iterable[str] | None = None) -> dict[str, Array]:
        """Poses ``T_world_frame`` for configurations ``q`` (dof,) or (N, dof), SI units.

        Returns a dict frame name -> (4, 4), or (N, 4, 4) for a batch.  Batched results are views
        into one configuration-last block (numpy strides, no copy); ``np.ascontiguousarray`` gives
        C order where a caller needs it.  Only the links on the way from the base to the requested
        frames are computed.
        """
        Q, single = self._batch(q)
        names = list(self._frame_link) if frames is None else self._known(frames)
        n = Q.shape[0]
        block = np.empty((len(names), 4, 4, n))
        block[:, 3, :3] = 0.0
        block[:, 3, 3] = 1.0
        slots = {name: block[k, :3] for k, name in enumerate(names)}
        entering = self._traverse(Q, {self._frame_link[name] for name in names}, slots)
        for name in names:
            link = self._frame_link[name]
            if link == BASE:
                slots[name][...] = self._offset_T(name).T[:3, :, None]
            elif name != self._steps[link].entering:  # entering frames are written already
                np.matmul(self._offset_T(name), entering[link], out=slots[name])
        return {
            name: block[k, :, :, 0].copy() if single else block[k].transpose(2, 0, 1)
            for k, name in enumerate(names)
        }

    def _traverse(self, Q: Array, links: set[int], slots: dict[str, Array]) -> dict[int, Array]:
        """Entering-frame poses (3, 4, N) of ``links`` and their ancestors, base to leaves; those
        that are requested frames are computed straight into their output ``slots``."""
        needed = set()
        for link in links:
            while link not in needed and link != BASE:
                needed.add(link)
                link = self._steps[link].parent
        # Scratch buffers of links whose children are all done are reused: fewer fresh pages.
        children = {link: 0 for link in needed}
        for link in needed:
            if self._steps[link].parent != BASE:
                children[self._steps[link].parent] += 1
        spare: list[Array] = []
        scratch: set[int] = set()
        poses: dict[int, Array] = {}
        n = Q.shape[0]
        for child in sorted(needed):  # T-compatible numbering: parents come first
            step = self._steps[child]
            P = slots.get(step.entering)
            if P is None:
                P = spare.pop() if spare else np.empty((3, 4, n))
                scratch.add(child)
            if step.parent == BASE:
                P[...] = step.K_T.T[:3, :, None]
            else:
                np.matmul(step.K_T, poses[step.parent], out=P)
                children[step.parent] -= 1
                if (
                    children[step.parent] == 0
                    and step.parent in scratch
                    and step.parent not in links
                ):
                    spare.append(poses[step.parent])
            poses[child] = apply_motions(P, step.motions, Q[:, step.columns])
        return poses

    def world_twists(self, Q: Array, frame: str) -> tuple[Array, Array]:
        """Pose (N, 4, 4) of ``frame`` and the spatial twists (variables, 6, N), world axes, of
        every variable on the tree path to it (zero for the others)."""
        (name,) = self._known([frame])
        link = self._frame_link[name]
        path = []
        while link != BASE:
            path.append(self._steps[link])
            link = self._steps[link].parent
        n = Q.shape[0]
        twists = np.zeros((self.dof, 6, n))
        P = walk(path[::-1], Q, BASE, twists)[self._frame_link[name]]
        pose = np.zeros((n, 4, 4))
        pose[:, :3] = np.matmul(self._offset_T(name), P).transpose(2, 0, 1)
        pose[:, 3, 3] = 1.0
        return pose, twists

    def _offset_T(self, frame: str) -> Array:
        """The frame's constant offset from its link's body frame, transposed (4, 4)."""
        return self._offsets_T[self._offset_index[frame]]

    def _batch(self, q: Array) -> tuple[Array, bool]:
        return as_batch(q, self.variables, "variables")

    def _known(self, frames: Iterable[str]) -> list[str]:
        names = [frames] if isinstance(frames, str) else list(frames)
        unknown = [n for n in names if n not in self._frame_link]
        if unknown:
            raise InputError(
                f"unknown frame(s) {', '.join(unknown)}; the model has "
                f"{', '.join(self._frame_link)}"
            )
        return names


def as_batch(q: Array | Iterable[float], names: Sequence[str], what: str) -> tuple[Array, bool]:
    """``q`` as (N, len(names)) and whether it was a single configuration; a clear error for any
    other shape or what is not numbers."""
    try:
        Q = np.asarray(q, dtype=float)
    except (TypeError, ValueError) as error:
        raise InputError(
            f"q must be numbers, the {what} {', '.join(names)}, SI; found {shown(q)} ({error})"
        ) from None
    given = Q.shape
    single = Q.ndim == 1
    if single:
        Q = Q[None, :]
    if Q.ndim != 2 or Q.shape[1] != len(names):
        raise InputError(
            f"q must have shape ({len(names)},) or (N, {len(names)}) for the "
            f"{what} {', '.join(names)}; found {given}"
        )
    return Q, single
