"""Workspace, dexterity and singularity maps: what one chunk of samples adds, and how chunks merge.

A chunk is a pure function of (settings, index): its configurations are drawn from a generator
seeded by ``(seed, index)``, so any worker computes the same chunk.  It reduces to a *sparse*
partial map over the voxels it touched — sample counts, the set of tool approach directions
reached (bits over fixed near-uniform bins), the best manipulability and inverse condition
number, and for closed loops the samples near a loop singularity — and partials merge by sums,
maxima and bitwise ORs, which do not depend on the order: the grid is bit-identical whatever
the number of workers.

Dexterity is measured on the position Jacobian J_v (3 x dof, m per coordinate unit): the
manipulability w = √det(J_v J_vᵀ) over its r nonzero singular values (r = the mechanism's
positional rank: 2 for a planar arm), w = σ₁⋯σ_r (Yoshikawa), and the inverse condition number
σ_r/σ₁.  A loop's *constraint* singularity (type II, Gosselin–Angeles: the passive variables are
not determined) is where the smallest singular value of its passive constraint Jacobian,
relative to the largest, drops below a threshold; an *input-output* singularity (type I: the
tool loses a direction) where σ_r/σ₁ does.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass, field
from functools import lru_cache
from typing import Any

import numpy as np
from numpy.typing import NDArray

from cad2sim.ground.errors import InputError
from cad2sim.ground.transforms import Array
from cad2sim.mechanism import Mechanism

Values = NDArray[Any]  # integer and bit-set arrays as well as floats
OFFSET = 1 << 20  # voxel indices in ±2^20 pack into 21 bits each of one int64
EXAMPLES = 20  # configurations kept per kind of event (unassembled, singular)


@dataclass(frozen=True)
class Settings:
    """What a run computes: everything a chunk needs besides the mechanism (SI)."""

    frame: str
    samples: int
    voxel: float  # m
    orientations: int
    seed: int
    chunk: int
    rank: int  # positional rank of the frame's Jacobian (2 for planar arms, else 3 or dof)
    threshold: float  # relative singular value below which a configuration counts as singular
    lower: tuple[float, ...]  # sampling box of the coordinates, SI
    upper: tuple[float, ...]

    @property
    def chunks(self) -> int:
        return math.ceil(self.samples / self.chunk)

    def size(self, index: int) -> int:
        return min(self.chunk, self.samples - index * self.chunk)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class Partial:
    """A sparse map: sorted unique voxel ids and their values, plus the events of the samples
    (counts and a few configurations, smallest key first)."""

    ids: Values  # (m,) int64
    count: Values  # (m,) int64
    directions: Values  # (m, words) uint64 bit sets over the orientation bins
    manipulability: Values  # (m,) best
    inverse_condition: Values  # (m,) best
    constraint_singular: Values  # (m,) samples near a loop constraint singularity
    io_singular: Values  # (m,) samples near an input-output singularity
    constraint_conditioning: Array  # (m,) worst (smallest) loop constraint conditioning
    samples: int = 0
    unassembled: int = 0
    # (key, configuration) with key = (chunk, row) or (σ, chunk, row): the EXAMPLES smallest
    unassembled_examples: list[tuple[tuple, tuple[float, ...]]] = field(default_factory=list)
    singular_examples: list[tuple[tuple, tuple[float, ...]]] = field(default_factory=list)


def orientation_bins(n: int) -> Array:
    """``n`` near-uniform unit directions (a Fibonacci sphere), (n, 3)."""
    k = np.arange(n) + 0.5
    z = 1 - 2 * k / n
    phi = k * math.pi * (3 - math.sqrt(5))
    r = np.sqrt(1 - z**2)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def words(orientations: int) -> int:
    return (orientations + 63) // 64


def sampling_box(mech: Mechanism) -> tuple[Array, Array]:
    """Where coordinates are drawn: their limits; a revolute coordinate without limits turns
    fully (-π..π); a prismatic one without limits cannot be sampled (InputError)."""
    lower, upper = mech.limits[:, 0].copy(), mech.limits[:, 1].copy()
    open_ended = ~(np.isfinite(lower) & np.isfinite(upper))
    problems = []
    for k in np.flatnonzero(open_ended):
        if mech.model.coordinates[k].quantity == "angle":
            lower[k], upper[k] = -math.pi, math.pi
        else:
            problems.append(mech.coordinates[k])
    with np.errstate(over="ignore"):
        too_wide = [mech.coordinates[k] for k in np.flatnonzero(~np.isfinite(upper - lower))]
    if too_wide:
        raise InputError(
            f"{mech.name}: the limits of {', '.join(too_wide)} are too far apart to sample "
            "(their difference overflows): give the range the joint has"
        )
    if problems:
        raise InputError(
            f"{mech.name}: the prismatic coordinate(s) {', '.join(problems)} have no limits, so "
            f"their range cannot be sampled; give limits in the spec"
        )
    return lower, upper


def positional_rank(mech: Mechanism, frame: str, lower: Array, upper: Array) -> int:
    """The largest rank of the frame's position Jacobian over a fixed pilot sample."""
    rng = np.random.default_rng(12345)
    Q = rng.uniform(lower, upper, size=(256, mech.dof))
    full = mech.solve(Q, on_failure="nan")
    Q = Q[np.isfinite(full).all(axis=1)]
    if len(Q) == 0:
        return min(3, mech.dof)
    s = np.linalg.svd(mech.jacobian(Q, frame)[:, :3], compute_uv=False)
    return int(max(1, (s > 1e-9 * max(s.max(), 1e-300)).sum(axis=1).max()))


def evaluate_chunk(mech: Mechanism, settings: Settings, index: int) -> Partial:
    """The partial map of chunk ``index``."""
    rng = np.random.default_rng([settings.seed, index])
    n = settings.size(index)
    lower = np.asarray(settings.lower)
    Q = lower + (np.asarray(settings.upper) - lower) * rng.random((n, mech.dof))
    rows = np.arange(n)
    unassembled_examples: list[tuple[tuple, tuple[float, ...]]] = []
    if mech.model.substructures:
        full = mech.solve(Q, on_failure="nan")
        closed = np.isfinite(full).all(axis=1)
        failed = np.flatnonzero(~closed)
        unassembled_examples = [((index, int(r)), tuple(Q[r])) for r in failed[:EXAMPLES]]
        Q, rows = Q[closed], rows[closed]
    else:
        failed = np.zeros(0, dtype=int)
    T = mech.fk(Q, frame=settings.frame)
    J = mech.jacobian(Q, settings.frame)
    compiled = mech.backend  # the per-sample arithmetic in C where the kernel is there
    if compiled is not None:
        ids, direction, manipulability, inverse_condition = compiled.reach_samples(
            T, J, settings.voxel, settings.rank, bin_lookup(settings.orientations)
        )
    else:
        ids, direction, manipulability, inverse_condition = sample_values(T, J, settings)
    constraint = _constraint_conditioning(mech, Q)
    singular_constraint = constraint < settings.threshold
    singular_io = inverse_condition < settings.threshold
    partial = _reduce(
        ids,
        direction,
        manipulability,
        inverse_condition,
        singular_constraint,
        singular_io,
        constraint,
        words(settings.orientations),
    )
    flagged = np.flatnonzero(singular_constraint | singular_io)
    order = flagged[np.argsort(np.minimum(constraint, inverse_condition)[flagged], kind="stable")]
    partial.singular_examples = [
        ((float(min(constraint[r], inverse_condition[r])), index, int(rows[r])), tuple(Q[r]))
        for r in order[:EXAMPLES]
    ]
    partial.samples = n
    partial.unassembled = int(failed.size)
    partial.unassembled_examples = unassembled_examples
    return partial


LOOKUP = (256, 512)  # cells in cos(polar angle) and azimuth of the bins' lookup table


@lru_cache(maxsize=8)
def bin_lookup(n: int) -> Values:
    """The nearest of the ``n`` bins at the centre of every cell of a (cos polar, azimuth)
    table: a direction's bin is its cell's (a cell is under 1° wide; bins, for 200 of them,
    some 14°)."""
    rows, columns = LOOKUP
    z = -1 + (np.arange(rows) + 0.5) * 2 / rows
    azimuth = -math.pi + (np.arange(columns) + 0.5) * 2 * math.pi / columns
    Z, A = np.meshgrid(z, azimuth, indexing="ij")
    r = np.sqrt(1 - Z**2)
    centres = np.stack([r * np.cos(A), r * np.sin(A), Z], axis=-1).reshape(-1, 3)
    table = np.argmax(centres @ orientation_bins(n).T, axis=1).reshape(rows, columns)
    table.setflags(write=False)
    return table


def nearest_bin(axes: Array, n: int) -> Values:
    """The bin of each unit vector (N, 3), through :func:`bin_lookup`."""
    rows, columns = LOOKUP
    i = np.clip(((axes[:, 2] + 1) * (rows / 2)).astype(np.int64), 0, rows - 1)
    azimuth = np.arctan2(axes[:, 1], axes[:, 0])
    j = np.clip(((azimuth + math.pi) * (columns / (2 * math.pi))).astype(np.int64), 0, columns - 1)
    return bin_lookup(n)[i, j]


def eigenvalues_sym3(A: Array) -> Array:
    """Eigenvalues (N, 3), descending, of symmetric 3x3 matrices (N, 3, 3): the closed form
    of Smith (1961), vectorised; absolute accuracy ~1e-16 of the largest."""
    q = np.trace(A, axis1=1, axis2=2) / 3
    off = A[:, 0, 1] ** 2 + A[:, 0, 2] ** 2 + A[:, 1, 2] ** 2
    diagonal = (A[:, 0, 0] - q) ** 2 + (A[:, 1, 1] - q) ** 2 + (A[:, 2, 2] - q) ** 2
    p = np.sqrt((diagonal + 2 * off) / 6)
    safe = np.where(p > 0, p, 1.0)
    B = (A - q[:, None, None] * np.eye(3)) / safe[:, None, None]
    det = (
        B[:, 0, 0] * (B[:, 1, 1] * B[:, 2, 2] - B[:, 1, 2] * B[:, 2, 1])
        - B[:, 0, 1] * (B[:, 1, 0] * B[:, 2, 2] - B[:, 1, 2] * B[:, 2, 0])
        + B[:, 0, 2] * (B[:, 1, 0] * B[:, 2, 1] - B[:, 1, 1] * B[:, 2, 0])
    )
    r = np.clip(det / 2, -1.0, 1.0)
    phi = np.arccos(r) / 3
    largest = q + 2 * p * np.cos(phi)
    smallest = q + 2 * p * np.cos(phi + 2 * math.pi / 3)
    middle = 3 * q - largest - smallest
    return np.stack([largest, middle, smallest], axis=1)


def sample_values(T: Array, J: Array, settings: Settings) -> tuple[Values, Values, Array, Array]:
    """Voxel ids, direction bins, manipulability and inverse condition of each sample, on
    numpy (the kernel's ``reach_samples`` computes the same in C)."""
    Jv = J[:, :3]
    squares = eigenvalues_sym3(Jv @ np.swapaxes(Jv, 1, 2))[:, : settings.rank]  # σ², desc.
    squares = np.maximum(squares, 0.0)  # round-off below zero at singular configurations
    manipulability = np.sqrt(np.prod(squares, axis=1))
    top = squares[:, 0]
    inverse_condition = np.sqrt(np.where(top > 0, squares[:, -1] / np.where(top > 0, top, 1), 0))
    direction = nearest_bin(T[:, :3, 2], settings.orientations)
    cells = np.floor(T[:, :3, 3] / settings.voxel).astype(np.int64) + OFFSET
    ids = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]
    return ids, direction, manipulability, inverse_condition


def _constraint_conditioning(mech: Mechanism, Q: Array) -> Array:
    """Per configuration, the smallest relative singular value of every loop's passive
    constraint Jacobian (1 without loops): small near a constraint singularity."""
    out = np.ones(len(Q))
    if not mech.model.substructures or len(Q) == 0:
        return out
    full = mech.solve(Q)
    kin = mech.kinematics
    for loop in kin.assembly.loops:
        closure = loop.closure
        x = closure.local(full[:, loop.inputs], full[:, loop.passive])
        _, J = closure.residual_and_jacobian(x)
        C = np.einsum("ir,nij->nrj", closure.constraints, closure.weigh(J))
        s = np.linalg.svd(C[:, :, closure.passive_index], compute_uv=False)
        out = np.minimum(out, s[:, -1] / np.maximum(s[:, 0], 1e-300))
    return out


def _reduce(
    ids: Values,
    direction: Values,
    manipulability: Array,
    inverse_condition: Array,
    singular_constraint: Values,
    singular_io: Values,
    constraint: Array,
    width: int,
) -> Partial:
    """The samples' values per voxel: sorted by voxel once, then each run reduced."""
    if len(ids) == 0:
        return empty(width)
    bits = np.zeros((len(ids), width), dtype=np.uint64)
    bits[np.arange(len(ids)), direction // 64] = np.left_shift(
        np.uint64(1), (direction % 64).astype(np.uint64)
    )
    return _runs(
        ids,
        np.ones(len(ids), dtype=np.int64),
        bits,
        manipulability,
        inverse_condition,
        singular_constraint.astype(np.int64),
        singular_io.astype(np.int64),
        constraint,
    )


def _runs(
    ids: Values,
    count: Values,
    bits: Values,
    manipulability: Array,
    inverse_condition: Array,
    constraint_singular: Values,
    io_singular: Values,
    constraint_conditioning: Array,
) -> Partial:
    """Values of equal ids combined: sums, ORs, maxima, minima (none depends on the order)."""
    order = np.argsort(ids, kind="stable")
    ids = ids[order]
    starts = np.flatnonzero(np.concatenate([[True], ids[1:] != ids[:-1]]))
    return Partial(
        ids[starts],
        np.add.reduceat(count[order], starts),
        np.bitwise_or.reduceat(bits[order], starts, axis=0),
        np.maximum.reduceat(manipulability[order], starts),
        np.maximum.reduceat(inverse_condition[order], starts),
        np.add.reduceat(constraint_singular[order], starts),
        np.add.reduceat(io_singular[order], starts),
        np.minimum.reduceat(constraint_conditioning[order], starts),
    )


def merge(parts: list[Partial]) -> Partial:
    """One partial of many: sums, maxima, minima, ORs; events by their keys (order-free)."""
    everything = parts
    parts = [p for p in parts if len(p.ids)] or parts[:1]  # voxels come from these
    fields = ("ids", "count", "directions", "manipulability", "inverse_condition")
    fields += ("constraint_singular", "io_singular", "constraint_conditioning")
    merged = (
        _runs(*(np.concatenate([getattr(p, f) for p in parts]) for f in fields))
        if len(parts) > 1
        else dataclasses.replace(parts[0])
    )
    merged.samples = sum(p.samples for p in everything)
    merged.unassembled = sum(p.unassembled for p in everything)
    merged.unassembled_examples = sorted(e for p in everything for e in p.unassembled_examples)[
        :EXAMPLES
    ]
    merged.singular_examples = sorted(e for p in everything for e in p.singular_examples)[:EXAMPLES]
    return merged


def empty(width: int) -> Partial:
    """The partial of no samples."""
    nothing = np.zeros(0, dtype=np.int64)
    return Partial(
        nothing,
        nothing,
        np.zeros((0, width), dtype=np.uint64),
        np.zeros(0),
        np.zeros(0),
        nothing,
        nothing,
        np.zeros(0),
    )


def cells_of(ids: Values) -> Values:
    """Voxel indices (m, 3) of packed ids."""
    mask = (1 << 21) - 1
    return np.stack([(ids >> 42) & mask, (ids >> 21) & mask, ids & mask], axis=1) - OFFSET
