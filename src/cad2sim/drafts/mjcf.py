"""``cad2sim import-mjcf``: a MuJoCo MJCF model as a two-frame model folder that passes ``check``.

MuJoCo itself reads the file (defaults, includes, compiler settings, angles in degrees or
radians, inertials computed from the geoms where the file gives none), so what is imported is
the model MuJoCo simulates.  At its reference pose (``qpos0``) every body becomes a link; a body
with several joints becomes a chain of massless links, one per joint, as MuJoCo composes them;
each hinge or slide gets its frame pair at its anchor, z along its axis, its variable MuJoCo's
``qpos - qpos0``; a body without joints is welded (a fixed joint); sites become frames of interest.
A ball joint is a spherical joint (cad2sim's Rz·Ry·Rx in the body's axes: MuJoCo's quaternion
is that rotation).  What a model folder cannot hold (a free joint's six freedoms, a ball's cone
limit, weld equalities, tendons, actuators' gains) is listed in the spec's ``draft:`` section.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import yaml

from cad2sim.drafts.loop_inputs import propose_inputs
from cad2sim.drafts.robot import Draft, dynamics_entry, robot_spec, write_draft
from cad2sim.drafts.writing import yaml_line
from cad2sim.errors import ModelError, Problem
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.dynamics import inertia_problem
from cad2sim.io.urdf import read_markup
from cad2sim.mechanism import Mechanism, load
from cad2sim.text import shown_name
from cad2sim.transforms import Array, from_rt, z_onto
from cad2sim.validation import build_model

if TYPE_CHECKING:
    import mujoco
    import trimesh

FREE, BALL, SLIDE, HINGE = 0, 1, 2, 3  # mjtJoint
KIND = {SLIDE: "prismatic", HINGE: "revolute", BALL: "spherical"}
TAG = {SLIDE: "slide", HINGE: "hinge", BALL: "ball"}
INSTALL = "pip install mujoco (or 'cad2sim[verify]')"


def import_mjcf(
    path: str | Path, folder: str | Path | None = None, *, meshes: bool = True, force: bool = False
) -> Mechanism:
    """The Mechanism of the MJCF model at ``path``: with ``folder`` its model folder written
    there and loaded; without, built in memory (kinematics, limits and names).

    Raises:
        ModelError: MuJoCo is missing or cannot read the file.
    """
    if folder is not None:
        write_mjcf_model(Path(path), Path(folder), force, meshes)
        return load(folder)
    draft = plan_mjcf(Path(path))
    spec, frames = draft.in_memory()
    return Mechanism(build_model(spec, frames))


def write_mjcf_model(
    path: Path, folder: Path, force: bool = False, meshes: bool = True
) -> list[str]:
    """Write the model folder of the MJCF file at ``path``; returns notes for the user."""
    draft = plan_mjcf(path)
    write_draft(draft, folder, force, path.name, meshes)
    return draft.notes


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
    read_markup(path)  # a regular file, bounded, no entities: then the engine reads it
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as error:
        raise ModelError([Problem(label, "", f"MuJoCo cannot read it: {error}")]) from None


def plan_mjcf(path: Path) -> Draft:
    """The model folder of the MJCF file at ``path`` (SI, at MuJoCo's reference pose)."""
    import mujoco

    model = compiled(path)
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)

    def name(kind: int, index: int, fallback: str) -> str:
        return mujoco.mj_id2name(model, kind, index) or fallback

    body_name = [name(mujoco.mjtObj.mjOBJ_BODY, b, f"body{b}") for b in range(model.nbody)]
    joint_name = [name(mujoco.mjtObj.mjOBJ_JOINT, j, f"joint{j}") for j in range(model.njnt)]
    pose = [from_rt(data.xmat[b].reshape(3, 3), data.xpos[b]) for b in range(model.nbody)]
    decide: dict[str, str] = {}
    # links: the world, then per body one link per joint beyond the first, then the body
    links: list[tuple[str, int | None]] = [("world", 0)]  # (name, body or None if a joint link)
    number = {0: 1}  # body -> its link number
    joints: list[tuple[int, int, dict[str, object], str]] = []  # (i, j, body, comment)
    frames: dict[str, Array] = {}
    link_frames = {body_name[0]: "F_world"}
    joint_keys: dict[str, str] = {}
    for b in range(1, model.nbody):
        parent = number[int(model.body_parentid[b])]
        own = range(
            int(model.body_jntadr[b]), int(model.body_jntadr[b]) + int(model.body_jntnum[b])
        )
        moving = [j for j in own if model.jnt_type[j] in KIND]
        for j in own:
            if model.jnt_type[j] not in KIND:
                decide[f"joints.{shown_name(joint_name[j])}"] = "free joint: welded at its pose"
        if not moving:
            k = len(links) + 1
            links.append((body_name[b], b))
            frames[f"F_{parent}_{k}_{parent}"] = frames[f"F_{parent}_{k}_{k}"] = pose[b]
            joints.append((parent, k, {"type": "fixed"}, f"MJCF body {body_name[b]} (no joint)"))
            number[b] = k
            link_frames[body_name[b]] = f"F_{parent}_{k}_{k}"
            continue
        for n, j in enumerate(moving):
            k = len(links) + 1
            last = n == len(moving) - 1
            links.append(
                (body_name[b] if last else f"{body_name[b]}_{joint_name[j]}", b if last else None)
            )
            kind = int(model.jnt_type[j])
            # a ball turns the body about its anchor in the body's axes: Rz·Ry·Rx there
            turn = np.eye(3) if kind == BALL else z_onto(model.jnt_axis[j])
            frame = from_rt(pose[b][:3, :3] @ turn, data.xanchor[j])
            frames[f"F_{parent}_{k}_{parent}"] = frames[f"F_{parent}_{k}_{k}"] = frame
            body: dict[str, object] = {"type": KIND[kind]}
            if model.jnt_limited[j] and kind == BALL:
                decide[f"joints.{shown_name(joint_name[j])}"] = (
                    f"a ball joint's cone limit ({np.degrees(model.jnt_range[j][1]):.6g} deg) "
                    "has no place in a model folder: not imported"
                )
            elif model.jnt_limited[j]:
                q0 = float(model.qpos0[model.jnt_qposadr[j]])
                body["limits"] = [
                    float(model.jnt_range[j][0]) - q0,
                    float(model.jnt_range[j][1]) - q0,
                ]
            body["name"] = joint_name[j]
            joints.append((parent, k, body, f"MJCF {TAG[kind]}"))
            joint_keys[joint_name[j]] = f"{parent}-{k}"
            parent = k
        number[b] = parent
        k = parent
        last_frame = frames[f"F_{int(joints[-1][0])}_{k}_{k}"]
        if np.allclose(last_frame, pose[b], rtol=0, atol=0):
            link_frames[body_name[b]] = f"F_{joints[-1][0]}_{k}_{k}"
        else:
            frames[f"F_{k}_{frame_suffix(body_name[b], 'body')}"] = pose[b]
            link_frames[body_name[b]] = f"F_{k}_{frame_suffix(body_name[b], 'body')}"
    for s in range(model.nsite):
        site = name(mujoco.mjtObj.mjOBJ_SITE, s, f"site{s}")
        frame = f"F_{number[int(model.site_bodyid[s])]}_{frame_suffix(site, 'site')}"
        while frame in frames:
            frame += "_"
        frames[frame] = from_rt(data.site_xmat[s].reshape(3, 3), data.site_xpos[s])
    names = unique([identifier(n) for n, _ in links])
    dynamics: dict[str, dict[str, object]] = {}
    meshes: dict[str, list] = {}
    for (_, b), link in zip(links, names, strict=True):
        if b is None or b == 0:
            continue
        mass = float(model.body_mass[b])
        if mass > 1e-9:
            R = data.ximat[b].reshape(3, 3)
            inertia = R @ np.diag(model.body_inertia[b]) @ R.T
            problem = inertia_problem(inertia, "kg*m^2")
            if problem:
                decide[f"dynamics.{link}"] = (
                    f"not imported: MuJoCo's inertia is no rigid body's: {problem}"
                )
            else:
                dynamics[link] = dynamics_entry(mass, data.xipos[b], inertia)
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == b]
        if geoms:
            meshes[link] = [partial(_geom_mesh, model, data, g) for g in geoms]
    tree, subs, cut_count = _connect_loops(model, data, number, joints, frames, decide)
    for what, count in (
        ("equality", model.neq - cut_count),
        ("tendon", model.ntendon),
        ("actuator", model.nu),
    ):
        if count > 0:
            decide[f"mjcf {what}"] = (
                f"{count} {what} element(s) not imported: no place in a model folder"
            )
    title = f"Imported by cad2sim import-mjcf from {path.name}, at MuJoCo's reference pose."
    spec = robot_spec(title, identifier(path.stem), names, joints, [], {})
    loops = _loop_lines(spec, frames, tree, subs, decide)
    spec = robot_spec(title, identifier(path.stem), names, joints, [], decide, loops)
    notes = [
        f"{path.name}: {len(links)} links ({model.nbody - 1} bodies), {len(joint_keys)} joints, "
        f"{model.nsite} sites as frames of interest"
    ]
    if decide:
        notes.append(f"{len(decide)} things the file holds are listed in the spec's draft: section")
    return Draft(
        spec,
        frames,
        dynamics,
        meshes,
        link_frames,
        joint_keys,
        {body_name[b]: names[i] for i, (_, b) in enumerate(links) if b is not None},
        notes,
    )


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


def _connect_loops(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    number: dict[int, int],
    joints: list[tuple[int, int, dict[str, object], str]],
    frames: dict[str, Array],
    decide: dict[str, str],
) -> tuple[list[str], list[dict], int]:
    """``<equality><connect>`` between two bodies as cut joints closing loops, the inverse of
    the MJCF exporter's rule: one connect a spherical joint at its anchor, two on the same pair
    a revolute joint about the line through them.  Loops sharing tree joints are one
    substructure, solved by ``auto``; its inputs are the actuated joints where MuJoCo actuates
    as many as the loop's mobility, else proposed by the loop's rank.  Returns the spec lines
    the tree's joints, the substructures, and how many equalities became joints."""
    import mujoco

    pairs: dict[tuple[int, int], list[tuple[str, np.ndarray]]] = {}
    for e in range(model.neq):
        if model.eq_type[e] != mujoco.mjtEq.mjEQ_CONNECT or not model.eq_active0[e]:
            continue
        if int(model.eq_objtype[e]) != mujoco.mjtObj.mjOBJ_BODY:
            continue
        b1, b2 = int(model.eq_obj1id[e]), int(model.eq_obj2id[e])
        anchor = data.xpos[b1] + data.xmat[b1].reshape(3, 3) @ model.eq_data[e, :3]
        i, j = sorted((number[b1], number[b2]))
        label = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_EQUALITY, e) or f"connect{e}"
        pairs.setdefault((i, j), []).append((label, anchor))
    tree = {(i, j) for i, j, _, _ in joints}
    parent = {j: i for i, j in tree}
    cuts = []
    for (i, j), anchors in pairs.items():
        if (i, j) in tree or i == j or len(anchors) > 2:
            decide[f"mjcf equality {anchors[0][0]}"] = (
                f"{len(anchors)} connect(s) between links {i} and {j}: not imported as a joint"
            )
            continue
        if len(anchors) == 1:
            frame, kind = from_rt(np.eye(3), anchors[0][1]), "spherical"
        else:
            axis = anchors[1][1] - anchors[0][1]
            frame, kind = from_rt(z_onto(axis), anchors[0][1]), "revolute"
        frames[f"F_{i}_{j}_{i}"] = frames[f"F_{i}_{j}_{j}"] = frame
        joints.append(
            (
                i,
                j,
                {"type": kind, "name": identifier(anchors[0][0])},
                f"MJCF connect x{len(anchors)}",
            )
        )
        cuts.append(((i, j), len(anchors)))
    if not cuts:
        return [], [], 0

    def path(link: int) -> list[tuple[int, int]]:
        out = []
        while link in parent:
            out.append((parent[link], link))
            link = parent[link]
        return out

    groups: list[tuple[set[tuple[int, int]], list[tuple[int, int]]]] = []
    for (i, j), _ in cuts:
        a, b = path(i), path(j)
        shared = set(a) & set(b)
        loop = (set(a) | set(b)) - shared
        merged = [g for g in groups if g[0] & loop]
        for g in merged:
            groups.remove(g)
            loop |= g[0]
        groups.append((loop, [c for g in merged for c in g[1]] + [(i, j)]))
    subs = []
    actuated = {
        int(model.actuator_trnid[a, 0])
        for a in range(model.nu)
        if model.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT
    }
    for n, (loop, cut) in enumerate(groups):
        keys = sorted(loop, key=lambda k: k[1]) + cut
        inputs = [
            f"q_{i}_{j}"
            for i, j, body, _ in joints
            if (i, j) in loop
            and body.get("type") in ("revolute", "prismatic")
            and _joint_id(model, body.get("name")) in actuated
        ]
        sub = {"name": f"loop{n + 1}", "joints": [f"{i}-{j}" for i, j in keys]}
        subs.append(sub | {"inputs": inputs, "solver": "auto"})
    order = [f"{i}-{j}" for i, j in sorted(tree, key=lambda k: k[1])]
    return order, subs, sum(count for _, count in cuts)


def _loop_lines(
    spec: list[str], frames: dict[str, Array], tree: list[str], subs: list[dict], decide: dict
) -> list[str]:
    """``tree:`` and ``substructures:``, each loop's inputs MuJoCo's actuated joints where they
    are as many as its mobility, else proposed by the loop's rank (said in ``draft:``)."""
    if not subs:
        return []
    draft_spec = yaml.safe_load("\n".join(spec)) | {"tree": tree, "substructures": subs}
    draft_spec.pop("draft", None)
    choices = propose_inputs(draft_spec, frames)
    lines = [yaml_line("tree", tree), "substructures:"]
    for n, sub in enumerate(subs):
        choice = choices[sub["name"]]
        if len(sub["inputs"]) != choice.mobility:
            decide[f"substructures[{n}].inputs"] = (
                f"PROPOSED {', '.join(choice.inputs)} (MuJoCo actuates "
                f"{len(sub['inputs'])} of the loop's joints, it needs {choice.mobility})"
            )
            sub = sub | {"inputs": choice.inputs} | ({"idle": choice.idle} if choice.idle else {})
        lines.append(f"  - {yaml_line('s', sub)[3:]}")
    return lines


def _joint_id(model: mujoco.MjModel, name: object) -> int:
    import mujoco

    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, str(name)) if name else -1
