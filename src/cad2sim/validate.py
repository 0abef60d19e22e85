"""The initial traversal's checks: naming, frame placement and the spanning tree.

Functions here return problems and never raise, so that a model's every problem is reported at once.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cad2sim.errors import Problem
from cad2sim.io.frames_csv import FrameRow
from cad2sim.io.spec import Spec
from cad2sim.model.model import Frame, Joint, Tolerances, frozen
from cad2sim.model.naming import (
    InterestFrameName,
    JointFrameName,
    JointKey,
    joint_label,
    parse_frame_name,
)
from cad2sim.transforms import Array, angle_between, invert
from cad2sim.units import Units


@dataclass(frozen=True)
class PairDeviation:
    """How well a joint's two frames agree at the zero configuration (SI)."""

    joint: JointKey
    distance: float  # m between the origins
    axis_angle: float  # rad between the z axes
    offset: float  # rad: the constant rotation D_ij about z


def pair_deviation(joint: JointKey, T_world_a: Array, T_world_b: Array) -> PairDeviation:
    """Deviation of frame b (``F_i_j_j``) from frame a (``F_i_j_i``)."""
    D = invert(T_world_a) @ T_world_b
    return PairDeviation(
        joint=joint,
        distance=float((D[:3, 3] ** 2).sum() ** 0.5),
        axis_angle=float(angle_between(T_world_a[:3, 2], T_world_b[:3, 2])),
        offset=float(np.arctan2(D[1, 0], D[0, 0])),
    )


def check_frames(
    rows: Sequence[FrameRow], spec: Spec, label: str
) -> tuple[tuple[Frame, ...], list[Problem]]:
    """Name every frame by the two-frame rules, find its link, and check joint frame pairs."""
    problems: list[Problem] = []
    links = {link.index for link in spec.links}
    joints = {j.key: j for j in spec.joints}
    frames: list[Frame] = []
    for row in rows:
        where = f"line {row.line} ({row.name})"
        parsed = parse_frame_name(row.name)
        if parsed is None:
            problems.append(
                Problem(
                    label,
                    where,
                    "frame name follows no rule; expected "
                    "F_i_j_i / F_i_j_j (joint frames) or F_k_<name> "
                    "(frame of interest on link k)",
                )
            )
        elif isinstance(parsed, JointFrameName):
            key = (parsed.i, parsed.j)
            if parsed.i >= parsed.j:
                problems.append(
                    Problem(
                        label,
                        where,
                        f"joint frames are written with i < j: F_{parsed.j}_{parsed.i}_{parsed.k}",
                    )
                )
            elif parsed.k not in key:
                problems.append(
                    Problem(
                        label,
                        where,
                        f"the last index names the link the frame is "
                        f"fixed to and must be {parsed.i} or "
                        f"{parsed.j}, found {parsed.k}",
                    )
                )
            elif key in spec.unreadable_joints:
                continue  # the spec's problem with this joint is reported already
            elif key not in joints:
                problems.append(
                    Problem(label, where, f"extra frame: the spec has no joint {joint_label(key)}")
                )
            else:
                frames.append(Frame(row.name, parsed.k, frozen(row.pose)))
        elif isinstance(parsed, InterestFrameName):
            if parsed.link not in links:
                problems.append(
                    Problem(
                        label,
                        where,
                        f"refers to unknown link {parsed.link}; links are {sorted(links)}",
                    )
                )
            else:
                frames.append(Frame(row.name, parsed.link, frozen(row.pose)))
    by_name = {f.name: f for f in frames}
    for joint in spec.joints:
        missing = [joint.frame(k) for k in joint.key if joint.frame(k) not in by_name]
        if missing:
            problems.append(
                Problem(
                    label,
                    f"joint {joint.label}",
                    f"missing frame{'s' if len(missing) > 1 else ''} {' and '.join(missing)}",
                )
            )
            continue
        problems += _pair_problems(joint, by_name, spec.tolerances, spec.units, label)
    return tuple(frames), problems


def _pair_problems(
    joint: Joint, frames: dict[str, Frame], tol: Tolerances, units: Units, label: str
) -> list[Problem]:
    a, b = (joint.frame(k) for k in joint.key)
    dev = pair_deviation(joint.key, frames[a].pose, frames[b].pose)
    out = []
    where = f"joint {joint.label}"
    if dev.distance > tol.position:
        out.append(
            Problem(
                label,
                where,
                f"origins of {a} and {b} are "
                f"{dev.distance / units.to_m:.4g} {units.length} apart "
                f"(tolerance {tol.position / units.to_m:g} {units.length})",
            )
        )
    if dev.axis_angle > tol.angle:
        out.append(
            Problem(
                label,
                where,
                f"z axes of {a} and {b} differ by "
                f"{dev.axis_angle / units.to_rad:.4g} {units.angle} "
                f"(tolerance {tol.angle / units.to_rad:g} {units.angle}); "
                f"they must be parallel and point the same way",
            )
        )
    return out


def check_tree(spec: Spec, label: str) -> tuple[tuple[JointKey, ...], list[Problem]]:
    """The spanning tree, sorted by child link, after checking it spans, has no cycle, uses known
    joints and is T-compatible; when the spec gives none, the link graph itself must be a tree."""
    links = [link.index for link in spec.links]
    keys = [j.key for j in spec.joints]
    problems: list[Problem] = []
    if spec.unreadable_joints:
        return (), problems  # checking a tree against an incomplete joint list misleads
    if spec.tree is None:
        if len(keys) > len(links) - 1:
            loops = len(keys) - len(links) + 1
            problems.append(
                Problem(
                    label,
                    "tree",
                    f"the link graph has {len(keys)} joints for "
                    f"{len(links)} links, so closed loops; give a "
                    f"spanning tree (tree: [...] with "
                    f"{len(links) - 1} joints, {loops} left out)",
                )
            )
            return (), problems
        tree = list(keys)
    else:
        tree = []
        for key in spec.tree:
            if key not in keys:
                problems.append(
                    Problem(label, "tree", f"joint {joint_label(key)} is not in joints")
                )
            elif key in tree:
                problems.append(Problem(label, "tree", f"joint {joint_label(key)} is listed twice"))
            else:
                tree.append(key)
    problems += _tree_shape(tree, links, label, given=spec.tree is not None)
    if not problems and spec.tree is not None:
        cut = sorted(set(keys) - set(tree))
        if cut:
            problems.append(
                Problem(
                    label,
                    "tree",
                    f"joints {', '.join(map(joint_label, cut))} are "
                    f"not in the tree (closed loops); closed loops "
                    f"are not supported yet",
                )
            )
    return tuple(sorted(tree, key=lambda k: k[1])), problems


def _tree_shape(tree: list[JointKey], links: list[int], label: str, given: bool) -> list[Problem]:
    what = "the tree" if given else "the link graph"
    adjacency: dict[int, list[int]] = {n: [] for n in links}
    for i, j in tree:
        adjacency[i].append(j)
        adjacency[j].append(i)
    parent: dict[int, int] = {1: 0}
    problems: list[Problem] = []
    order = deque([1])
    while order:
        node = order.popleft()
        for other in sorted(adjacency.get(node, [])):
            if other == parent[node]:
                continue
            if other in parent:
                problems.append(
                    Problem(label, "tree", f"{what} has a cycle through links {node} and {other}")
                )
                return problems
            parent[other] = node
            order.append(other)
            if other < node:
                problems.append(
                    Problem(
                        label,
                        "tree",
                        f"not T-compatible: link {other}'s parent "
                        f"in {what} is link {node}, which has a "
                        f"larger number; renumber the links so "
                        f"each is larger than its parent",
                    )
                )
    unreached = [n for n in links if n not in parent]
    if unreached:
        problems.append(
            Problem(
                label, "tree", f"{what} does not reach link(s) {unreached} from the base (link 1)"
            )
        )
    return problems
