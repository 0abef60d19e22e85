"""Read a MuJoCo MJCF model into the neutral robot record, as MuJoCo compiles it.

MuJoCo itself reads the file (defaults, includes, compiler settings, angles in degrees or
radians, inertials computed from the geoms where the file gives none), so what is read is the
model MuJoCo simulates, at its reference pose (``qpos0``).  Every body is a link; a body with
several joints becomes a chain of massless links, one per joint, as MuJoCo composes them; each
hinge or slide is a joint at its anchor in the body's axes, its variable MuJoCo's
``qpos - qpos0``; a body without joints is welded; sites are frames of interest.  A ball joint
is a spherical joint (cad2sim's Rz·Ry·Rx in the body's axes: MuJoCo's quaternion is that
rotation).  ``<equality><connect>`` between two bodies closes a loop: one connect a spherical
joint at its anchor, two on the same pair a revolute joint about the line through them (the
inverse of the MJCF exporter's rule).  What a model folder cannot hold (a free joint's six
freedoms, a ball's cone limit, weld equalities, tendons, actuators' gains) is said by ``draft:``
key.
"""

from __future__ import annotations

import tempfile
import xml.etree.ElementTree as ET
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.staging import staged
from cad2sim.ground.text import inert, shown, shown_name
from cad2sim.ground.transforms import from_rt
from cad2sim.io.robots.meshes import inside_folder, vetted_tree
from cad2sim.io.robots.record import RobotFrame, RobotJoint, RobotLink, RobotRecord
from cad2sim.io.robots.urdf import read_markup

if TYPE_CHECKING:
    import mujoco
    import trimesh

FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3  # mjtJoint
KIND = {SLIDE: "prismatic", HINGE: "revolute", BALL: "spherical"}
TAG = {SLIDE: "slide", HINGE: "hinge", BALL: "ball"}
INSTALL = "pip install mujoco (or 'cad2sim[verify]')"
ASSET_TAGS = ("mesh", "skin", "texture", "hfield")
ASSET_FILES = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")
MAX_FILES = 1000  # documents an MJCF may include
MAX_BODIES = 100_000  # bodies, replicated: the largest real models have a few thousand


def compiled(path: Path) -> mujoco.MjModel:
    """The MJCF file as MuJoCo compiles it.

    Raises:
        ModelError: MuJoCo is not installed, or the file is not a model it reads.
    """
    label = path.name
    try:
        import mujoco
    except ImportError:
        raise ModelError([Problem(label, "", f"reading MJCF needs MuJoCo: {INSTALL}")]) from None
    with staged(Path(tempfile.gettempdir()), ".cad2sim-mjcf-") as copy:
        top = vetted_copy(path, copy)  # MuJoCo opens only what the gate let through
        try:
            return mujoco.MjModel.from_xml_path(str(top))
        except ValueError as error:
            message = inert(str(error).replace(str(copy), "."))
            raise ModelError([Problem(label, "", f"MuJoCo cannot read it: {message}")]) from None


def vetted_copy(path: Path, into: Path) -> Path:
    """The MJCF file at ``path`` and every file it names — includes, meshes, textures, height
    fields, skins — read through the one door for files and copied into ``into`` with the same
    layout, so that the engine opens nothing the gate did not pass; returns the top file's copy.

    Raises:
        ModelError: a reference that is absolute, leaves the model's folder (``../``, a
            symlink) or is no regular file; an include cycle; more than :data:`MAX_FILES`
            files; more bodies than :data:`MAX_BODIES` once replicated (every problem at once).
    """
    label, top = path.name, path.resolve().parent
    problems: list[Problem] = []
    documents: dict[Path, ET.Element] = {}
    copies: dict[Path, bytes] = {}
    queue = [path.resolve()]
    while queue and len(documents) < MAX_FILES:
        file = queue.pop()
        data = read_markup(file)
        try:
            root = ET.fromstring(data)
        except ET.ParseError as error:
            where = "" if file == path.resolve() else f"<include file={file.name}>"
            problems.append(Problem(label, where, f"malformed XML: {error}"))
            continue
        documents[file] = root
        copies[file] = data
        for node in root.iter("include"):
            target, why = inside_folder(top, node.get("file", ""), top)
            if why:
                problems.append(Problem(label, f"<include file={shown(node.get('file'))}>", why))
            elif target in documents or target in queue:
                problems.append(
                    Problem(label, f"<include file={shown(node.get('file'))}>", "an include cycle")
                )
            else:
                queue.append(target)
    folders = {"meshdir": top, "texturedir": top}
    for root in documents.values():
        for compiler in root.iter("compiler"):
            for key in ("assetdir", "meshdir", "texturedir"):
                if compiler.get(key) is not None:
                    folder, why = inside_folder(top, compiler.get(key, ""), top, folder=True)
                    if why:
                        where = f"<compiler {key}={shown(compiler.get(key))}>"
                        problems.append(Problem(label, where, why))
                        continue
                    for name in ("meshdir", "texturedir") if key == "assetdir" else (key,):
                        folders[name] = folder
    for root in documents.values():
        for node in root.iter():
            base = folders["meshdir" if node.tag in ("mesh", "skin") else "texturedir"]
            for attribute in ASSET_FILES if node.tag in ASSET_TAGS else ():
                reference = node.get(attribute)
                if reference is None:
                    continue
                target, why = inside_folder(base, reference, top)
                where = f"<{node.tag} {attribute}={shown(reference)}>"
                if why:
                    problems.append(Problem(label, where, why))
                    continue
                try:
                    copies[target] = files.read_bytes(target)
                except files.UnreadableFileError as error:
                    problems.append(Problem(label, where, str(error)))
    if queue:
        problems.append(Problem(label, "", f"includes more than {MAX_FILES} files: refused"))
    bodies = sum(_replicated_bodies(root) for root in documents.values())
    if bodies > MAX_BODIES:
        problems.append(
            Problem(label, "<replicate>", f"makes {bodies} bodies, more than {MAX_BODIES}: refused")
        )
    if problems:
        raise ModelError(problems)
    return vetted_tree(copies, top, into, path)


def _replicated_bodies(root: ET.Element) -> int:
    """How many bodies the document makes once every ``<replicate count>`` is applied (walked
    without recursion: a stranger's file may nest deeply)."""
    total, stack = 0, [(root, 1)]
    while stack:
        node, factor = stack.pop()
        if node.tag == "replicate":
            count = node.get("count", "1")
            factor *= max(int(count), 0) if count.strip().isdigit() else 1
        total += factor if node.tag == "body" else 0
        stack += [(child, factor) for child in node]
    return total


def mjcf_record(path: Path) -> RobotRecord:
    """The MJCF model at ``path`` as the neutral record (SI, at MuJoCo's reference pose).

    Raises:
        ModelError: MuJoCo is missing or cannot read the file.
    """
    import mujoco

    model = compiled(path)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)

    def name(kind: int, index: int, fallback: str) -> str:
        return mujoco.mj_id2name(model, kind, index) or fallback

    body = [name(mujoco.mjtObj.mjOBJ_BODY, b, f"body{b}") for b in range(model.nbody)]
    joint_name = [name(mujoco.mjtObj.mjOBJ_JOINT, j, f"joint{j}") for j in range(model.njnt)]
    pose = [from_rt(data.xmat[b].reshape(3, 3), data.xpos[b]) for b in range(model.nbody)]
    decide: dict[str, str] = {}
    links = {body[0]: RobotLink(body[0], np.eye(4))}
    joints: list[RobotJoint] = []
    for b in range(1, model.nbody):
        parent = body[int(model.body_parentid[b])]
        start = int(model.body_jntadr[b])
        own = range(start, start + int(model.body_jntnum[b]))
        moving = [j for j in own if model.jnt_type[j] in KIND]
        for j in own:
            if model.jnt_type[j] not in KIND:
                decide[f"joints.{shown_name(joint_name[j])}"] = "free joint: welded at its pose"
        if not moving:
            joints.append(RobotJoint("", "body (no joint)", "fixed", parent, body[b], pose[b]))
        for n, j in enumerate(moving):
            last = n == len(moving) - 1
            child = body[b] if last else f"{body[b]}_{joint_name[j]}"
            if not last:
                links[child] = RobotLink(child, None)
            kind = int(model.jnt_type[j])
            limits = None
            if model.jnt_limited[j] and kind == BALL:
                decide[f"joints.{shown_name(joint_name[j])}"] = (
                    f"a ball joint's cone limit ({np.degrees(model.jnt_range[j][1]):.6g} deg) "
                    "has no place in a model folder: not imported"
                )
            elif model.jnt_limited[j]:
                q0 = float(model.qpos0[model.jnt_qposadr[j]])
                limits = (float(model.jnt_range[j][0]) - q0, float(model.jnt_range[j][1]) - q0)
            joints.append(
                RobotJoint(
                    joint_name[j],
                    TAG[kind],
                    KIND[kind],
                    parent,
                    child,
                    from_rt(pose[b][:3, :3], data.xanchor[j]),
                    # a ball turns the body about its anchor in the body's axes: Rz·Ry·Rx there
                    None if kind == BALL else np.array(model.jnt_axis[j], dtype=float),
                    limits,
                )
            )
            parent = child
        links[body[b]] = _link(model, data, b, body[b], pose[b])
    frames = [
        RobotFrame(
            name(mujoco.mjtObj.mjOBJ_SITE, s, f"site{s}"),
            body[int(model.site_bodyid[s])],
            from_rt(data.site_xmat[s].reshape(3, 3), data.site_xpos[s]),
        )
        for s in range(model.nsite)
    ]
    cuts = _connects(model, data, body, decide)
    for what, count in (
        ("equality", model.neq - sum(2 if c.type == "revolute" else 1 for c in cuts)),
        ("tendon", model.ntendon),
        ("actuator", model.nu),
    ):
        if count > 0:
            decide[f"mjcf {what}"] = (
                f"{count} {what} element(s) not imported: no place in a model folder"
            )
    actuated = frozenset(
        joint_name[int(model.actuator_trnid[a, 0])]
        for a in range(model.nu)
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
    )
    return RobotRecord(
        "MJCF",
        path.name,
        path.stem,
        "at MuJoCo's reference pose",
        links,
        joints,
        frames,
        cuts,
        actuated,
        decide,
    )


def _link(
    model: mujoco.MjModel, data: mujoco.MjData, b: int, name: str, pose: np.ndarray
) -> RobotLink:
    """Body ``b``: its mass properties (world axes) and geoms."""
    mass = float(model.body_mass[b])
    R = data.ximat[b].reshape(3, 3)
    geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b]
    return RobotLink(
        name,
        pose,
        mass,
        np.array(data.xipos[b], dtype=float),
        R @ np.diag(model.body_inertia[b]) @ R.T,
        [partial(_geom_mesh, model, data, g) for g in geoms],
    )


def _connects(
    model: mujoco.MjModel, data: mujoco.MjData, body: list[str], decide: dict[str, str]
) -> list[RobotJoint]:
    """Active ``<connect>`` equalities between two bodies as joints closing loops."""
    import mujoco

    pairs: dict[tuple[int, int], list[tuple[str, np.ndarray]]] = {}
    for e in range(model.neq):
        if model.eq_type[e] != mujoco.mjtEq.mjEQ_CONNECT or not model.eq_active0[e]:
            continue
        if int(model.eq_objtype[e]) != mujoco.mjtObj.mjOBJ_BODY:
            continue
        b1, b2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        anchor = data.xpos[b1] + data.xmat[b1].reshape(3, 3) @ model.eq_data[e, :3]
        label = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, e) or f"connect{e}"
        pairs.setdefault((min(b1, b2), max(b1, b2)), []).append((label, anchor))
    cuts = []
    for (b1, b2), anchors in pairs.items():
        if len(anchors) > 2:
            decide[f"mjcf equality {shown_name(anchors[0][0])}"] = (
                f"{len(anchors)} connects between bodies {shown_name(body[b1])} and "
                f"{shown_name(body[b2])}: not imported as a joint"
            )
            continue
        if len(anchors) == 1:
            frame, axis, kind = from_rt(np.eye(3), anchors[0][1]), None, "spherical"
        else:
            frame, kind = from_rt(np.eye(3), anchors[0][1]), "revolute"
            axis = anchors[1][1] - anchors[0][1]
            axis = axis / np.linalg.norm(axis)
        cuts.append(
            RobotJoint(
                anchors[0][0], f"connect x{len(anchors)}", kind, body[b1], body[b2], frame, axis
            )
        )
    return cuts


def _geom_mesh(model: mujoco.MjModel, data: mujoco.MjData, g: int) -> trimesh.Trimesh | None:
    """Geom ``g`` as a mesh in world coordinates at the reference pose (planes and height
    fields are not bodies' shapes: None)."""
    import trimesh

    kind, size = int(model.geom_type[g]), model.geom_size[g]
    if kind == 7:  # mesh
        m = int(model.geom_dataid[g])
        v0, nv = int(model.mesh_vertadr[m]), int(model.mesh_vertnum[m])
        f0, nf = int(model.mesh_faceadr[m]), int(model.mesh_facenum[m])
        shape = trimesh.Trimesh(model.mesh_vert[v0 : v0 + nv], model.mesh_face[f0 : f0 + nf])
    elif kind == 2:
        shape = trimesh.creation.icosphere(radius=size[0])
    elif kind == 3:
        shape = trimesh.creation.capsule(radius=size[0], height=2 * size[1])
    elif kind == 4:
        shape = trimesh.creation.icosphere(radius=1.0)
        shape.apply_scale(size)
    elif kind == 5:
        shape = trimesh.creation.cylinder(radius=size[0], height=2 * size[1])
    elif kind == 6:
        shape = trimesh.creation.box(extents=2 * size)
    else:
        return None
    shape.apply_transform(from_rt(data.geom_xmat[g].reshape(3, 3), data.geom_xpos[g]))
    return shape
