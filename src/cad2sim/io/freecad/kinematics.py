"""A FreeCAD 1.0 built-in Assembly as a mechanism: links, two-frame joints, loops, couplings.

FreeCAD's joints already are two-frame joints: each holds a joint coordinate system (JCS) on
each of its two parts, z along the axis. The grounded part is link 1; the other parts are
numbered breadth-first along a spanning tree (T-compatible) that takes slides and cylinders
first, so that loops are cut at pins; each group of loops becomes a substructure (its inputs are
proposed by the draft, :mod:`cad2sim.imports.loop_inputs`). ``F_i_j_i`` is the JCS on link i;
``F_i_j_j`` the JCS on link j, turned 180° about x where its z axis points the other way
(FreeCAD allows both) and, for slides, moved along z onto ``F_i_j_i``'s origin, so that the
saved pose is the zero configuration. Gears, belts, racks and screws between two parts' joints
become couplings (:mod:`cad2sim.io.freecad.couplings`); two joints between the same parts become
the one joint both allow (:mod:`cad2sim.io.freecad.joint_intersection`). ``import-freecad``
writes this as a draft model folder; ``cad: {file: ..., joints: from-cad}`` reads it at every load
(:mod:`cad2sim.io.freecad.live`). Lengths in mm, angles in deg, as FreeCAD stores them.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.transforms import Array
from cad2sim.io.cad_names import identifier, unique
from cad2sim.io.freecad.assembly import (
    COUPLINGS,
    JOINT_TYPE,
    Connector,
    FcBuiltinAssembly,
    FcJoint,
    Pair,
)
from cad2sim.io.freecad.couplings import couplings_of
from cad2sim.io.freecad.joint_intersection import common
from cad2sim.io.freecad.links import FcAssembly

FLIP = np.diag([1.0, -1.0, -1.0, 1.0])  # 180° about x: z (and y) reversed
DEFAULT_POSITION, DEFAULT_ANGLE = 0.01, 0.01  # mm, deg: the spec's default tolerances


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


def read_kinematics(source: Path | FcAssembly) -> CadKinematics:
    """The mechanism of the first Assembly in ``source`` (a file, or its documents read).

    Raises:
        ModelError: the file cannot be read, a joint cannot be, or no part is grounded.
    """
    assembly = FcBuiltinAssembly(source)
    label = assembly.path.name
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
    couplings = couplings_of(gearing, tree_pairs, number, passive, skipped, notes)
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
