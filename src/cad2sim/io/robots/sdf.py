"""Read an SDFormat model into the neutral robot record, as Drake parses it.

Drake reads the file (SDFormat's pose semantics — poses relative to named frames, axes expressed
in frames — are its parser's, not a second implementation here), at the default configuration:
every body a link (the world the root), each revolute or prismatic joint at its parent-side
frame with its axis there, its variable Drake's; welds fixed joints; any other joint (a ball, a
universal, a free body Drake floats) welded at its default pose and said.  Meshes are not read
yet (``draft:`` says so).
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import inert
from cad2sim.ground.transforms import Array
from cad2sim.io.cad_names import identifier
from cad2sim.io.robots.record import RobotJoint, RobotLink, RobotRecord
from cad2sim.io.robots.urdf import read_markup

if TYPE_CHECKING:
    from pydrake.multibody.plant import MultibodyPlant

INSTALL = "pip install drake (or 'cad2sim[verify]')"
KIND = {"revolute": "revolute", "prismatic": "prismatic", "weld": "fixed"}


def parsed(path: Path) -> tuple[MultibodyPlant, Any]:
    """The file as Drake's plant (finalized) and its default context.

    Raises:
        ModelError: Drake is not installed, or cannot read the file.
    """
    label = path.name
    try:
        from pydrake.multibody.parsing import Parser
        from pydrake.multibody.plant import MultibodyPlant
    except ImportError:
        raise ModelError([Problem(label, "", f"reading SDFormat needs Drake: {INSTALL}")]) from None
    read_markup(path)  # a regular file, bounded, no entities: then the engine reads it
    plant = MultibodyPlant(0.0)
    try:
        Parser(plant).AddModels(path)
        plant.Finalize()
    except RuntimeError as error:
        message = inert(str(error).strip().splitlines()[0] if str(error).strip() else "error")
        raise ModelError([Problem(label, "", f"Drake cannot read it: {message}")]) from None
    return plant, plant.CreateDefaultContext()


def sdf_record(path: Path) -> RobotRecord:
    """The SDFormat model at ``path`` as the neutral record (SI, Drake's default
    configuration).

    Raises:
        ModelError: Drake is missing or cannot read the file.
    """
    from pydrake.multibody.tree import BodyIndex, JointIndex

    plant, context = parsed(path)
    bodies = [plant.get_body(BodyIndex(b)) for b in range(plant.num_bodies())]
    instances = {b.model_instance() for b in bodies[1:]}

    def name_of(body: Any) -> str:
        if len(instances) > 1 and body.index() != 0:
            return f"{plant.GetModelInstanceName(body.model_instance())}_{body.name()}"
        return "world" if body.index() == 0 else body.name()

    def pose_of(body: Any) -> Array:
        return np.asarray(plant.EvalBodyPoseInWorld(context, body).GetAsMatrix4())

    links = {name_of(b): _link(b, pose_of(b), name_of(b)) for b in bodies}
    decide: dict[str, str] = {}
    joints = []
    for j in range(plant.num_joints()):
        joint: Any = plant.get_joint(JointIndex(j))
        child = joint.child_body()
        kind = KIND.get(joint.type_name())
        X_WF = np.asarray(joint.frame_on_parent().CalcPoseInWorld(context).GetAsMatrix4())
        fields: dict[str, Any] = {}
        if kind in ("revolute", "prismatic"):
            axis = joint.revolute_axis() if kind == "revolute" else joint.translation_axis()
            low, high = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
            velocity = joint.velocity_upper_limits()[0]
            fields = {
                "axis": np.asarray(axis, dtype=float),
                "limits": (float(low), float(high))
                if np.isfinite(low) and np.isfinite(high)
                else None,
                "velocity": float(velocity) if np.isfinite(velocity) else None,
            }
        else:
            if kind is None:
                decide[f"joints.{identifier(joint.name())}"] = (
                    f"a {joint.type_name()} joint: welded at its default pose"
                )
            kind, X_WF = "fixed", pose_of(child)
        joints.append(
            RobotJoint(
                joint.name(),
                joint.type_name(),
                kind,
                name_of(joint.parent_body()),
                name_of(child),
                X_WF,
                **fields,
            )
        )
    decide["meshes"] = "not imported from SDFormat yet: give meshes/<link>.stl for pictures"
    return RobotRecord(
        "SDFormat",
        path.name,
        path.stem,
        "at Drake's default configuration",
        links,
        joints,
        decide=decide,
    )


def _link(body: Any, pose: Array, name: str) -> RobotLink:
    """A body with its mass properties in world axes."""
    mass = float(body.default_mass()) if body.index() != 0 else 0.0
    link = RobotLink(name, pose, mass if np.isfinite(mass) else 0.0)
    if link.mass > 0:
        M = body.default_spatial_inertia()
        p_com = M.get_com()
        inertia = M.Shift(p_com).CalcRotationalInertia().CopyToFullMatrix3()
        R = pose[:3, :3]
        link.com = (pose @ np.append(p_com, 1.0))[:3]
        link.inertia = R @ inertia @ R.T
    return link
