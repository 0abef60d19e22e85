"""``cad2sim import-sdf``: an SDFormat model as a two-frame model folder that passes ``check``.

Drake reads the file (SDFormat's pose semantics — poses relative to named frames, axes
expressed in frames — are its parser's, not a second implementation here), at the default
configuration: every body a link (the world link 1), each revolute or prismatic joint a frame
pair at its parent-side frame with z turned onto its axis, its variable Drake's; welds fixed
joints; a free body (Drake floats it) welded at its default pose and said; the body frame kept as
``F_<link>_<body>`` where it is not the joint frame; inertias about the COM in the model's axes.
Meshes are not imported yet (the model keeps its inertials; ``draft:`` says so).
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cad2sim.drafts.robot import Draft, dynamics_entry, robot_spec, write_draft
from cad2sim.errors import ModelError, Problem
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.dynamics import inertia_problem
from cad2sim.io.urdf import read_markup
from cad2sim.mechanism import Mechanism, load
from cad2sim.text import inert
from cad2sim.transforms import Array, from_rt, z_onto
from cad2sim.validation import build_model

if TYPE_CHECKING:
    from pydrake.multibody.plant import MultibodyPlant

INSTALL = "pip install drake (or 'cad2sim[verify]')"
KIND = {"revolute": "revolute", "prismatic": "prismatic", "weld": "fixed"}


def import_sdf(
    path: str | Path, folder: str | Path | None = None, *, force: bool = False
) -> Mechanism:
    """The Mechanism of the SDFormat model at ``path``: with ``folder`` its model folder
    written there and loaded; without, built in memory.

    Raises:
        ModelError: Drake is missing or cannot read the file.
    """
    if folder is not None:
        write_sdf_model(Path(path), Path(folder), force)
        return load(folder)
    spec, frames = plan_sdf(Path(path)).in_memory()
    return Mechanism(build_model(spec, frames))


def write_sdf_model(path: Path, folder: Path, force: bool = False) -> list[str]:
    """Write the model folder of the SDFormat file at ``path``; returns notes for the user."""
    draft = plan_sdf(path)
    write_draft(draft, folder, force, path.name, meshes=False)
    return draft.notes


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


def plan_sdf(path: Path) -> Draft:
    """The model folder of the SDFormat file at ``path`` (SI, at the default configuration)."""
    from pydrake.multibody.tree import BodyIndex, JointIndex

    plant, context = parsed(path)
    bodies = [plant.get_body(BodyIndex(b)) for b in range(plant.num_bodies())]
    pose: dict[Any, Array] = {
        b.index(): np.asarray(plant.EvalBodyPoseInWorld(context, b).GetAsMatrix4()) for b in bodies
    }
    instances = {b.model_instance() for b in bodies[1:]}

    def name_of(body: Any) -> str:
        if len(instances) > 1 and body.index() != 0:
            return f"{plant.GetModelInstanceName(body.model_instance())}_{body.name()}"
        return "world" if body.index() == 0 else body.name()

    children: dict[int, list[Any]] = {}
    for j in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(j))
        children.setdefault(int(joint.parent_body().index()), []).append(joint)
    decide: dict[str, str] = {}
    order = [bodies[0]]
    number = {0: 1}
    joints: list[tuple[int, int, dict[str, object], str]] = []
    frames: dict[str, Array] = {}
    link_frames = {name_of(bodies[0]): "F_world"}
    joint_keys: dict[str, str] = {}
    queue = deque([0])
    while queue:
        parent = queue.popleft()
        for joint in children.get(parent, []):
            child = joint.child_body()
            k = len(order) + 1
            order.append(child)
            number[int(child.index())] = k
            queue.append(int(child.index()))
            i = number[parent]
            kind = KIND.get(joint.type_name())
            X_WF = np.asarray(joint.frame_on_parent().CalcPoseInWorld(context).GetAsMatrix4())
            if kind in ("revolute", "prismatic"):
                axis = joint.revolute_axis() if kind == "revolute" else joint.translation_axis()
                frame: Array = X_WF @ from_rt(z_onto(axis), np.zeros(3))
                fields: dict[str, object] = {"type": kind}
                low, high = joint.position_lower_limits()[0], joint.position_upper_limits()[0]
                if np.isfinite(low) and np.isfinite(high):
                    fields["limits"] = [float(low), float(high)]
                velocity = joint.velocity_upper_limits()[0]
                if np.isfinite(velocity):
                    fields["velocity"] = float(velocity)
                joint_keys[joint.name()] = f"{i}-{k}"
            else:
                if kind is None:
                    decide[f"joints.{identifier(joint.name())}"] = (
                        f"a {joint.type_name()} joint: welded at its default pose"
                    )
                frame = pose[child.index()]
                fields = {"type": "fixed"}
            fields["name"] = identifier(joint.name())
            frames[f"F_{i}_{k}_{i}"] = frames[f"F_{i}_{k}_{k}"] = frame
            joints.append(
                (i, k, fields, f"SDFormat {joint.type_name()} joint {inert(joint.name())}")
            )
            if np.allclose(frame, pose[child.index()], rtol=0, atol=1e-15):
                link_frames[name_of(child)] = f"F_{i}_{k}_{k}"
            else:
                kept = f"F_{k}_{frame_suffix(child.name(), 'body')}"
                frames[kept] = pose[child.index()]
                link_frames[name_of(child)] = kept
    names = unique([identifier(name_of(b)) for b in order])
    dynamics: dict[str, dict[str, object]] = {}
    for body, link in zip(order[1:], names[1:], strict=True):
        mass = float(body.default_mass())
        if not mass > 1e-9:
            continue
        M = body.default_spatial_inertia()
        p_com = M.get_com()
        inertia = M.Shift(p_com).CalcRotationalInertia().CopyToFullMatrix3()
        R = pose[body.index()][:3, :3]
        inertia = R @ inertia @ R.T
        problem = inertia_problem(inertia, "kg*m^2")
        if problem:
            decide[f"dynamics.{link}"] = f"not imported: no rigid body's inertia: {problem}"
            continue
        com = pose[body.index()] @ np.append(p_com, 1.0)
        dynamics[link] = dynamics_entry(mass, com, inertia)
    decide["meshes"] = "not imported from SDFormat yet: give meshes/<link>.stl for pictures"
    title = f"Imported by cad2sim import-sdf from {path.name}, at Drake's default configuration."
    spec = robot_spec(title, identifier(path.stem), names, joints, [], decide)
    notes = [f"{path.name}: {len(order)} links, {len(joint_keys)} moving joints"]
    link_names = {name_of(b): n for b, n in zip(order, names, strict=True)}
    return Draft(spec, frames, dynamics, {}, link_frames, joint_keys, link_names, notes)
