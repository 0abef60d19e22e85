"""FreeCAD's Gears, Belt, RackPinion and Screw joints as couplings of two joint variables.

Each part turns by the nearest joint above it that moves (a gear fixed to its shaft turns with
the shaft's pin); both parts must hang from one carrier.  Where several couplings tie joints
together (a rack driving four pinions), one joint leads and every other follows it directly.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from cad2sim.io.freecad.assembly import JOINT_TYPE, FcJoint, Pair


def couplings_of(
    gearing: list[FcJoint],
    tree: list[Pair],
    number: dict[str, int],
    passive: set[str],
    skipped: list[FcJoint],
    notes: list[str],
) -> list[tuple[dict[str, object], str]]:
    """The couplings' spec entries and comments; what cannot be one goes to ``skipped``, with
    a note saying why."""
    edges = []
    for joint in gearing:
        edge, why = _coupling(joint, tree, number)
        if edge is None:
            skipped.append(joint)
            notes.append(f"FreeCAD {joint.type} {joint.label} not imported: {why}")
        else:
            edges.append((joint, edge))
    return _tied(edges, passive, skipped, notes)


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
