"""The initial traversal's checks: naming, frame placement, the spanning tree and the loops.

Functions here return problems and never raise, so that a model's every problem is reported at once.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np

from cad2sim.ground.errors import Problem
from cad2sim.ground.text import shown_name
from cad2sim.ground.units import Units
from cad2sim.io.frames_csv import FrameRow
from cad2sim.io.spec.parse import Spec
from cad2sim.model.graph import tree_path
from cad2sim.model.model import Coupling, Frame, Joint, Substructure, Tolerances, frozen
from cad2sim.model.naming import (
    InterestFrameName,
    JointFrameName,
    JointKey,
    joint_label,
    parse_frame_name,
)
from cad2sim.model.placement import pair_deviation

MAX_EXTENT = 1e6  # m from the CAD origin: a frame farther away is a unit error, not a mechanism


def check_frames(
    rows: Sequence[FrameRow], spec: Spec, label: str
) -> tuple[tuple[Frame, ...], list[Problem]]:
    """Name every frame by the two-frame rules, find its link, and check joint frame pairs."""
    problems: list[Problem] = []
    links = {link.index for link in spec.links}
    joints = {j.key: j for j in spec.joints}
    accepted: list[tuple[FrameRow, int]] = []  # each good row and its link
    for row in rows:
        parsed = parse_frame_name(row.name)
        if isinstance(parsed, InterestFrameName) and parsed.link in links:
            accepted.append((row, parsed.link))  # the common case, without building messages
            continue
        where = row.where or f"line {row.line} ({shown_name(row.name)})"
        file = row.file or label
        if parsed is None:
            problems.append(
                Problem(
                    file,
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
                        file,
                        where,
                        f"joint frames are written with i < j: F_{parsed.j}_{parsed.i}_{parsed.k}",
                    )
                )
            elif parsed.k not in key:
                problems.append(
                    Problem(
                        file,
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
                    Problem(file, where, f"extra frame: the spec has no joint {joint_label(key)}")
                )
            else:
                accepted.append((row, parsed.k))
        elif isinstance(parsed, InterestFrameName):
            problems.append(
                Problem(
                    file, where, f"refers to unknown link {parsed.link}; links are {sorted(links)}"
                )
            )
    extents = np.array([np.abs(row.pose[:3, 3]).max() for row, _ in accepted])
    far = [(accepted[k][0], float(extents[k])) for k in np.flatnonzero(~(extents <= MAX_EXTENT))]
    for row, extent in far[:20]:
        problems.append(
            Problem(
                row.file or label,
                row.where or f"line {row.line} ({shown_name(row.name)})",
                f"lies {extent / spec.units.to_m:.3g} {spec.units.length} from the origin, "
                f"more than the {MAX_EXTENT / spec.units.to_m:.3g} {spec.units.length} cad2sim "
                f"computes with (a unit mix-up?): its products would overflow",
            )
        )
    if far:
        accepted = [
            pair for pair, extent in zip(accepted, extents, strict=True) if extent <= MAX_EXTENT
        ]
    poses = frozen(np.array([row.pose for row, _ in accepted]).reshape(-1, 4, 4))  # one block
    frames = [Frame(row.name, link, poses[k]) for k, (row, link) in enumerate(accepted)]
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
        known, listed = set(keys), set()
        for key in spec.tree:
            if key not in known:
                problems.append(
                    Problem(label, "tree", f"joint {joint_label(key)} is not in joints")
                )
            elif key in listed:
                problems.append(Problem(label, "tree", f"joint {joint_label(key)} is listed twice"))
            else:
                tree.append(key)
                listed.add(key)
    problems += _tree_shape(tree, links, label, given=spec.tree is not None)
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


def check_substructures(
    spec: Spec, tree: tuple[JointKey, ...], label: str
) -> tuple[tuple[Substructure, ...], list[Problem]]:
    """Every cut joint in exactly one substructure, each substructure closing loops over its own
    joints, its inputs among its tree joints' variables."""
    problems: list[Problem] = []
    joints = {j.key: j for j in spec.joints}
    tree_set = set(tree)
    owner: dict[JointKey, str] = {}
    out: list[Substructure] = []
    names: set[str] = set()

    def report(where: str, message: str) -> None:
        problems.append(Problem(label, where, message))

    for s in spec.substructures:
        where = f"substructure {s.name}"
        if s.name in names:
            report(where, "the name is used twice")
        names.add(s.name)
        unknown = [k for k in s.joints if k not in joints]
        if unknown:
            report(where, f"joints {_labels(unknown)} are not in joints")
        keys = sorted({k for k in s.joints if k in joints})
        for key in keys:
            if key in owner:
                report(where, f"joint {joint_label(key)} is already in substructure {owner[key]}")
            owner.setdefault(key, s.name)
        cuts = [k for k in keys if k not in tree_set]
        if not cuts:
            report(where, "holds no cut joint (a joint left out of the tree), so it closes no loop")
            continue
        on_loops: set[JointKey] = set()
        roots = []
        for cut in cuts:
            to_a, to_b, common = tree_path(tree, *cut)
            roots.append(common)
            missing = [k for k in to_a + to_b if k not in keys]
            if missing:
                report(
                    where,
                    f"the loop of cut joint {joint_label(cut)} also runs through "
                    f"{_labels(missing)}; list them in its joints",
                )
            on_loops.update(to_a + to_b)
        stray = [k for k in keys if k in tree_set and k not in on_loops]
        if stray:
            report(where, f"joints {_labels(stray)} lie on none of its loops")
        variables = {v.name: key for key in keys for v in joints[key].variables}
        for name in s.inputs:
            if name not in variables:
                available = ", ".join(v for v, k in variables.items() if k in tree_set)
                report(
                    where, f"input {name} is not a variable of its joints; they have {available}"
                )
            elif variables[name] not in tree_set:
                report(
                    where,
                    f"input {name} belongs to cut joint "
                    f"{joint_label(variables[name])}; inputs must be variables of "
                    f"tree joints (choose a spanning tree that keeps it)",
                )
        for name in s.idle:
            if name not in variables or name in s.inputs:
                report(where, f"idle {name} must be a variable of its joints and not an input")
        if len(set(s.inputs)) != len(s.inputs):
            report(where, "an input is listed twice")
        root = roots[0]
        for other in roots[1:]:
            root = tree_path(tree, root, other)[2]
        passive = tuple(v for v in variables if v not in s.inputs and v not in s.idle)
        out.append(
            Substructure(
                s.name, tuple(keys), tuple(cuts), s.inputs, passive, s.solver, root, s.idle
            )
        )
    for key in joints:
        if key not in tree_set and key not in owner:
            report(
                "tree",
                f"joint {joint_label(key)} is not in the tree, so it closes a loop, "
                f"but it belongs to no substructure; add one listing the loop's "
                f"joints and inputs",
            )
    return tuple(out), problems


def _labels(keys: Sequence[JointKey]) -> str:
    return ", ".join(map(joint_label, keys))


def check_couplings(
    spec: Spec, substructures: Sequence[Substructure], label: str
) -> tuple[tuple[Coupling, ...], list[Problem]]:
    """The couplings in SI, leaders before their followers, after checking that they name
    variables of the model, that no variable follows twice or follows itself (also through
    others), that a follower is no loop's passive or idle variable, and that each form fits the
    quantities it ties (radii: two angles; pitch: an angle and a length)."""
    quantity = {v.name: v.quantity for j in spec.joints for v in j.variables}
    passive = {name for s in substructures for name in (*s.passive, *s.idle)}
    units = spec.units
    problems: list[Problem] = []
    found: dict[str, Coupling] = {}
    for c in spec.couplings:
        where = f"{c.where} ({c.follower} follows {c.leader})"
        unknown = [v for v in (c.follower, c.leader) if v not in quantity]
        if unknown:
            known = ", ".join(quantity)
            problems.append(
                Problem(label, where, f"no variable {', '.join(unknown)}; the model's are {known}")
            )
            continue
        if c.follower == c.leader:
            problems.append(Problem(label, where, "a variable cannot follow itself"))
            continue
        if c.follower in found:
            problems.append(
                Problem(label, where, f"{c.follower} already follows {found[c.follower].leader}")
            )
            continue
        if c.follower in passive:
            problems.append(
                Problem(
                    label,
                    where,
                    f"{c.follower} is solved by its loop; couple one of the loop's inputs instead",
                )
            )
            continue
        if c.leader in passive:
            problems.append(
                Problem(
                    label,
                    where,
                    f"{c.leader} is solved by its loop; a leader "
                    f"must be a coordinate or another coupling's follower",
                )
            )
            continue
        f_out, f_in = quantity[c.follower], quantity[c.leader]
        scale = units.factor(f_out) / units.factor(f_in)  # model units -> SI
        if c.form == "ratio":
            ratio = c.values[0] * scale
        elif c.form == "radii":
            if f_out != "angle" or f_in != "angle":
                problems.append(
                    Problem(
                        label,
                        where,
                        f"radii tie two angles (meshing gears); "
                        f"{c.follower} is a {f_out}, {c.leader} a {f_in}",
                    )
                )
                continue
            ratio = -c.values[0] / c.values[1]  # meshing gears turn opposite ways
        else:
            if {f_out, f_in} != {"angle", "length"}:
                problems.append(
                    Problem(
                        label,
                        where,
                        f"pitch ties an angle to a length (a "
                        f"rack or a screw); {c.follower} is a {f_out}, "
                        f"{c.leader} a {f_in}",
                    )
                )
                continue
            per_turn = c.values[0] * units.to_m / (2 * np.pi)  # m per rad
            ratio = per_turn if f_out == "length" else 1 / per_turn
        found[c.follower] = Coupling(c.follower, c.leader, ratio, c.offset * units.factor(f_out))
    ordered: list[Coupling] = []
    done: set[str] = set()
    for follower in found:  # leaders first; a chain that comes back to itself is a cycle
        chain: list[str] = []
        name = follower
        while name in found and name not in done:
            if name in chain:
                loop = " -> ".join([*chain[chain.index(name) :], name])
                problems.append(
                    Problem(label, "couplings", f"variables follow each other in a circle: {loop}")
                )
                break
            chain.append(name)
            name = found[name].leader
        else:
            for name in reversed(chain):
                ordered.append(found[name])
                done.add(name)
            continue
        done.update(chain)
    return tuple(ordered), problems
