"""The mechanism as an exporter sees it: bodies and one-axis joints, shared by every format.

Simulation formats know revolute and prismatic joints about one axis.  Every cad2sim joint is a
product of elementary motions (model/joints.py), so it is written as a chain of one-axis joints
through massless intermediate bodies — a spherical joint as three hinges z, y, x about its anchor,
a planar one as two sliders and a hinge, a cylindrical one as a hinge and a slider — and each
engine joint's value is exactly one cad2sim variable.  A screw joint is a hinge plus a slider that
mimics it (lead / 2π).

Body frames: each link's frame is its body frame (:mod:`cad2sim.model.graph`: the entering
joint frame ``F_i_j_j`` at the zero configuration, the CAD origin for the base), so every joint
axis is a coordinate axis of its child body and the zero configuration of every engine is the
CAD's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal

import numpy as np

from cad2sim.export.names import ExportNames, export_names
from cad2sim.ground.transforms import Array, identity, invert
from cad2sim.model.graph import BASE, body_pose
from cad2sim.model.model import Joint, Model
from cad2sim.model.naming import InterestFrameName, JointKey, parse_frame_name

if TYPE_CHECKING:
    from cad2sim.mechanism import Mechanism

AXES = ("x", "y", "z")
UNLIMITED_SLIDE = 1000.0  # m: for formats that need limits on a slider whose spec gives none


@dataclass(frozen=True)
class Body:
    """A rigid body of the export: a link, or a massless intermediate body of a joint chain."""

    name: str
    link: int | None  # the model link, None for intermediate bodies
    parent: str | None
    T_world_body: Array  # at the zero configuration, m


@dataclass(frozen=True)
class EngineJoint:
    """One-axis joint: the child's frame is parent · origin · motion(value · multiplier)."""

    name: str
    kind: Literal["revolute", "prismatic", "fixed"]
    parent: str
    child: str
    origin: Array  # T_parent_child at the zero configuration
    axis: Array  # unit vector in the child frame (a coordinate axis)
    variable: str | None  # cad2sim variable this joint's value equals (times multiplier)
    key: JointKey
    multiplier: float = 1.0
    mimics: str | None = None  # the engine joint this one follows (screw slides, couplings)
    mimic_factor: float = 1.0  # value = mimic_factor · the followed joint's value + mimic_offset
    mimic_offset: float = 0.0
    limits: tuple[float, float] | None = None
    velocity: float | None = None
    effort: float | None = None
    passive: bool = False  # a passive variable of a closed loop

    @property
    def continuous(self) -> bool:
        """A hinge that turns without limits: URDF's and SDFormat's ``continuous``, OpenRAVE's
        ``circular``; a screw's slide never is one."""
        unlimited = self.limits is None or not all(math.isfinite(v) for v in self.limits)
        return self.kind == "revolute" and unlimited


@dataclass(frozen=True)
class InterestFrame:
    name: str
    body: str
    T_body_frame: Array


@dataclass(frozen=True)
class CutJoint:
    """A loop-closing joint: where its two frames sit in their bodies."""

    name: str  # exported name
    joint: Joint
    body_a: str
    body_b: str
    T_a_frame: Array  # F_a_b_a in body a
    T_b_frame: Array  # F_a_b_b in body b


@dataclass
class Structure:
    names: ExportNames
    bodies: list[Body] = field(default_factory=list)
    joints: list[EngineJoint] = field(default_factory=list)
    frames: list[InterestFrame] = field(default_factory=list)
    cuts: list[CutJoint] = field(default_factory=list)

    def body(self, name: str) -> Body:
        return next(b for b in self.bodies if b.name == name)

    def children(self, name: str) -> list[EngineJoint]:
        return [j for j in self.joints if j.parent == name]


def engine_joint_names(structure: Structure) -> dict[str, str]:
    """Variable -> the engine joint carrying it (a screw's hinge, not its slide)."""
    out: dict[str, str] = {}
    for joint in structure.joints:
        if joint.variable is not None:
            out.setdefault(joint.variable, joint.name)
    return out


def _couple(out: Structure, model: Model) -> None:
    """Each coupling's follower joint mimics its leader's: value_f = factor · value_l + offset
    (engine values are the variables times their multipliers)."""
    for c in model.couplings:
        joints = {j.variable: k for k, j in enumerate(out.joints) if j.mimics is None}
        follower, leader = out.joints[joints[c.follower]], out.joints[joints[c.leader]]
        factor = c.ratio * follower.multiplier / leader.multiplier
        offset = c.offset * follower.multiplier
        limits = follower.limits
        if limits is None and leader.limits is not None:  # where the leader takes it
            ends = [factor * value + offset for value in leader.limits]
            limits = (min(ends), max(ends))
        out.joints[joints[c.follower]] = dataclasses.replace(
            follower, mimics=leader.name, mimic_factor=factor, mimic_offset=offset, limits=limits
        )


def build_structure(mech: Mechanism) -> Structure:
    """Bodies, one-axis joints, frames of interest and cut joints of a mechanism, in tree order."""
    model = mech.model
    names = export_names(model)
    link_name = names.link
    T_world = {link.index: body_pose(model, link.index) for link in model.links}
    passive = {v for s in model.substructures for v in s.passive}
    idle = {v for s in model.substructures for v in s.idle}  # held at zero: written as fixed
    out = Structure(names)
    out.bodies.append(Body(link_name[BASE], BASE, None, T_world[BASE]))
    for i, j in model.tree:
        joint = model.joint[(i, j)]
        origin = invert(T_world[i]) @ T_world[j]
        out.joints += _chain(
            joint,
            names.joint[(i, j)],
            link_name[i],
            link_name[j],
            origin,
            T_world[j],
            passive,
            idle,
            out,
        )
        out.bodies.append(
            Body(link_name[j], j, out.joints[-1].parent if out.joints else None, T_world[j])
        )
    _couple(out, model)
    for frame in model.frames:
        if isinstance(parse_frame_name(frame.name), InterestFrameName):
            out.frames.append(
                InterestFrame(
                    frame.name, link_name[frame.link], invert(T_world[frame.link]) @ frame.pose
                )
            )
    for key in model.cut_joints:
        joint = model.joint[key]
        a, b = key
        out.cuts.append(
            CutJoint(
                names.joint[key],
                joint,
                link_name[a],
                link_name[b],
                invert(T_world[a]) @ model.frame[joint.frame(a)].pose,
                invert(T_world[b]) @ model.frame[joint.frame(b)].pose,
            )
        )
    return out


def _chain(
    joint: Joint,
    joint_name: str,
    parent: str,
    child: str,
    origin: Array,
    T_world_child: Array,
    passive: set[str],
    idle: set[str],
    out: Structure,
) -> list[EngineJoint]:
    """Engine joints from ``parent`` to ``child`` for one cad2sim joint, adding the intermediate
    bodies to ``out``; the first carries the joint's origin, the others sit at identity."""
    motions = joint.motions
    variables = joint.variables
    if not motions:
        return [
            EngineJoint(
                joint_name, "fixed", parent, child, origin, np.array([0.0, 0, 1]), None, joint.key
            )
        ]
    pieces: list[EngineJoint] = []
    previous = parent
    for k, motion in enumerate(motions):
        last = k == len(motions) - 1
        variable = variables[motion.variable]
        first_of_variable = all(m.variable != motion.variable for m in motions[:k])
        name = (
            joint_name
            if len(motions) == 1
            else (
                f"{joint_name}_{motion.variable + 1}"
                if len(variables) > 1
                else (joint_name if first_of_variable else f"{joint_name}_slide")
            )
        )
        body = child if last else f"{child}__{k + 1}"
        if not last:
            out.bodies.append(Body(body, None, previous, T_world_child))
        axis = np.zeros(3)
        axis[motion.axis] = 1.0
        pieces.append(
            EngineJoint(
                name=name,
                kind="fixed"
                if variable.name in idle
                else ("revolute" if motion.kind == "rot" else "prismatic"),
                parent=previous,
                child=body,
                origin=origin if k == 0 else identity(),
                axis=axis,
                variable=None if variable.name in idle else variable.name,
                key=joint.key,
                multiplier=motion.scale,
                mimics=None
                if first_of_variable
                else pieces[[m.variable for m in motions].index(motion.variable)].name,
                mimic_factor=motion.scale,
                limits=joint.limits[motion.variable] if first_of_variable else None,
                velocity=joint.velocity[motion.variable] if first_of_variable else None,
                effort=joint.effort[motion.variable] if first_of_variable else None,
                passive=variable.name in passive,
            )
        )
        previous = body
    return pieces
