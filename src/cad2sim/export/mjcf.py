"""MuJoCo MJCF: the spanning tree as nested bodies, cut joints as equality constraints.

Each link is a ``<body>`` at its frame; a multi-axis joint is several ``<joint>``s in the child
body, applied in order (MuJoCo composes them like cad2sim's elementary motions); a screw's slide
follows its hinge through an ``<equality><joint polycoef>``.  A revolute cut joint becomes two
``<connect>`` constraints on its axis, a spherical one one ``<connect>``, a fixed one a
``<weld>``; the two bodies a cut joint joins are excluded from colliding.  Frames of interest are
``<site>``s.  Inertials are always explicit (``inertiafromgeom="false"``).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.export.notes import Notes
from cad2sim.export.structure import EngineJoint, Structure
from cad2sim.export.xml import element, number, numbers, own_scale, write
from cad2sim.ground.errors import InexpressibleError
from cad2sim.ground.transforms import Array, matrix_to_quat

if TYPE_CHECKING:
    from cad2sim.export.plan import ExportPlan

CONNECT_SPACING = 0.05  # m between the two connect points of a revolute cut joint


def write_mjcf(plan: ExportPlan, folder: Path, notes: Notes) -> Path:
    model, structure = plan.model, plan.structure
    root = element(None, "mujoco", model=model.name)
    element(
        root,
        "compiler",
        angle="radian",
        meshdir="meshes",
        inertiafromgeom="false",
        autolimits="true",
    )
    asset = element(root, "asset")
    world = element(root, "worldbody")
    nodes: dict[str, ET.Element] = {}
    joints_into: dict[str, list[EngineJoint]] = {j.child: [] for j in structure.joints}
    for joint in structure.joints:
        joints_into[joint.child].append(joint)
    link_bodies = [b for b in structure.bodies if b.link is not None]
    for body in link_bodies:
        chain = _joints_from_link(body.name, joints_into, structure)
        parent_link = chain[0].parent if chain else None
        parent = world if parent_link is None else nodes[parent_link]
        origin = chain[0].origin if chain else body.T_world_body
        node = element(
            parent,
            "body",
            name=body.name,
            pos=numbers(origin[:3, 3]),
            quat=numbers(matrix_to_quat(origin[:3, :3])),
        )
        nodes[body.name] = node
        assets = plan.assets[body.name]
        inertial = assets.inertial
        I = inertial.inertia
        element(
            node,
            "inertial",
            pos=numbers(inertial.com),
            mass=number(inertial.mass, inertial.mass),
            fullinertia=numbers(
                [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]], own_scale(I.ravel())
            ),
        )
        for joint in chain:
            if joint.kind == "fixed":
                continue
            attributes = {
                "name": joint.name,
                "type": "hinge" if joint.kind == "revolute" else "slide",
                "axis": numbers(joint.axis),
            }
            if joint.limits is not None:
                attributes["range"] = numbers(joint.limits)
            if joint.effort is not None:
                attributes["actuatorfrcrange"] = numbers([-joint.effort, joint.effort])
            element(node, "joint", **attributes)
        if assets.mesh is not None:
            element(asset, "mesh", name=body.name, file=Path(assets.mesh).name)
            element(node, "geom", type="mesh", mesh=body.name)
        for frame in structure.frames:
            if frame.body == body.name:
                element(
                    node,
                    "site",
                    name=frame.name,
                    pos=numbers(frame.T_body_frame[:3, 3]),
                    quat=numbers(matrix_to_quat(frame.T_body_frame[:3, :3])),
                )
    _equalities(root, structure)
    if len(asset) == 0:
        root.remove(asset)
    path = folder / f"{model.name}.xml"
    write(root, path)
    return path


def _joints_from_link(child: str, joints_into: dict, structure: Structure) -> list:
    """The engine joints from the nearest link body up the chain to ``child`` (intermediate
    bodies of multi-axis joints are merged into the child body)."""
    chain: list[EngineJoint] = []
    body = child
    while body in joints_into:
        joint = joints_into[body][0]
        chain.insert(0, joint)
        if structure.body(joint.parent).link is not None:
            break
        body = joint.parent
    return chain


def _equalities(root: ET.Element, structure: Structure) -> None:
    equality = element(root, "equality")
    contact = element(root, "contact")
    for joint in structure.joints:
        if joint.mimics is not None:  # screw: slide = lead/2π · hinge; couplings
            element(
                equality,
                "joint",
                joint1=joint.name,
                joint2=joint.mimics,
                polycoef=numbers([joint.mimic_offset, joint.mimic_factor, 0, 0, 0]),
            )
    for cut in structure.cuts:
        anchor = cut.T_a_frame[:3, 3]
        axis = cut.T_a_frame[:3, 2]
        kind = cut.joint.type
        if kind == "revolute":
            points: list[Array] = [anchor, anchor + CONNECT_SPACING * axis]
        elif kind == "spherical":
            points = [anchor]
        elif kind == "fixed":
            element(equality, "weld", name=f"{cut.name}_weld", body1=cut.body_a, body2=cut.body_b)
            points = []
        else:
            raise InexpressibleError(
                f"MJCF cannot close cut joint {cut.joint.label} of type {kind}; "
                f"choose a spanning tree whose cut joints are revolute, spherical "
                f"or fixed"
            )
        for k, point in enumerate(points):
            element(
                equality,
                "connect",
                name=f"{cut.name}_{k + 1}",
                body1=cut.body_a,
                body2=cut.body_b,
                anchor=numbers(np.asarray(point)),
            )
        element(contact, "exclude", body1=cut.body_a, body2=cut.body_b)
    for node in (equality, contact):
        if len(node) == 0:
            root.remove(node)
