"""URDF: the spanning tree, for ROS, pinocchio, PyBullet, Isaac.

Links are named after the spec's links, joints ``J_i_j`` (or the spec's names), each joint's value
equals cad2sim's coordinate.  Multi-axis joints become chains through massless links
(``<child>__1``, ...); a screw's slide is a ``<mimic>`` of its hinge, a coupling's follower of
its leader.  URDF is a tree format: a
passive loop variable that is an exact linear function of the input (a parallelogram) becomes a
``<mimic>``; other loops are written open, described in a sidecar ``<name>.loops.yaml``, with a
warning.  Frames of interest are fixed-joint child links named after the frame.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.export.loops_sidecar import write_sidecar
from cad2sim.export.notes import Notes
from cad2sim.export.structure import UNLIMITED_SLIDE, EngineJoint, Structure
from cad2sim.export.xml import element, number, numbers, own_scale, write
from cad2sim.ground.transforms import Array, rpy

if TYPE_CHECKING:
    from cad2sim.export.plan import ExportPlan


def write_urdf(plan: ExportPlan, folder: Path, notes: Notes) -> Path:
    model, structure = plan.model, plan.structure
    robot = element(None, "robot", name=model.name)
    for body in structure.bodies:
        link = element(robot, "link", name=body.name)
        if body.link is None:
            continue  # massless intermediate link of a multi-axis joint
        assets = plan.assets[body.name]
        inertial = assets.inertial
        node = element(link, "inertial")
        _origin(node, _translation(inertial.com))
        element(node, "mass", value=number(inertial.mass, inertial.mass))
        I = inertial.inertia
        scale = own_scale(I.ravel())
        element(
            node,
            "inertia",
            ixx=number(I[0, 0], scale),
            ixy=number(I[0, 1], scale),
            ixz=number(I[0, 2], scale),
            iyy=number(I[1, 1], scale),
            iyz=number(I[1, 2], scale),
            izz=number(I[2, 2], scale),
        )
        if assets.mesh is not None:
            for tag in ("visual", "collision"):
                geometry = element(element(link, tag), "geometry")
                element(geometry, "mesh", filename=assets.mesh)
    followers = plan.linear
    missing_limits = []
    for joint in structure.joints:
        node = element(robot, "joint", name=joint.name, type=_type(joint))
        element(node, "parent", link=joint.parent)
        element(node, "child", link=joint.child)
        _origin(node, joint.origin)
        if joint.kind == "fixed":
            continue
        element(node, "axis", xyz=numbers(joint.axis))
        if _type(joint) != "continuous":
            lower, upper = joint.limits or (-UNLIMITED_SLIDE, UNLIMITED_SLIDE)
            element(
                node,
                "limit",
                lower=number(lower),
                upper=number(upper),
                effort=number(joint.effort or 0.0),
                velocity=number(joint.velocity or 0.0),
            )
            if joint.effort is None or joint.velocity is None:
                missing_limits.append(joint.name)
        mimic = _mimic(joint, structure, followers)
        if mimic is not None:
            leader, factor, offset = mimic
            element(node, "mimic", joint=leader, multiplier=number(factor), offset=number(offset))
    if missing_limits:
        notes.warnings.append(
            f"URDF <limit> needs effort and velocity; written as 0 (unspecified) for "
            f"{', '.join(missing_limits)}"
        )
    for frame in structure.frames:
        element(robot, "link", name=frame.name)
        node = element(robot, "joint", name=f"{frame.name}_fixed", type="fixed")
        element(node, "parent", link=frame.body)
        element(node, "child", link=frame.name)
        _origin(node, frame.T_body_frame)
    open_loops = [s for s in model.substructures if any(v not in followers for v in s.passive)]
    if open_loops:
        write_sidecar(model, structure, folder / f"{model.name}.loops.yaml", open_loops)
        notes.warnings.append(
            f"URDF cannot close loops: {', '.join(s.name for s in open_loops)} written "
            f"open (passive joints as regular joints), described in "
            f"{model.name}.loops.yaml; a plain URDF consumer will not close them"
        )
    path = folder / f"{model.name}.urdf"
    write(robot, path)
    return path


def _type(joint: EngineJoint) -> str:
    return "continuous" if joint.continuous else joint.kind


def _mimic(
    joint: EngineJoint, structure: Structure, followers: dict[str, tuple[str, float]]
) -> tuple[str, float, float] | None:
    if joint.mimics is not None:  # a screw's slide, a coupling's follower
        return joint.mimics, joint.mimic_factor, joint.mimic_offset
    if joint.variable in followers:
        leader, factor = followers[joint.variable]
        leader_joint = next(
            j for j in structure.joints if j.variable == leader and j.mimics is None
        )
        return leader_joint.name, factor, 0.0
    return None


def _translation(p: Array) -> Array:
    T = np.eye(4)
    T[:3, 3] = p
    return T


def _origin(parent: ET.Element, T: Array) -> None:
    element(parent, "origin", xyz=numbers(T[:3, 3]), rpy=numbers(rpy(T[:3, :3])))
