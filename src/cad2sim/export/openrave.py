"""OpenRAVE XML robot (the paper's main output), written to the rules of openrave-format.md.

One ``<Robot>`` holding one ``<KinBody>``: every ``<Body>`` (links root first in tree order, then
the massless bodies inside multi-axis joints, then frames of interest) before any ``<Joint>``;
meters; each body's pose at the zero configuration as one ``<Translation>`` and one
``<RotationMat>``; always ``<Mass type="custom">``; ``<Geom type="trimesh">`` with the mesh
converted to the body frame in meters.  Joints are hinges and sliders with both bodies,
``<offsetfrom>`` the child and an explicit ``<axis>`` and ``<anchor>`` in the child frame, so the
joint value is cad2sim's coordinate and zero is the CAD pose.  Fixed joints and frames of interest
use OpenRAVE's static idiom (``enable="false"``, limits 0 0).  Closed loops: the spanning tree,
passive joints ``enable="false"`` with ``mimic_pos``/``mimic_vel`` (exact where linear, fitted
otherwise, with the fit's error reported), the cut joint replaced by ``<adjacent>``.  End-effector
frames become ``<Manipulator>``s.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.export.assets import LinkInertial, placeholder
from cad2sim.export.notes import Notes
from cad2sim.export.structure import EngineJoint, engine_joint_names
from cad2sim.export.xml import element, number, numbers, own_scale, write
from cad2sim.ground.transforms import Array

if TYPE_CHECKING:
    from cad2sim.export.plan import ExportPlan


def write_openrave(plan: ExportPlan, folder: Path, notes: Notes) -> Path:
    model, structure = plan.model, plan.structure
    robot = element(None, "Robot", name=model.name)
    body_node = element(robot, "KinBody", name=model.name)
    effectors = {e.frame: e for e in model.end_effectors}
    for body in structure.bodies:
        node = element(body_node, "Body", name=body.name, type="dynamic")
        _pose(node, body.T_world_body)
        assets = plan.assets[body.name]
        if assets.mesh is not None:
            geom = element(node, "Geom", type="trimesh")
            element(geom, "Render", assets.mesh)
            element(geom, "Data", assets.mesh)
        _mass(node, assets.inertial)
    frames = [f for f in structure.frames if f.name not in effectors]
    for frame in frames:  # frames of interest as dummy bodies, so that none is lost
        node = element(body_node, "Body", name=frame.name, type="dynamic")
        _pose(node, structure.body(frame.body).T_world_body @ frame.T_body_frame)
        _mass(node, placeholder())
    equations, unexpressed = plan.followers
    notes.inexpressible += unexpressed
    unfollowed: list[str] = []  # passive joints without an equation
    engine_name = engine_joint_names(structure)
    for joint in structure.joints:
        _joint(body_node, joint, equations, engine_name, notes, unfollowed)
    if unfollowed:
        notes.inexpressible.append(
            f"passive joint{'s' * (len(unfollowed) > 1)} {', '.join(unfollowed)} "
            f"{'have' if len(unfollowed) > 1 else 'has'} no equation, so OpenRAVE will not "
            f"keep {'their loops' if len(unfollowed) > 1 else 'its loop'} closed"
        )
    for frame in frames:
        node = element(body_node, "Joint", name=f"{frame.name}_fixed", type="hinge", enable="false")
        element(node, "Body", frame.body)
        element(node, "Body", frame.name)
        element(node, "offsetfrom", frame.name)
        element(node, "axis", "0 0 1")
        element(node, "anchor", "0 0 0")
        element(node, "limitsrad", "0 0")
    for cut in structure.cuts:
        element(body_node, "adjacent", f"{cut.body_a} {cut.body_b}")
    for name, effector in effectors.items():
        frame = next(f for f in structure.frames if f.name == name)
        manipulator = element(robot, "Manipulator", name=name)
        element(manipulator, "base", model.link[effector.base].name)
        element(manipulator, "effector", frame.body)
        _pose(manipulator, frame.T_body_frame)
        element(manipulator, "direction", numbers(effector.direction))
    path = folder / f"{model.name}.robot.xml"
    write(robot, path)
    return path


def _joint(
    parent: ET.Element,
    joint: EngineJoint,
    equations: dict,
    engine_name: dict[str, str],
    notes: Notes,
    unfollowed: list[str],
) -> None:
    kind = "slider" if joint.kind == "prismatic" else "hinge"
    attributes = {"name": joint.name, "type": kind}
    limits = joint.limits
    if joint.kind == "fixed":
        attributes["enable"] = "false"
        limits = (0.0, 0.0)
    elif joint.mimics is not None:  # a screw's slide follows its hinge, a follower its leader
        off = joint.mimic_offset
        offset = f"{'+' if off > 0 else '-'}{number(abs(off))}" if off else ""
        attributes.update(
            enable="false",
            mimic_pos=f"{number(joint.mimic_factor)}*{joint.mimics}{offset}",
            mimic_vel=f"|{joint.mimics} {number(joint.mimic_factor)}",
        )
        limits = None
    elif joint.passive:
        attributes["enable"] = "false"
        follower = equations.get(joint.variable)
        if follower is not None:
            leader = engine_name[follower.input]
            attributes["mimic_pos"] = follower.position.format(u=leader)
            attributes["mimic_vel"] = f"|{leader} {follower.velocity.format(u=leader)}"
            if not follower.exact:
                notes.warnings.append(
                    f"passive joint {joint.name} follows {leader} by a fitted "
                    f"expression, largest error {follower.error:.2g} "
                    f"{'m' if joint.kind == 'prismatic' else 'rad'} over "
                    f"{follower.range[0]:.4g}..{follower.range[1]:.4g}"
                )
        else:
            unfollowed.append(joint.name)
    if joint.continuous:
        attributes["circular"] = "true"
        limits = None
    node = element(parent, "Joint", **attributes)
    element(node, "Body", joint.parent)
    element(node, "Body", joint.child)
    element(node, "offsetfrom", joint.child)
    element(node, "axis", numbers(joint.axis))
    if kind == "hinge":
        element(node, "anchor", "0 0 0")
    if limits is not None:
        element(node, "limitsrad" if kind == "hinge" else "limits", numbers(limits))
    if joint.velocity is not None:
        element(node, "maxvel", number(joint.velocity))
    if joint.effort is not None:
        element(node, "maxtorque", number(joint.effort))


def _pose(node: ET.Element, T: Array) -> None:
    element(node, "Translation", numbers(T[:3, 3]))
    element(node, "RotationMat", numbers(T[:3, :3].ravel()))


def _mass(node: ET.Element, inertial: LinkInertial) -> None:
    mass = element(node, "Mass", type="custom")
    element(mass, "total", number(inertial.mass, inertial.mass))
    element(mass, "com", numbers(inertial.com))
    tensor = np.asarray(inertial.inertia).ravel()
    element(mass, "inertia", numbers(tensor, own_scale(tensor)))
