"""The spanning tree as a graph: the base link, parents and children, paths between links, and
each link's body frame.  Every traversal (FK, loop closure, export structure, DH, verify, pictures)
takes these from here, so the rules are written once.

A link's *body frame* is its entering joint frame ``F_i_j_j`` (the frame of its tree joint fixed
to it) at the zero configuration; the base's is the CAD origin.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from cad2sim.ground.transforms import Array
from cad2sim.model.model import Model
from cad2sim.model.naming import JointKey

BASE = 1  # the base link's number: T-compatible numbering starts there


def entering_frame(model: Model, link: int) -> str | None:
    """The name of the link's body frame ``F_i_j_j`` (None for the base)."""
    key = model.parent.get(link)
    return None if key is None else model.joint[key].frame(link)


def body_pose(model: Model, link: int) -> Array:
    """The link's body frame at the zero configuration, world, m (identity for the base)."""
    name = entering_frame(model, link)
    return np.eye(4) if name is None else model.frame[name].pose


def children(tree: Sequence[JointKey]) -> Mapping[int, tuple[int, ...]]:
    """Each link's children in the tree, in tree order."""
    out: dict[int, list[int]] = {}
    for i, j in tree:
        out.setdefault(i, []).append(j)
    return {link: tuple(kids) for link, kids in out.items()}


def tree_path(
    tree: Sequence[JointKey], a: int, b: int
) -> tuple[list[JointKey], list[JointKey], int]:
    """The tree joints from the common ancestor of links a and b down to a, and down to b, and
    that ancestor."""
    parent = {j: (i, j) for i, j in tree}

    def chain(link: int) -> list[int]:
        out = [link]
        while out[-1] in parent:
            out.append(parent[out[-1]][0])
        return out

    up_a, up_b = chain(a), chain(b)
    common = next(link for link in up_a if link in up_b)
    to_a = [parent[link] for link in up_a[: up_a.index(common)]]
    to_b = [parent[link] for link in up_b[: up_b.index(common)]]
    return to_a, to_b, common
