"""SDFormat 1.9 (Gazebo, Drake): links at their poses in the model frame, joints at their child
link's origin with axes in the joint frame, frames of interest as ``<frame>``.

Closed loops: SDFormat describes a kinematic graph, so each cut joint is written as a regular
``<joint>`` closing its loop.  Gazebo Classic (ODE) and Gazebo Sim (DART) simulate such loops;
Drake's MultibodyPlant only takes trees and rejects them (cad2sim's verify loads the file in Drake
without the loop-closing joints, and checks the closure from the poses).  A screw's slide is a
``<mimic>`` of its hinge (SDFormat 1.11 semantics, ignored by older readers).  Links without
dynamics and the massless links inside multi-axis joints get the placeholder inertial: SDFormat
would otherwise give them 1 kg.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.export.assets import LinkInertial
from cad2sim.export.notes import Notes
from cad2sim.export.structure import UNLIMITED_SLIDE
from cad2sim.export.xml import element, number, numbers, own_scale, write
from cad2sim.ground.transforms import Array, invert, rpy

if TYPE_CHECKING:
    from cad2sim.export.plan import ExportPlan

CUT_PREFIX = "cut_"  # names of the loop-closing joints: cut_J_3_4


def write_sdf(plan: ExportPlan, folder: Path, notes: Notes) -> Path:
    model, structure = plan.model, plan.structure
    root = element(None, "sdf", version="1.9")
    node = element(root, "model", name=model.name)
    for body in structure.bodies:
        link = element(node, "link", name=body.name)
        element(link, "pose", _pose(body.T_world_body))
        assets = plan.assets[body.name]
        _inertial(link, assets.inertial)
        if assets.mesh is not None:
            for tag in ("visual", "collision"):
                geometry = element(element(link, tag, name=tag), "geometry")
                element(element(geometry, "mesh"), "uri", assets.mesh)
    for joint in structure.joints:
        kind = "continuous" if joint.continuous else joint.kind
        j = element(node, "joint", name=joint.name, type=kind)
        element(j, "parent", joint.parent)
        element(j, "child", joint.child)
        if joint.kind == "fixed":
            continue
        axis = element(j, "axis")
        element(axis, "xyz", numbers(joint.axis))
        limit = element(axis, "limit")
        lower, upper = joint.limits or (
            (-np.inf, np.inf) if kind == "continuous" else (-UNLIMITED_SLIDE, UNLIMITED_SLIDE)
        )
        if kind != "continuous":
            element(limit, "lower", number(lower))
            element(limit, "upper", number(upper))
        if joint.effort is not None:
            element(limit, "effort", number(joint.effort))
        if joint.velocity is not None:
            element(limit, "velocity", number(joint.velocity))
        if joint.mimics is not None:
            mimic = element(axis, "mimic", joint=joint.mimics)
            element(mimic, "multiplier", number(joint.mimic_factor))
            element(mimic, "offset", number(joint.mimic_offset))
    for cut in structure.cuts:
        _cut_joint(
            node,
            cut.name,
            cut.joint.type,
            cut.body_a,
            cut.body_b,
            invert(structure.body(cut.body_b).T_world_body)
            @ structure.body(cut.body_a).T_world_body
            @ cut.T_a_frame,
            notes,
        )
    for frame in structure.frames:
        f = element(node, "frame", name=frame.name, attached_to=frame.body)
        element(f, "pose", _pose(frame.T_body_frame), relative_to=frame.body)
    path = folder / f"{model.name}.sdf"
    write(root, path)
    return path


def _cut_joint(
    node: ET.Element,
    name: str,
    kind: str,
    body_a: str,
    body_b: str,
    T_b_frame_a: Array,
    notes: Notes,
) -> None:
    """The loop-closing joint, placed at the cut joint's anchor in the child (body b) frame."""
    types = {
        "revolute": "revolute",
        "prismatic": "prismatic",
        "spherical": "ball",
        "fixed": "fixed",
    }
    if kind not in types:
        notes.warnings.append(
            f"cut joint {name} ({kind}) has no SDFormat joint type; its loop is left open"
        )
        return
    j = element(node, "joint", name=f"{CUT_PREFIX}{name}", type=types[kind])
    element(j, "parent", body_a)
    element(j, "child", body_b)
    element(j, "pose", _pose(T_b_frame_a), relative_to=body_b)
    if kind in ("revolute", "prismatic"):
        axis = element(j, "axis")
        element(axis, "xyz", "0 0 1")  # the joint frame's z: the cut joint's axis


def _inertial(link: ET.Element, inertial: LinkInertial) -> None:
    node = element(link, "inertial")
    element(node, "pose", numbers([*inertial.com, 0, 0, 0]))
    element(node, "mass", number(inertial.mass, inertial.mass))
    I = inertial.inertia
    scale = own_scale(I.ravel())
    tensor = element(node, "inertia")
    for tag, value in (
        ("ixx", I[0, 0]),
        ("ixy", I[0, 1]),
        ("ixz", I[0, 2]),
        ("iyy", I[1, 1]),
        ("iyz", I[1, 2]),
        ("izz", I[2, 2]),
    ):
        element(tensor, tag, number(value, scale))


def _pose(T: Array) -> str:
    return numbers([*T[:3, 3], *rpy(T[:3, :3])])
