"""The one planner of robot descriptions: any neutral robot record (URDF, MJCF, SDFormat) as a
draft model folder that passes ``check``.

Links are numbered along the tree from the root (parents first, breadth first); each joint gets
its frame pair F_i_j_i = F_i_j_j at its anchor, z turned onto its axis (a negative or skewed axis
exactly: the least rotation taking z onto it), so that the joint variable is the file's, zero
where the file's is.  Where the pair's frame is not the source's link frame, that frame is kept
as the frame of interest ``F_j_<link>``; a massless, shapeless leaf on a fixed joint (a tool or
sensor frame) becomes a frame of interest on its parent instead of a link.  Names follow one
rule (:mod:`cad2sim.io.cad_names`: letters, digits, ``_``; the source's name kept in a comment
where it changed).  Mass properties go to dynamics.yaml (a point mass gets a tiny ball's
inertia; an inertia no rigid body has is left out and said), shapes to one mesh per link, mimic
joints to couplings, joints that close loops to cut joints grouped into substructures.  What the
file holds that a model folder cannot is listed in the ``draft:`` section, never dropped.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import shown_name
from cad2sim.ground.transforms import Array, from_rt, z_onto
from cad2sim.imports.draft import Draft, Entry, MeshMaker, dynamics_entry
from cad2sim.imports.loop_inputs import propose_inputs
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.dynamics import inertia_problem
from cad2sim.io.robots.record import RobotJoint, RobotRecord

MASSLESS = 1e-9  # kg: below this a link carries no mass (a frame's link)
POINT_RADIUS = 1e-6  # m: the ball a point mass is given the inertia of
SI = {"length": "m", "angle": "rad", "mass": "kg"}
MAX_LENGTH = 1e6  # m (and rad for limits): 1000 km, the bound CAD placements have too
MAX_MASS = 1e9  # kg
MAX_INERTIA = 1e12  # kg m^2
MAX_RATE = 1e12  # velocity and effort limits, SI


def plan_robot(record: RobotRecord) -> Draft:
    """The draft model folder of ``record`` (SI, at the record's reference pose).

    Raises:
        ModelError: the joints do not form one tree over the links.
    """
    label = record.label
    children: dict[str, list[RobotJoint]] = {}
    entering: dict[str, RobotJoint] = {}
    problems = _out_of_bounds(record)
    for joint in record.joints:
        children.setdefault(joint.parent, []).append(joint)
        if joint.child in entering:
            problems.append(Problem(label, f"link {shown_name(joint.child)}", "has two parents"))
        entering[joint.child] = joint
    if not record.joints:
        problems.append(
            Problem(label, "", f"has {len(record.links)} link(s) and no joint: no mechanism")
        )
    roots = [name for name in record.links if name not in entering]
    if len(roots) != 1:
        found = ", ".join(shown_name(r) for r in roots[:5]) or "none (a cycle)"
        problems.append(Problem(label, "", f"expected one root link, found {len(roots)}: {found}"))
    if problems:
        raise ModelError(problems)
    ends = {name for cut in record.cuts for name in (cut.parent, cut.child)}
    ends |= {f.link for f in record.frames}
    order, frame_links = [roots[0]], []
    queue = deque([roots[0]])
    while queue:
        for joint in children.get(queue.popleft(), []):
            if _is_frame(record, joint, children, ends):
                frame_links.append(joint.child)
            else:
                order.append(joint.child)
                queue.append(joint.child)
    if len(order) + len(frame_links) != len(record.links):
        raise ModelError([Problem(label, "", "its joints do not connect every link (a cycle)")])
    if len(order) == 1:
        raise ModelError(
            [
                Problem(
                    label,
                    "",
                    "has no link beyond its root but frames (massless, shapeless "
                    "leaves): no mechanism",
                )
            ]
        )
    return _Planner(record, order, frame_links, entering).draft()


class _Planner:
    """One record's draft, built entry by entry."""

    def __init__(
        self,
        record: RobotRecord,
        order: list[str],
        frame_links: list[str],
        entering: dict[str, RobotJoint],
    ):
        self.record = record
        self.order = order
        self.number = {link: k for k, link in enumerate(order, start=1)}
        self.link_name = dict(zip(order, unique([identifier(n) for n in order]), strict=True))
        self.frame_links = frame_links
        self.entering = entering
        joints = [entering[n] for n in order[1:]] + record.cuts
        named = [j.name for j in joints if j.name]
        self.joint_name = dict(zip(named, unique([identifier(n) for n in named]), strict=True))
        self.frames: dict[str, Array] = {}
        self.decide: dict[str, str] = {}
        self.draft_ = Draft(
            identifier(record.name),
            dict(SI),
            [
                f"Imported by cad2sim from {record.label} ({record.format}, robot "
                f"{record.name}), {record.pose}.",
                "Links numbered along the tree; each joint's frame pair at its anchor, z along",
                "its axis; SI units.",
            ],
            [
                Entry(self.number[n], self.link_name[n], _renamed(n, self.link_name[n]))
                for n in order
            ],
            [],
            self.frames,
            notes=record.notes,
            label=record.label,
        )
        self.draft_.link_frames[order[0]] = "F_world"  # the root's frame is the world
        self.draft_.link_names = dict(self.link_name)

    def draft(self) -> Draft:
        draft = self.draft_
        variables = {}
        for name in self.order[1:]:
            joint = self.entering[name]
            self._joint(joint, self.number[joint.parent], self.number[name], tree=True)
            if joint.type != "fixed" and joint.name:
                variables[joint.name] = f"q_{self.number[joint.parent]}_{self.number[name]}"
        for name in self.frame_links:
            joint, pose = self.entering[name], self.record.links[name].pose
            where = joint.frame if pose is None else pose
            self._interest(self.number[joint.parent], name, where, "frame", name)
        for frame in self.record.frames:
            self._interest(self.number[frame.link], frame.name, frame.pose, "site")
        self._couplings(variables)
        self._dynamics_and_meshes()
        if self.record.cuts:
            self._loops()
        for where, what in self.record.decide.items():
            self.decide[where] = what
        draft.decide = self.decide
        links, frames = len(self.order), len(self.frame_links) + len(self.record.frames)
        draft.notes.insert(
            0,
            f"{self.record.label}: {links} links, {links - 1} tree joints, "
            f"{len(self.record.cuts)} loop-closing joints, {frames} frames of interest, "
            f"{len(draft.couplings)} mimic couplings",
        )
        if self.decide:
            draft.notes.append(
                f"{len(self.decide)} things the file holds are listed in the spec's draft: section"
            )
        return draft

    def _joint(self, joint: RobotJoint, i: int, j: int, tree: bool) -> None:
        """The joint's entry and frame pair; for a tree joint, its link's source frame."""
        turn = np.eye(4) if joint.axis is None else from_rt(z_onto(joint.axis), np.zeros(3))
        pose = joint.frame @ turn
        self.frames[f"F_{i}_{j}_{i}"] = self.frames[f"F_{i}_{j}_{j}"] = pose
        body: dict[str, object] = {"type": joint.type}
        limits = joint.limits if joint.type in ("revolute", "prismatic") else None
        if limits is not None and not max(abs(x) for x in limits) <= MAX_LENGTH:
            # ±1e308 or FLT_MAX: how some exporters write "no limit"
            self.decide[f"joints.{i}-{j}"] = (
                f"limits {limits[0]:.3g}..{limits[1]:.3g} (beyond ±{MAX_LENGTH:g}, as files "
                "write 'unlimited'): imported as unlimited"
            )
            limits = None
        if limits is not None:
            body["limits"] = [float(x) for x in limits]
        if joint.type != "fixed":
            if joint.velocity:
                body["velocity"] = float(joint.velocity)
            if joint.effort:
                body["effort"] = float(joint.effort)
        remark = f"{self.record.format} {joint.kind}"
        if joint.name:
            body["name"] = self.joint_name[joint.name]
            remark += f" joint {_renamed(joint.name, self.joint_name[joint.name]) or ''}".rstrip()
            if joint.type != "fixed" and tree:
                self.draft_.joint_keys[joint.name] = f"{i}-{j}"
        self.draft_.joints.append(Entry(f"{i}-{j}", body, remark))
        if not tree:
            return
        link = self.record.links[joint.child]
        if link.pose is None:  # a link the source has no frame of
            return
        self.draft_.link_frames[joint.child] = f"F_{i}_{j}_{j}"
        if not np.allclose(pose, link.pose, rtol=0, atol=1e-12):
            self._interest(j, joint.child, link.pose, "link", joint.child)

    def _interest(
        self, link: int, name: str, pose: Array, prefix: str, source: str | None = None
    ) -> None:
        """A frame of interest ``F_<link>_<name>`` (numbered on a clash); ``source``: the
        source's link whose frame it is."""
        frame = f"F_{link}_{frame_suffix(name, prefix)}"
        while frame in self.frames:
            frame += "_"
        self.frames[frame] = pose
        if source is not None:
            self.draft_.link_frames[source] = frame

    def _couplings(self, variables: dict[str, str]) -> None:
        """Mimic joints as couplings on the joint their mimic chain ends at."""
        by_name = {j.name: j for j in self.record.joints}
        for joint in self.record.joints:
            if joint.mimic is None or joint.name not in variables:
                continue
            leader, factor, offset = joint.mimic
            chain = [joint.name]
            while leader in by_name and by_name[leader].mimic is not None and leader not in chain:
                chain.append(leader)
                next_leader, f, o = by_name[leader].mimic  # type: ignore[misc]
                leader, factor, offset = next_leader, factor * f, factor * o + offset
            if leader in chain:  # a joint that mimics itself, or mimics that go round
                cycle = " -> ".join(shown_name(n) for n in [*chain[chain.index(leader) :], leader])
                self.decide[f"joints.{self.draft_.joint_keys[joint.name]}"] = (
                    f"the file's mimic joints go round ({cycle}): none leads, so this one is "
                    "left free"
                )
                continue
            if leader not in variables:
                self.decide[f"joints.{self.draft_.joint_keys[joint.name]}"] = (
                    f"mimics {shown_name(leader)}, which is not a moving joint: left free"
                )
                continue
            coupling: dict[str, object] = {"follower": variables[joint.name]}
            coupling["leader"] = variables[leader]
            coupling |= {"ratio": factor} | ({"offset": offset} if offset else {})
            self.draft_.couplings.append(
                Entry(None, coupling, f"{self.record.format} mimic {shown_name(joint.name)}")
            )

    def _dynamics_and_meshes(self) -> None:
        collision_only = []
        for name in self.order:
            link, model_name = self.record.links[name], self.link_name[name]
            if link.shapes:
                shapes: list[MeshMaker] = list(link.shapes)
                self.draft_.meshes[model_name] = shapes
            elif link.collision_only:
                collision_only.append(name)
            if link.mass <= MASSLESS or link.com is None or link.inertia is None:
                continue
            inertia = link.inertia
            if not inertia.any():
                # a point mass (a sensor's 0.1 kg): kept, with the inertia of a 1 µm ball, which
                # every engine accepts and no dynamics notices (2/5 m r² = 4e-14 kg m² for 0.1 kg)
                inertia = 0.4 * link.mass * POINT_RADIUS**2 * np.eye(3)
                self.decide[f"dynamics.{model_name}"] = (
                    f"a point mass ({link.mass:g} kg, zero inertia): given the inertia of a "
                    f"{POINT_RADIUS * 1e6:g} µm ball"
                )
            problem = inertia_problem(inertia, "kg*m^2")
            if problem:
                self.decide[f"dynamics.{model_name}"] = (
                    f"not imported: the file's inertia ({link.mass:g} kg) is no rigid body's: "
                    f"{problem}"
                )
                continue
            self.draft_.dynamics[model_name] = dynamics_entry(link.mass, link.com, inertia)
        if collision_only:
            shown = ", ".join(shown_name(n) for n in collision_only[:4])
            self.decide["meshes"] = (
                f"{len(collision_only)} links have collision geometry only "
                f"({shown}{', ...' if len(collision_only) > 4 else ''}): "
                "not imported (exports derive collision from the visual mesh)"
            )

    def _loops(self) -> None:
        """Cut joints closing loops; loops sharing tree joints are one substructure, solved by
        ``auto``, its inputs the file's actuated joints where they are as many as the loop's
        mobility, else proposed by the loop's rank (said in ``draft:``)."""
        parent = {self.number[n]: self.number[self.entering[n].parent] for n in self.order[1:]}
        groups: list[tuple[set[tuple[int, int]], list[tuple[int, int]]]] = []
        for cut in self.record.cuts:
            i, j = sorted((self.number[cut.parent], self.number[cut.child]))
            if i == j or f"{i}-{j}" in {e.key for e in self.draft_.joints}:
                self.decide[f"{self.record.format.lower()} loop {shown_name(cut.name)}"] = (
                    f"closes a loop between links {i} and {j}, which a joint already ties (or "
                    "one link): not imported as a joint"
                )
                continue
            self._joint(cut, i, j, tree=False)
            a, b = _path(parent, i), _path(parent, j)
            loop = (set(a) | set(b)) - (set(a) & set(b))
            merged = [g for g in groups if g[0] & loop]
            for g in merged:
                groups.remove(g)
                loop |= g[0]
            groups.append((loop, [c for g in merged for c in g[1]] + [(i, j)]))
        if not groups:
            return
        draft = self.draft_
        draft.tree = [f"{parent[k]}-{k}" for k in sorted(parent)]
        actuated = {self.draft_.joint_keys.get(name) for name in self.record.actuated}
        kind = {e.key: e.value["type"] for e in draft.joints}
        for n, (loop, cuts) in enumerate(groups):
            keys = [*sorted(loop, key=lambda k: k[1]), *cuts]
            inputs = [
                f"q_{i}_{j}"
                for i, j in keys
                if (i, j) in loop
                and f"{i}-{j}" in actuated
                and kind[f"{i}-{j}"] in ("revolute", "prismatic")
            ]
            sub = {"name": f"loop{n + 1}", "joints": [f"{i}-{j}" for i, j in keys]}
            draft.substructures.append(Entry(None, sub | {"inputs": inputs, "solver": "auto"}))
        actuated_of = {e.value["name"]: list(e.value["inputs"]) for e in draft.substructures}
        choices = propose_inputs(draft.spec(), self.frames, prefer=actuated_of)
        for n, entry in enumerate(draft.substructures):
            choice, given = choices[entry.value["name"]], actuated_of[entry.value["name"]]
            if set(choice.inputs) != set(given):
                self.decide[f"substructures[{n}].inputs"] = (
                    f"PROPOSED {', '.join(choice.inputs)} (the file actuates {len(given)} of the "
                    f"loop's joints; it needs {len(choice.inputs)} inputs)"
                )
            entry.value["inputs"] = list(choice.inputs)
            if choice.idle:  # a rod's spin between two balls: it moves nothing
                entry.value["idle"] = list(choice.idle)
                entry.remarks["idle"] = "spins that move nothing, held at zero"
            entry.value["solver"] = entry.value.pop("solver")


def _out_of_bounds(record: RobotRecord) -> list[Problem]:
    """Values no real robot has, which would turn into inf and NaN downstream (a 1e308 origin,
    mass or limit): one located problem each, whatever the format."""
    out = []

    def check(where: str, what: str, values: object, bound: float, unit: str) -> None:
        array = np.abs(np.asarray(values, dtype=float))
        if array.size and not (np.isfinite(array).all() and array.max() <= bound):
            out.append(
                Problem(
                    record.label,
                    where,
                    f"{what} {array.max():.3g} {unit}: beyond {bound:g} {unit}, which no robot has",
                )
            )

    for link in record.links.values():
        where = f"link {shown_name(link.name)}"
        if link.pose is not None:
            check(where, "placed at", link.pose[:3, 3], MAX_LENGTH, "m")
        check(where, "mass", link.mass, MAX_MASS, "kg")
        if link.inertia is not None:
            check(where, "inertia", link.inertia, MAX_INERTIA, "kg*m^2")
        if link.com is not None:
            check(where, "centre of mass at", link.com, MAX_LENGTH, "m")
    for joint in [*record.joints, *record.cuts]:
        where = f"joint {shown_name(joint.name or joint.child)}"
        check(where, "placed at", joint.frame[:3, 3], MAX_LENGTH, "m")
        for name, value in (("velocity", joint.velocity), ("effort", joint.effort)):
            if value is not None:
                check(where, name, value, MAX_RATE, "SI")
    return out


def _is_frame(
    record: RobotRecord, joint: RobotJoint, children: dict[str, list[RobotJoint]], ends: set[str]
) -> bool:
    """A leaf on a fixed joint with no mass and no geometry, which nothing else names: a
    frame, not a body."""
    link = record.links[joint.child]
    return (
        joint.type == "fixed"
        and link.mass <= MASSLESS
        and not link.shapes
        and not link.collision_only
        and not children.get(joint.child)
        and joint.child not in ends
    )


def _path(parent: dict[int, int], link: int) -> list[tuple[int, int]]:
    """The tree joints from the root to ``link``."""
    out = []
    while link in parent:
        out.append((parent[link], link))
        link = parent[link]
    return out


def _renamed(source: str, name: str) -> str:
    """The source's name in a comment where the model's differs."""
    return "" if source == name else repr(source)
