"""Forward kinematics on the spanning tree: the paper's initial and regular traversals, batched.

Each link j has an *entering frame* E_j: ``F_i_j_j`` of its tree joint J_ij (the world origin for
the base).  The initial traversal computes, once, the constant displacements

    K_ij = P_{E_i}(0)^-1 · P_{E_j}(0)     (= D_{F_i_j_i} · D_ij: from E_i through the joint)
    D_F  = P_{E_j}(0)^-1 · P_F(0)         (every other frame F on link j)

and the regular traversal evaluates, for a batch of configurations, from the base to the leaves,

    P_{E_j}(q) = P_{E_i}(q) · K_ij · J_ij(q_ij)          P_F(q) = P_{E_j}(q) · D_F.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from cad2sim.errors import InputError
from cad2sim.model.joints import Motion, apply_motions
from cad2sim.model.model import Model, frozen
from cad2sim.transforms import Array, identity, invert, times_constant


@dataclass(frozen=True)
class _Step:
    """One tree joint of the traversal: link ``child`` entered from link ``parent``."""

    parent: int
    child: int
    K: Array  # (4, 4)
    motions: tuple[Motion, ...]
    columns: slice  # the joint's variables in q (contiguous: q is sorted by joint)


class TreeKinematics:
    """Batched forward kinematics of a model's spanning tree, in the full configuration vector."""

    def __init__(self, model: Model):
        self.model = model
        self.variables = tuple(v.name for v in model.variables)
        column = {name: n for n, name in enumerate(self.variables)}
        entering = {1: identity()}
        for key in model.tree:
            entering[key[1]] = model.frame[model.joint[key].frame(key[1])].pose
        self._steps: dict[int, _Step] = {}
        for key in model.tree:
            i, j = key
            joint = model.joint[key]
            variables = joint.variables
            start = column[variables[0].name] if variables else 0
            self._steps[j] = _Step(
                parent=i,
                child=j,
                K=frozen(invert(entering[i]) @ entering[j]),
                motions=joint.motions,
                columns=slice(start, start + len(variables)),
            )
        self._frame_link = {f.name: f.link for f in model.frames}
        self._frame_offset = {
            f.name: frozen(invert(entering[f.link]) @ f.pose) for f in model.frames
        }

    @property
    def dof(self) -> int:
        return len(self.variables)

    def fk(self, q: Array, frames: Iterable[str] | None = None) -> dict[str, Array]:
        """Poses ``T_world_frame`` for configurations ``q`` (dof,) or (N, dof), SI units.

        Returns a dict frame name -> (4, 4), or (N, 4, 4) for a batch.  Only the links on the way
        from the base to the requested frames are computed.
        """
        Q, single = self._batch(q)
        names = list(self._frame_link) if frames is None else self._known(frames)
        entering = self.entering_poses(Q, {self._frame_link[n] for n in names})
        out = np.empty((len(names), Q.shape[0], 4, 4))
        result = {}
        for n, name in enumerate(names):
            link = self._frame_link[name]
            if link == 1:
                out[n] = self._frame_offset[name]
            else:
                times_constant(entering[link], self._frame_offset[name], out=out[n])
            result[name] = out[n, 0] if single else out[n]
        return result

    def entering_poses(self, Q: Array, links: set[int]) -> dict[int, Array]:
        """Poses of the entering frames E_j (N, 4, 4) of ``links`` and of all their ancestors
        (the base's, the identity, is left out)."""
        needed = set()
        for link in links:
            while link not in needed and link != 1:
                needed.add(link)
                link = self._steps[link].parent
        poses: dict[int, Array] = {}
        for child in sorted(needed):  # T-compatible numbering: parents come first
            step = self._steps[child]
            if step.parent == 1:
                P = np.repeat(step.K[None], Q.shape[0], axis=0)
            else:
                P = times_constant(poses[step.parent], step.K)
            poses[child] = apply_motions(P, step.motions, Q[:, step.columns])
        return poses

    def _batch(self, q: Array) -> tuple[Array, bool]:
        Q = np.asarray(q, dtype=float)
        single = Q.ndim == 1
        if single:
            Q = Q[None, :]
        if Q.ndim != 2 or Q.shape[1] != self.dof:
            raise InputError(
                f"q must have shape ({self.dof},) or (N, {self.dof}) for the "
                f"variables {', '.join(self.variables)}; found {np.shape(q)}"
            )
        return Q, single

    def _known(self, frames: Iterable[str]) -> list[str]:
        names = [frames] if isinstance(frames, str) else list(frames)
        unknown = [n for n in names if n not in self._frame_link]
        if unknown:
            raise InputError(
                f"unknown frame(s) {', '.join(unknown)}; the model has "
                f"{', '.join(self._frame_link)}"
            )
        return names
