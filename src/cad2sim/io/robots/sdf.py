"""Read an SDFormat model into the neutral robot record, as Drake parses it.

Drake reads the file (SDFormat's pose semantics — poses relative to named frames, axes expressed
in frames — are its parser's, not a second implementation here), at the default configuration:
every body a link (the world the root), each revolute or prismatic joint at its parent-side
frame with its axis there, its variable Drake's; welds fixed joints; any other joint (a ball, a
universal, a free body Drake floats) welded at its default pose and said.  Meshes are not read
yet (``draft:`` says so).
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.staging import staged
from cad2sim.ground.text import inert, shown
from cad2sim.ground.transforms import Array
from cad2sim.io.cad_names import identifier
from cad2sim.io.robots.meshes import inside_folder, vetted_tree
from cad2sim.io.robots.record import RobotJoint, RobotLink, RobotRecord
from cad2sim.io.robots.urdf import read_markup

if TYPE_CHECKING:
    from pydrake.multibody.plant import MultibodyPlant

INSTALL = "pip install drake (or 'cad2sim[verify]')"
KIND = {"revolute": "revolute", "prismatic": "prismatic", "weld": "fixed"}
MAX_FILES = 1000  # documents and meshes an SDFormat file may name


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
    plant = MultibodyPlant(0.0)
    with staged(Path(tempfile.gettempdir()), ".cad2sim-sdf-") as copy:
        top = vetted_copy(path, copy)  # Drake opens only what the gate let through
        try:
            Parser(plant).AddModels(top)
            plant.Finalize()
        except RuntimeError as error:
            text = str(error).strip().replace(str(copy), ".")
            message = inert(text.splitlines()[0] if text else "error")
            raise ModelError([Problem(label, "", f"Drake cannot read it: {message}")]) from None
    return plant, plant.CreateDefaultContext()


def vetted_copy(path: Path, into: Path) -> Path:
    """The SDFormat file at ``path`` and every file it names by a relative or ``file://`` URI —
    included models (a file, or a folder with its model.config and model file) and meshes —
    read through the one door for files and copied into ``into`` with the same layout, so that
    Drake opens nothing the gate did not pass; returns the top file's copy.  ``package://`` and
    ``model://`` URIs are Drake's to resolve (its package map holds only what the user set up).

    Raises:
        ModelError: a URI that is absolute, leaves the model's folder, is no regular file, or
            names the network; an include cycle; more than :data:`MAX_FILES` files.
    """
    label, top = path.name, path.resolve().parent
    problems: list[Problem] = []
    copies: dict[Path, bytes] = {}
    queue, documents = [path.resolve()], set[Path]()
    while queue and len(documents) < MAX_FILES:
        file = queue.pop()
        documents.add(file)
        copies[file] = data = read_markup(file)
        try:
            root = ET.fromstring(data)
        except ET.ParseError as error:
            problems.append(Problem(label, _where(file, path), f"malformed XML: {error}"))
            continue
        for parent in root.iter():
            for node in parent:
                if node.tag != "uri":
                    continue
                uri = (node.text or "").strip()
                scheme, _, rest = uri.partition("://") if "://" in uri else ("", "", uri)
                where = f"<{parent.tag}><uri>{shown(uri)}</uri>"
                if scheme in ("http", "https"):
                    problems.append(Problem(label, where, "names the network: refused"))
                    continue
                if scheme not in ("", "file"):
                    continue
                is_include = parent.tag == "include"
                target, why = inside_folder(file.parent, rest, top, folder=is_include)
                if is_include and why == "is not a folder":
                    target, why = inside_folder(file.parent, rest, top)
                if why:
                    problems.append(Problem(label, where, why))
                    continue
                if not is_include:
                    copies[target] = _read(target, label, where, problems)
                    continue
                model = target
                if target.is_dir():
                    config = target / "model.config"
                    copies[config] = _read(config, label, where, problems)
                    model = target / _model_file(copies[config])
                if model in documents or model in queue:
                    problems.append(Problem(label, where, "an include cycle"))
                elif model.is_file():
                    queue.append(model)
                else:
                    problems.append(Problem(label, where, f"no model file {model.name}"))
    if queue:
        problems.append(Problem(label, "", f"includes more than {MAX_FILES} files: refused"))
    if problems:
        raise ModelError(problems)
    return vetted_tree(copies, top, into, path)


def _read(path: Path, label: str, where: str, problems: list[Problem]) -> bytes:
    try:
        return files.read_bytes(path)
    except files.UnreadableFileError as error:
        problems.append(Problem(label, where, str(error)))
        return b""


def _model_file(config: bytes) -> str:
    """The model file a model.config names (its first ``<sdf>``), else model.sdf."""
    try:
        found = ET.fromstring(config).find(".//sdf")
    except ET.ParseError:
        return "model.sdf"
    name = (found.text or "").strip() if found is not None else ""
    return name if name and "/" not in name and name not in (".", "..") else "model.sdf"


def _where(file: Path, main: Path) -> str:
    return "" if file == main.resolve() else f"included {shown(file.name)}"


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
