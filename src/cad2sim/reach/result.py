"""A finished workspace map: dense grids over the reached voxels, saved as one compressed numpy
file (``.npz``) anyone reads with ``numpy.load``."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.ground.errors import InputError
from cad2sim.ground.transforms import Array
from cad2sim.reach.maps import Partial, Settings, Values, cells_of


@dataclass
class Workspace:
    """Maps over a voxel grid, SI: voxel (i, j, k) has its lower corner at
    ``origin + voxel * (i, j, k)`` (m).  Unreached voxels have count 0 and NaN dexterity.

    Attributes:
        count: samples that put the frame's origin in each voxel.
        reachability: share of the orientation bins the frame's z axis reached there (0..1):
            the reuleaux-style reachability index.
        manipulability: best √det(J_v J_vᵀ) (m^rank) reached there.
        inverse_condition: best σ_min/σ_max of J_v there (0..1).
        constraint_singular, io_singular: samples near a loop constraint (type II) or an
            input-output (type I) singularity.
        constraint_conditioning: the smallest relative singular value of the loops' passive
            constraint Jacobian among the samples there (1 without loops; near 0: singular).
        unassembled: samples whose loops cannot be assembled (no voxel).
        unassembled_examples, singular_examples: a few such configurations (SI).
    """

    model: str
    settings: Settings
    origin: Array
    count: Values
    directions: Values  # (X, Y, Z, words) bit sets
    manipulability: Array
    inverse_condition: Array
    constraint_singular: Values
    io_singular: Values
    constraint_conditioning: Array
    unassembled: int
    unassembled_examples: Array
    singular_examples: Array

    @property
    def voxel(self) -> float:
        return self.settings.voxel

    @property
    def reachability(self) -> Array:
        bits = np.unpackbits(self.directions.view(np.uint8), axis=-1).sum(axis=-1)
        return bits / self.settings.orientations

    @property
    def reached(self) -> int:
        return int((self.count > 0).sum())

    @property
    def volume(self) -> float:
        """m³ of the reached voxels."""
        return self.reached * self.voxel**3

    def centers(self) -> tuple[Array, Values]:
        """Centres (m, 3) of the reached voxels (m) and their grid indices (m, 3)."""
        index = np.argwhere(self.count > 0)
        return self.origin + (index + 0.5) * self.voxel, index

    def save(self, file: Path) -> Path:
        """Everything in one compressed ``.npz``: the grids, origin and voxel size (m), the
        settings (JSON) and the example configurations."""
        np.savez_compressed(
            file,
            origin=self.origin,
            voxel=np.array(self.voxel),
            count=self.count,
            directions=self.directions,
            reachability=self.reachability,
            manipulability=self.manipulability,
            inverse_condition=self.inverse_condition,
            constraint_singular=self.constraint_singular,
            io_singular=self.io_singular,
            constraint_conditioning=self.constraint_conditioning,
            unassembled=np.array(self.unassembled),
            unassembled_examples=self.unassembled_examples,
            singular_examples=self.singular_examples,
            settings=np.array(json.dumps({"model": self.model, **self.settings.as_dict()})),
        )
        return file


GRID_BYTES = 4 << 30  # the dense maps of one workspace at most: far above any useful map


def grid_bytes(shape: tuple[int, ...], width: int) -> int:
    """Bytes of the dense maps over a box of ``shape`` voxels (six scalar grids of 8 bytes and
    ``width`` 64-bit words of direction bits per voxel)."""
    return math.prod(shape) * 8 * (6 + width)


def check_grid(shape: tuple[int, ...], width: int, voxel: float) -> None:
    """Refuse maps whose dense grids would not fit in memory, saying what voxel would.

    Raises:
        InputError: the grid's voxels times their bytes exceed :data:`GRID_BYTES`.
    """
    needed = grid_bytes(shape, width)
    if needed <= GRID_BYTES:
        return
    bigger = voxel * (needed / GRID_BYTES) ** (1 / 3) * 1.05
    raise InputError(
        f"voxels of {voxel:g} m make a grid of {math.prod(shape):,} voxels "
        f"({needed / 2**30:.3g} GiB), more than {GRID_BYTES / 2**30:g} GiB: choose a voxel of "
        f"at least {bigger:.3g} m"
    )


def finish(model: str, settings: Settings, partial: Partial, dof: int) -> Workspace:
    """Dense grids over the bounding box of the partial's voxels."""
    width = partial.directions.shape[1]
    if len(partial.ids) == 0:
        shape: tuple[int, ...] = (0, 0, 0)
        low = np.zeros(3, dtype=np.int64)
        cells = np.zeros((0, 3), dtype=np.int64)
    else:
        cells = cells_of(partial.ids)
        low = cells.min(axis=0)
        shape = tuple(int(v) for v in cells.max(axis=0) - low + 1)
        check_grid(shape, width, settings.voxel)
    at = tuple((cells - low).T)

    def grid(values: Values, fill: float | int, dtype: type) -> Values:
        out: Values = np.full(shape, fill, dtype=dtype)
        out[at] = values
        return out

    directions = np.zeros((*shape, width), dtype=np.uint64)
    directions[at] = partial.directions
    examples = [
        np.array([c for _, c in events], dtype=float).reshape(-1, dof)
        for events in (partial.unassembled_examples, partial.singular_examples)
    ]
    return Workspace(
        model,
        settings,
        np.asarray(low * settings.voxel, dtype=float),
        grid(partial.count, 0, np.int64),
        directions,
        grid(partial.manipulability, np.nan, np.float64),
        grid(partial.inverse_condition, np.nan, np.float64),
        grid(partial.constraint_singular, 0, np.int64),
        grid(partial.io_singular, 0, np.int64),
        grid(partial.constraint_conditioning, np.nan, np.float64),
        partial.unassembled,
        examples[0],
        examples[1],
    )
