"""A FreeCAD 1.0 built-in Assembly as a mechanism: links, two-frame joints, loops, couplings.

FreeCAD's joints already are two-frame joints: each holds a joint coordinate system (JCS) on
each of its two parts, z along the axis.  The grounded part is link 1; the other parts are
numbered breadth-first along a spanning tree (T-compatible) that takes slides and cylinders
first, so that loops are cut at pins; each group of loops becomes a substructure with a proposed
input.  ``F_i_j_i`` is the JCS on link i; ``F_i_j_j`` the JCS on link j, turned 180° about x
where its z axis points the other way (FreeCAD allows both) and, for slides, moved along z onto
``F_i_j_i``'s origin, so that the saved pose is the zero configuration.  Gears, belts, racks and
screws between two parts' joints become couplings.  ``import-freecad`` writes this as a draft
model folder; ``cad: {file: ..., joints: from-cad}`` reads it at every load
(:mod:`cad2sim.io.freecad_live`).  Lengths in mm,
angles in deg, as FreeCAD stores them.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cad2sim.errors import ModelError, Problem
from cad2sim.io.cad_names import identifier, unique
from cad2sim.io.freecad_assembly import COUPLINGS, Connector, FcBuiltinAssembly, FcJoint
from cad2sim.io.joint_intersection import common
from cad2sim.transforms import Array

# FreeCAD JointType -> cad2sim joint type; the others are not lower pairs
JOINT_TYPE = {
    "Fixed": "fixed",
    "Revolute": "revolute",
    "Cylindrical": "cylindrical",
    "Slider": "prismatic",
    "Ball": "spherical",
}
FLIP = np.diag([1.0, -1.0, -1.0, 1.0])  # 180° about x: z (and y) reversed
DEFAULT_POSITION, DEFAULT_ANGLE = 0.01, 0.01  # mm, deg: the spec's default tolerances


@dataclass(eq=False)  # compared and hashed by identity: one per joint
class Pair:
    """A FreeCAD joint as a cad2sim joint between links i < j."""

    joint: FcJoint
    i: int
    j: int
    F_i: Array  # mm
    F_j: Array
    limits: tuple[float, float] | None  # model units (deg or mm) of q
    note: str


@dataclass
class CadKinematics:
    """What a FreeCAD Assembly says about its mechanism, in mm and deg."""

    assembly: FcBuiltinAssembly
    parts: dict[int, str]  # link number -> the component it is
    labels: list[str]  # link names, by number from 1
    pairs: list[Pair]  # sorted by (i, j)
    tree: list[FcJoint]
    substructures: list[tuple[str, list[str], str]]  # name, joints 'i-j', proposed input
    couplings: list[tuple[dict[str, object], str]]  # spec entry, remark
    skipped: list[FcJoint]
    tolerances: tuple[float, float] | None  # mm, deg, where the defaults are too tight
    notes: list[str] = field(default_factory=list)

    @property
    def frames(self) -> dict[str, Array]:
        """Every joint frame (mm, in the document's frame)."""
        out: dict[str, Array] = {}
        for p in self.pairs:
            out[f"F_{p.i}_{p.j}_{p.i}"] = p.F_i
            out[f"F_{p.i}_{p.j}_{p.j}"] = p.F_j
        return out

    def spec(self) -> dict[str, Any]:
        """The spec entries the CAD gives (mm, deg): links, joints, tree, substructures,
        couplings and, where the CAD needs them, tolerances."""
        joints: dict[str, dict[str, object]] = {}
        for p in self.pairs:
            body: dict[str, object] = {
                "type": JOINT_TYPE[p.joint.type],
                "name": identifier(p.joint.label),
            }
            if p.limits is not None:
                body["limits"] = list(p.limits)
            joints[f"{p.i}-{p.j}"] = body
        in_tree = set(self.tree)
        out: dict[str, Any] = {
            "links": dict(enumerate(self.labels, start=1)),
            "joints": joints,
            "tree": [f"{p.i}-{p.j}" for p in self.pairs if p.joint in in_tree],
        }
        if self.substructures:
            out["substructures"] = [
                {"name": name, "joints": keys, "inputs": [proposed], "solver": "auto"}
                for name, keys, proposed in self.substructures
            ]
        if self.couplings:
            out["couplings"] = [body for body, _ in self.couplings]
        if self.tolerances is not None:
            out["tolerances"] = {
                "position": round(self.tolerances[0], 6),
                "angle": round(self.tolerances[1], 6),
            }
        return out


def read_kinematics(path: Path) -> CadKinematics:
    """The mechanism of the first Assembly in ``path``.

    Raises:
        ModelError: the file cannot be read, a joint cannot be, or no part is grounded.
    """
    assembly = FcBuiltinAssembly(path)
    label = Path(path).name
    if assembly.problems:
        raise ModelError(assembly.problems)
    notes: list[str] = list(assembly.files.warnings) + assembly.unplaced
    if assembly.others:
        notes.append(f"{label} holds more assemblies; read the first, not {assembly.others}")
    # deactivated joints are kept: FreeCAD users deactivate joints to drag parts around
    lower_pairs = [j for j in assembly.joints if j.type in JOINT_TYPE]
    deactivated = [j.label for j in lower_pairs if not j.activated]
    if deactivated:
        notes.append(
            f"{len(deactivated)} joint{'s' * (len(deactivated) > 1)} deactivated in FreeCAD "
            f"(to drag parts?) kept as their type: {', '.join(deactivated)}"
        )
    gearing = [j for j in assembly.joints if j.activated and j.type in COUPLINGS]
    taken = {*lower_pairs, *gearing}
    skipped = [j for j in assembly.joints if j not in taken]
    ground = next((g for g in assembly.grounded if g in assembly.parts), None)
    if ground is None:
        raise ModelError(
            [
                Problem(
                    label, "", "no grounded part (GroundedJoint): FreeCAD does not solve it either"
                )
            ]
        )
    # every other grounded part is held to the ground where it was saved (FreeCAD grounds each)
    for part in dict.fromkeys(g for g in assembly.grounded if g in assembly.parts and g != ground):
        lower_pairs.append(_fixed_in_place(assembly, ground, part, "grounded"))
        notes.append(
            f"{assembly.document.objects[part].label} is grounded in FreeCAD too: fixed to "
            f"{assembly.document.objects[ground].label} where it was saved"
        )
    # a part (or group of parts) no joint ties to the ground stays where it was saved
    neighbours = _neighbours(lower_pairs)
    reached = _component(ground, neighbours, set())
    for part in assembly.parts:
        if part not in reached:
            lower_pairs.append(_fixed_in_place(assembly, ground, part))
            notes.append(
                f"no joint connects {assembly.document.objects[part].label} to the ground: "
                f"fixed where it was saved (give it its joint)"
            )
            _component(part, neighbours, reached)
    tree = _spanning_tree(lower_pairs, ground)
    number = {ground: 1}
    # breadth-first along the CAD's joints: parents numbered before children; then the parts
    # fixed in place, so that they come last
    along = _neighbours([joint for joint in tree if joint.name])
    for start in [ground] + [j.second.part for j in tree if not j.name]:
        number.setdefault(start, len(number) + 1)
        queue = deque([start])
        while queue:
            for other in along.get(queue.popleft(), []):
                if other not in number:
                    number[other] = len(number) + 1
                    queue.append(other)
    pairs: list[Pair] = []
    seen: set[tuple[int, ...]] = set()
    for joint in lower_pairs:
        a, b = joint.first.part, joint.second.part
        if a == b:
            skipped.append(joint)
            notes.append(
                f"joint {joint.label} has both its references on "
                f"{assembly.document.objects[a].label}: it joins nothing, left out"
            )
            continue
        if a not in number or b not in number:
            continue
        key = tuple(sorted((number[a], number[b])))
        if key in seen:
            k = next(n for n, p in enumerate(pairs) if (p.i, p.j) == key)
            merged = _merged(pairs[k].joint, joint)
            if merged is None:
                skipped.append(joint)
                notes.append(
                    f"joint {joint.label} joins the same two parts as {pairs[k].joint.label}, "
                    f"and what they allow together is no one joint: left out"
                )
                continue
            notes.append(
                f"joints {pairs[k].joint.label} and {joint.label} both join "
                f"{assembly.document.objects[a].label} and {assembly.document.objects[b].label}: "
                f"together they allow one {JOINT_TYPE[merged.type]} joint, drafted as such"
            )
            tree = [merged if t is pairs[k].joint else t for t in tree]
            pairs[k] = _pair(merged, number)
            continue
        seen.add(key)
        pairs.append(_pair(joint, number))
    pairs.sort(key=lambda p: (p.i, p.j))
    parts = {n: part for part, n in number.items()}
    labels = unique([identifier(assembly.document.objects[parts[n]].label) for n in sorted(parts)])
    in_tree = set(tree)
    cuts = [p for p in pairs if p.joint not in in_tree]
    tree_pairs = [p for p in pairs if p.joint in in_tree]
    substructures = _substructures(cuts, tree_pairs)
    # what the loops solve: every variable of their joints but the proposed inputs
    passive = {f"q_{key.replace('-', '_')}" for _, keys, _ in substructures for key in keys} - {
        proposed for _, _, proposed in substructures
    }
    edges = []
    for joint in gearing:
        edge, why = _coupling(joint, tree_pairs, number)
        if edge is None:
            skipped.append(joint)
            notes.append(f"FreeCAD {joint.type} {joint.label} not imported: {why}")
        else:
            edges.append((joint, edge))
    couplings = _tied(edges, passive, skipped, notes)
    return CadKinematics(
        assembly,
        parts,
        labels,
        pairs,
        tree,
        substructures,
        couplings,
        skipped,
        _tolerances(pairs),
        notes,
    )


# Which joints the spanning tree takes first: a loop is cut where a closing joint is easiest for
# the solvers and every format (MJCF closes only revolute, spherical and fixed cut joints).
TREE_PREFERENCE = {"fixed": 0, "prismatic": 1, "cylindrical": 2, "revolute": 3, "spherical": 4}


def _merged(first: FcJoint, second: FcJoint) -> FcJoint | None:
    """One joint for two between the same parts: what both allow (a PCB on two parallel pins
    slides along them), its JCS on the axis of that motion; None when that is no joint."""
    pose = second.first.pose if second.first.part == first.first.part else second.second.pose
    found = common(JOINT_TYPE[first.type], first.first.pose, JOINT_TYPE[second.type], pose)
    if found is None:
        return None
    kind, T = found
    freecad = next(name for name, k in JOINT_TYPE.items() if k == kind)
    return dataclasses.replace(
        first,
        label=f"{first.label}+{second.label}",
        type=freecad,
        first=dataclasses.replace(first.first, pose=T),
        second=dataclasses.replace(first.second, pose=T),
        angle_limits=(None, None),
        length_limits=(None, None),
    )


def _neighbours(joints: list[FcJoint]) -> dict[str, list[str]]:
    """Each part -> the parts a joint ties it to, in the joints' order."""
    out: dict[str, list[str]] = {}
    for joint in joints:
        a, b = joint.first.part, joint.second.part
        out.setdefault(a, []).append(b)
        out.setdefault(b, []).append(a)
    return out


def _component(start: str, neighbours: dict[str, list[str]], reached: set[str]) -> set[str]:
    """``reached`` with every part joined to ``start`` added (breadth-first)."""
    reached.add(start)
    queue = deque([start])
    while queue:
        for other in neighbours.get(queue.popleft(), []):
            if other not in reached:
                reached.add(other)
                queue.append(other)
    return reached


def _fixed_in_place(
    assembly: FcBuiltinAssembly, ground: str, part: str, why: str = "unjoined"
) -> FcJoint:
    """A fixed joint holding ``part`` to the ground at its saved pose (not a joint of the CAD:
    the part is ``unjoined`` or ``grounded`` too)."""
    pose = assembly.pose(part)
    label = f"{why}_{assembly.document.objects[part].label}"
    return FcJoint(
        "",
        label,
        "Fixed",
        Connector(ground, pose, ""),
        Connector(part, pose, ""),
        True,
        (None, None),
        (None, None),
        0.0,
        0.0,
    )


def _spanning_tree(joints: list[FcJoint], ground: str) -> list[FcJoint]:
    """The tree joints: slides and cylinders before pins (so loops are cut at pins or balls),
    of each kind those on the ground first (a loop's inputs are tree joints, and the driven
    ones usually sit on the ground: a five-bar keeps both its cranks), each joining a part not
    yet joined to the ground's component (Kruskal's rule)."""
    root: dict[str, str] = {}

    def find(part: str) -> str:
        while root.get(part, part) != part:
            root[part] = root.get(root[part], root[part])  # path halving: near-constant finds
            part = root[part]
        return part

    tree = []
    order = sorted(
        joints,
        key=lambda j: (
            TREE_PREFERENCE[JOINT_TYPE[j.type]],
            ground not in (j.first.part, j.second.part),
        ),
    )
    for joint in order:
        a, b = find(joint.first.part), find(joint.second.part)
        if a != b:
            root[a] = b
            tree.append(joint)
    return [j for j in tree if find(j.first.part) == find(ground)]


def _pair(joint: FcJoint, number: dict[str, int]) -> Pair:
    """The joint's two frames, parent side first, and its limits in terms of q."""
    first_on_parent = number[joint.first.part] < number[joint.second.part]
    on_i, on_j = (joint.first, joint.second) if first_on_parent else (joint.second, joint.first)
    i, j = number[on_i.part], number[on_j.part]
    F_i, F_j = on_i.pose.copy(), on_j.pose.copy()
    kind = JOINT_TYPE[joint.type]
    if kind in ("fixed", "spherical"):
        F_j = F_i.copy()  # no axis: the two frames are one at the saved pose
    else:
        if F_i[:3, 2] @ F_j[:3, 2] < 0:
            F_j = F_j @ FLIP
        if kind in ("prismatic", "cylindrical"):
            slide = np.eye(4)
            slide[2, 3] = (F_i[:3, 3] - F_j[:3, 3]) @ F_j[:3, 2]
            F_j = F_j @ slide
    I, J = joint.first.pose, joint.second.pose  # FreeCAD's limits: J relative to I
    axis = F_i[:3, 2]
    sign = 1.0 if first_on_parent else -float(np.sign(I[:3, 2] @ axis))
    limits, note = None, ""
    if kind == "revolute":
        zero = math.degrees(math.atan2(J[:3, 0] @ I[:3, 1], J[:3, 0] @ I[:3, 0]))
        limits, note = _shifted(joint.angle_limits, zero, sign, "deg")
    elif kind == "prismatic":
        zero = float((J[:3, 3] - I[:3, 3]) @ I[:3, 2])
        limits, note = _shifted(joint.length_limits, zero, sign, "mm")
    if not joint.activated:
        note = "; ".join(n for n in (note, f"deactivated in FreeCAD: kept as {kind}") if n)
    return Pair(joint, i, j, F_i, F_j, limits, note)


def _shifted(
    limits: tuple[float | None, float | None], zero: float, sign: float, unit: str
) -> tuple[tuple[float, float] | None, str]:
    """FreeCAD's limits (of its own angle or length, ``zero`` at the saved pose) in terms of
    q, which is 0 at the saved pose and moves the child: FreeCAD value = zero + sign * q."""
    low, high = limits
    if low is None and high is None:
        return None, ""
    if low is None or high is None:
        return None, f"FreeCAD limits only one end ({low}..{high} {unit}): not imported"
    a, b = sorted(((low - zero) / sign, (high - zero) / sign))
    return (round(a, 9), round(b, 9)), ""


def _substructures(cuts: list[Pair], tree: list[Pair]) -> list[tuple[str, list[str], str]]:
    """One substructure per group of loops sharing joints: (name, joint keys, proposed input)."""
    parent = {p.j: p for p in tree}
    loops = []
    for cut in cuts:

        def up(link: int) -> list[Pair]:
            path = []
            while link in parent:
                path.append(parent[link])
                link = parent[link].i
            return path

        a, b = up(cut.i), up(cut.j)
        common = set(a) & set(b)
        loops.append({p for p in a + b if p not in common} | {cut})
    groups: list[set[Pair]] = []
    for loop in loops:
        merged = [g for g in groups if g & loop]
        groups = [g for g in groups if not g & loop] + [loop.union(*merged)]
    out = []
    for n, group in enumerate(groups, start=1):
        keys = sorted((p.i, p.j) for p in group)
        # a pin nearest the ground drives best (a crank turns fully); else a slide
        kinds = {p: JOINT_TYPE[p.joint.type] for p in group if p not in cuts}
        movable = [p for p, k in kinds.items() if k == "revolute"] or [
            p for p, k in kinds.items() if k == "prismatic"
        ]
        first = min(movable or list(kinds), key=lambda p: (p.i, p.j))
        out.append((f"loop_{n}", [f"{i}-{j}" for i, j in keys], f"q_{first.i}_{first.j}"))
    return out


@dataclass(frozen=True)
class Tie:
    """A FreeCAD coupling between two joint variables: follower = factor · leader (model
    units: deg, mm), as a spec entry of its own form and its comment."""

    leader: str
    follower: str
    factor: float
    body: dict[str, object]
    remark: str


def _coupling(joint: FcJoint, tree: list[Pair], number: dict[str, int]) -> tuple[Tie | None, str]:
    """A FreeCAD coupling as a tie of two joint variables, or why it cannot be one.

    Each part turns by the nearest joint above it that moves (a gear fixed to its shaft turns
    with the shaft's pin), and both must hang from one carrier, a link or parts fixed to each
    other.  FreeCAD ties the turns of the two JCSs about their z axes (Gears: r1·θ1 = -r2·θ2,
    Belt: the same sense); a joint variable turns its part about the joint's z, so each side's
    sign is that of its JCS z on the joint axis.  RackPinion and Screw tie the pin's turn to
    the slide's travel along its JCS z: travel = radius·θ (RackPinion), pitch·θ/2π (Screw)."""
    entering = {p.j: p for p in tree}

    def moving(link: int) -> Pair | None:
        pair = entering.get(link)
        while pair is not None and JOINT_TYPE[pair.joint.type] == "fixed":
            pair = entering.get(pair.i)
        return pair

    def carrier(link: int) -> int:
        while link in entering and JOINT_TYPE[entering[link].joint.type] == "fixed":
            link = entering[link].i
        return link

    sides = []
    for connector in (joint.first, joint.second):
        pair = moving(number.get(connector.part, 0))
        if pair is None:
            return None, f"{connector.part} is not moved by a joint of its own"
        sign = float(np.sign(connector.pose[:3, 2] @ pair.F_i[:3, 2])) or 1.0
        sides.append((pair, JOINT_TYPE[pair.joint.type], sign))
    (a, kind_a, sign_a), (b, kind_b, sign_b) = sides
    if carrier(a.i) != carrier(b.i):
        return None, "its two parts do not turn on one carrier"
    names = [f"q_{p.i}_{p.j}" for p in (a, b)]
    if names[0] == names[1]:
        return None, "its two parts turn by the same joint"
    r1, r2 = joint.distance, joint.distance2
    remark = f"FreeCAD {joint.type} {joint.label}"
    if joint.type in ("Gears", "Belt"):
        if (kind_a, kind_b) != ("revolute", "revolute") or r1 <= 0 or r2 <= 0:
            return None, "gears and belts tie two pins with positive radii"
        ratio = round((-1.0 if joint.type == "Gears" else 1.0) * r1 / r2 * sign_a * sign_b, 12)
        body = {"follower": names[1], "leader": names[0], "ratio": ratio}
        return Tie(names[0], names[1], ratio, body, f"{remark}: radii {r1:g} / {r2:g} mm"), ""
    kinds = {kind_a, kind_b}
    if kinds != {"revolute", "prismatic"} or r1 == 0:
        return None, "racks and screws tie a pin and a slide, with a non-zero radius or pitch"
    pin, slide = (0, 1) if kind_a == "revolute" else (1, 0)
    pitch = 2 * math.pi * r1 if joint.type == "RackPinion" else r1  # mm per turn
    pitch = round(pitch * sides[pin][2] * sides[slide][2], 12)
    body = {"follower": names[slide], "leader": names[pin], "pitch": pitch}
    remark += f": {pitch:g} mm per turn; its sign is PROPOSED, check it"
    return Tie(names[pin], names[slide], pitch / 360.0, body, remark), ""


def _tied(
    edges: list[tuple[FcJoint, Tie]], passive: set[str], skipped: list[FcJoint], notes: list[str]
) -> list[tuple[dict[str, object], str]]:
    """The couplings as spec entries: in each group of variables tied together one leads (the
    one tied most often: a rack that drives four pinions) and every other follows it directly,
    its factor the product along the ties (a variable follows once, never another follower).
    A group with a variable a loop solves is left out (neither side of a coupling may be)."""
    links: dict[str, list[tuple[str, float, Tie]]] = {}
    for _, tie in edges:
        links.setdefault(tie.leader, []).append((tie.follower, tie.factor, tie))
        links.setdefault(tie.follower, []).append((tie.leader, 1.0 / tie.factor, tie))
    out: list[tuple[dict[str, object], str]] = []
    done: set[str] = set()
    for start in links:
        if start in done:
            continue
        group, queue = [start], deque([start])
        done.add(start)
        while queue:
            for other, _, _ in links[queue.popleft()]:
                if other not in done:
                    done.add(other)
                    group.append(other)
                    queue.append(other)
        solved = [v for v in group if v in passive]
        if solved:
            for joint, tie in edges:
                if tie.leader in group:
                    skipped.append(joint)
                    notes.append(
                        f"FreeCAD {joint.type} {joint.label} not imported: it ties "
                        f"{', '.join(solved)}, solved by a loop"
                    )
            continue
        leader = max(group, key=lambda v: len(links[v]))
        factor = {leader: 1.0}
        queue = deque([leader])
        while queue:
            here = queue.popleft()
            for other, step, tie in links[here]:
                if other in factor:
                    continue
                factor[other] = factor[here] * step
                queue.append(other)
                if here == leader and tie.leader == leader:  # tied directly: its own form
                    out.append((tie.body, tie.remark))
                else:
                    body = {"follower": other, "leader": leader, "ratio": round(factor[other], 12)}
                    out.append((body, f"{tie.remark}; through the ties to {leader}"))
    return out


def _tolerances(pairs: list[Pair]) -> tuple[float, float] | None:
    """Tolerances (mm, deg) that the CAD's frame pairs meet, when the defaults are too tight."""
    gap = max((float(np.linalg.norm(p.F_i[:3, 3] - p.F_j[:3, 3])) for p in pairs), default=0.0)
    angle = max(
        (math.degrees(math.acos(min(1.0, float(p.F_i[:3, 2] @ p.F_j[:3, 2])))) for p in pairs),
        default=0.0,
    )
    if gap <= DEFAULT_POSITION and angle <= DEFAULT_ANGLE:
        return None
    return max(DEFAULT_POSITION, 1.1 * gap), max(DEFAULT_ANGLE, 1.1 * angle)
