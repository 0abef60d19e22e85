"""The user-facing mechanism: a validated model plus its kinematics."""

from __future__ import annotations

from collections.abc import Iterable
from functools import cached_property
from pathlib import Path

import numpy as np

from cad2sim.io.model_dir import load_model
from cad2sim.kinematics.tree import TreeKinematics
from cad2sim.model.model import Model
from cad2sim.transforms import Array
from cad2sim.validate import PairDeviation, pair_deviation


class Mechanism:
    """A mechanism loaded from CAD frames and a spec, ready for forward kinematics.

    Everything is SI: configurations in m and rad, poses as (4, 4) homogeneous matrices in meters.
    """

    def __init__(self, model: Model):
        self.model = model
        self._tree = TreeKinematics(model)

    def __repr__(self) -> str:
        return (
            f"<Mechanism {self.name!r}: {len(self.model.links)} links, "
            f"{len(self.model.joints)} joints, {self.dof} dof>"
        )

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def coordinates(self) -> list[str]:
        """Independent coordinates, lexicographic by (i, j, k): the columns of ``q``."""
        return list(self._tree.variables)

    @property
    def dof(self) -> int:
        return len(self.coordinates)

    @property
    def frames(self) -> list[str]:
        """Every frame name, in the order of the CAD export."""
        return [f.name for f in self.model.frames]

    @cached_property
    def limits(self) -> Array:
        """(dof, 2) lower/upper limit of each coordinate, SI; ±inf where the spec gives none."""
        out = np.full((self.dof, 2), [-np.inf, np.inf])
        n = 0
        for joint in self.model.joints:
            for limit in joint.limits or (None,) * joint.kind.dof:
                if limit is not None:
                    out[n] = limit
                n += 1
        out.setflags(write=False)
        return out

    def fk(
        self, q: Array | Iterable[float], frames: Iterable[str] | None = None
    ) -> dict[str, Array]:
        """Frame poses ``T_world_frame`` for ``q`` of shape (dof,) or (N, dof).

        Args:
            q: Coordinates in the order of :attr:`coordinates`, SI (m, rad).
            frames: Only these frames (computing only the links they need); all when None.

        Returns:
            Frame name -> (4, 4) pose, or (N, 4, 4) for a batch, meters.
        """
        return self._tree.fk(np.asarray(q, dtype=float), frames)

    def frame_pairs(self) -> list[PairDeviation]:
        """Placement quality of every joint's two frames at the zero configuration."""
        frame = self.model.frame
        return [
            pair_deviation(j.key, frame[j.frame(j.key[0])].pose, frame[j.frame(j.key[1])].pose)
            for j in self.model.joints
        ]


def load(folder: str | Path) -> Mechanism:
    """Load and validate a model folder; raises :class:`cad2sim.ModelError` with every problem."""
    return Mechanism(load_model(folder))
