"""Property tests on random tree mechanisms: FK against a plain product of exponentials, and the
invariances FK must have."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

import cad2sim
from conftest import assert_poses_close

# method.md's joint table as elementary motions (kind, axis, variable, scale per lead).
TABLE = {
    "fixed": [],
    "revolute": [("rot", 2, 0)],
    "prismatic": [("trans", 2, 0)],
    "screw": [("rot", 2, 0), ("screw", 2, 0)],
    "cylindrical": [("rot", 2, 0), ("trans", 2, 1)],
    "spherical": [("rot", 2, 0), ("rot", 1, 1), ("rot", 0, 2)],
    "planar": [("trans", 0, 0), ("trans", 1, 1), ("rot", 2, 2)],
}
DOF = {name: len({m[2] for m in motions}) for name, motions in TABLE.items()}


def random_pose(rng: np.random.Generator, scale: float = 1.0) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.random(random_state=rng).as_matrix()
    T[:3, 3] = rng.uniform(-scale, scale, 3)
    return T


def rot_z(a: float) -> np.ndarray:
    T = np.eye(4)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    return T


@st.composite
def trees(draw):
    n = draw(st.integers(2, 7))
    parents = [draw(st.integers(1, j - 1)) for j in range(2, n + 1)]
    types = [draw(st.sampled_from(sorted(TABLE))) for _ in parents]
    seed = draw(st.integers(0, 2**32 - 1))
    return parents, types, seed


def make(parents, types, seed):
    """A random mechanism: random anchors, axes, D offsets and frames of interest (m, rad)."""
    rng = np.random.default_rng(seed)
    n = len(parents) + 1
    joints, frames, lead = {}, {}, {}
    for j, (i, kind) in enumerate(zip(parents, types, strict=True), start=2):
        body = {"type": kind}
        if kind == "screw":
            body["lead"] = lead[(i, j)] = float(rng.uniform(-0.05, 0.05))
        joints[f"{i}-{j}"] = body
        anchor = random_pose(rng)
        frames[f"F_{i}_{j}_{i}"] = anchor
        frames[f"F_{i}_{j}_{j}"] = anchor @ rot_z(rng.uniform(-np.pi, np.pi))
    for k in range(int(rng.integers(1, 4))):
        frames[f"F_{int(rng.integers(1, n + 1))}_poi{k}"] = random_pose(rng)
    spec = {"name": "random", "links": {k: f"L{k}" for k in range(1, n + 1)}, "joints": joints}
    return cad2sim.build(spec, frames), frames, lead


def twist_matrix(kind: str, axis: int) -> np.ndarray:
    xi = np.zeros((4, 4))
    if kind == "rot":
        e = np.eye(3)[axis]
        xi[:3, :3] = np.cross(np.eye(3), e)  # row i is e_i x e: the skew matrix [e]x
    else:
        xi[axis, 3] = 1.0
    return xi


def poe_reference(parents, types, frames, lead, q) -> dict[str, np.ndarray]:
    """Every frame by world-frame products of exponentials about the zero configuration."""
    M = {1: np.eye(4)}
    # q is ordered lexicographically by joint (i, j), not by child link
    keys = sorted((i, j) for j, i in enumerate(parents, start=2))
    kinds = {(i, j): kind for j, (i, kind) in enumerate(zip(parents, types, strict=True), start=2)}
    start = {}
    for key in keys:
        start[key] = sum(DOF[kinds[k]] for k in keys if k < key)
    for j, (i, kind) in enumerate(zip(parents, types, strict=True), start=2):
        column = start[(i, j)]
        A = frames[f"F_{i}_{j}_{j}"]
        Ainv = np.linalg.inv(A)
        M[j] = M[i].copy()
        for motion_kind, axis, variable in TABLE[kind]:
            value = q[column + variable]
            if motion_kind == "screw":
                motion_kind, value = "trans", value * lead[(i, j)] / (2 * np.pi)
            M[j] = M[j] @ expm(A @ twist_matrix(motion_kind, axis) @ Ainv * value)
    out = {}
    for name, pose in frames.items():
        parts = name.split("_")
        link = int(parts[3]) if len(parts) == 4 and parts[3].isdigit() else int(parts[1])
        out[name] = M[link] @ pose
    return out


@settings(max_examples=60, deadline=None)
@given(trees())
def test_fk_matches_product_of_exponentials(tree):
    parents, types, seed = tree
    mech, frames, lead = make(parents, types, seed)
    rng = np.random.default_rng(seed + 1)
    q = rng.uniform(-3, 3, mech.dof)
    expected = poe_reference(parents, types, frames, lead, q)
    actual = mech.fk(q)
    assert set(actual) == set(expected)
    for name in expected:
        assert_poses_close(actual[name], expected[name], position=1e-9, rotation=1e-9)


@settings(max_examples=40, deadline=None)
@given(trees())
def test_fk_is_invariant_under_moving_the_cad_origin(tree):
    parents, types, seed = tree
    mech, frames, _ = make(parents, types, seed)
    T0 = random_pose(np.random.default_rng(seed + 2), scale=5.0)
    moved = cad2sim.build(
        {
            "name": "moved",
            "links": {k.index: k.name for k in mech.model.links},
            "joints": {
                j.label: {"type": j.type, **{p: v for p, v in j.parameters.items()}}
                for j in mech.model.joints
            },
        },
        {name: T0 @ pose for name, pose in frames.items()},
    )
    q = np.random.default_rng(seed + 3).uniform(-3, 3, (5, mech.dof))
    original, shifted = mech.fk(q), moved.fk(q)
    for name in original:
        assert_poses_close(shifted[name], T0 @ original[name], position=1e-9, rotation=1e-9)


@settings(max_examples=40, deadline=None)
@given(trees())
def test_batch_single_and_subset_agree(tree):
    parents, types, seed = tree
    mech, _, _ = make(parents, types, seed)
    q = np.random.default_rng(seed + 4).uniform(-3, 3, (7, mech.dof))
    batch = mech.fk(q)
    for n in range(len(q)):
        single = mech.fk(q[n])
        for name in batch:
            # equal up to round-off: BLAS may pick other kernels for other batch sizes
            np.testing.assert_allclose(single[name], batch[name][n], rtol=0, atol=1e-14)
    chosen = mech.frames[-1]
    subset = mech.fk(q, frames=[chosen])
    assert list(subset) == [chosen]
    np.testing.assert_array_equal(subset[chosen], batch[chosen])
