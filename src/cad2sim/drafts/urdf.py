"""``cad2sim import-urdf``: a URDF robot as a two-frame model folder that passes ``check``.

Links are numbered along the tree from the root (parents first); each joint gets its frame pair
F_i_j_i = F_i_j_j at the joint's origin, z turned onto its axis (a negative or skewed axis
exactly: the least rotation taking z onto it), so that the joint variable is the URDF's, zero
where the URDF's is.  Where that turn is not the identity the URDF link frame is kept as the
frame of interest ``F_j_<link>``; a massless, shapeless leaf on a fixed joint (a tool or sensor
frame) becomes a frame of interest on its parent instead of a link.  Inertials go to
dynamics.yaml (COM and inertia about it in the model's axes at the zero pose), visual geometry
to one mesh per link in meshes/, mimic joints to couplings.  What the file has that a model folder
cannot hold (collision geometry, transmissions, gazebo and ros2_control blocks, ...) is listed in
the spec's ``draft:`` section, never dropped silently.
"""

from __future__ import annotations

import io
from collections import deque
from dataclasses import replace
from functools import lru_cache, partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.drafts.robot import Draft, MeshMaker, dynamics_entry, robot_spec, write_draft
from cad2sim.errors import ModelError, Problem
from cad2sim.io import files
from cad2sim.io.cad_names import frame_suffix, identifier, unique
from cad2sim.io.dynamics import inertia_problem
from cad2sim.io.urdf import UrdfJoint, UrdfRobot, Visual, read_urdf
from cad2sim.mechanism import Mechanism, load
from cad2sim.text import inert, shown_name
from cad2sim.transforms import Array, from_rt, z_onto
from cad2sim.validation import build_model

if TYPE_CHECKING:
    import trimesh

MASSLESS = 1e-9  # kg: below this a link carries no mass (a frame's link)
POINT_RADIUS = 1e-6  # m: the ball a point mass is given the inertia of


def import_urdf(
    path: str | Path,
    folder: str | Path | None = None,
    *,
    package_dirs: tuple[Path, ...] = (),
    meshes: bool = True,
    force: bool = False,
) -> Mechanism:
    """The Mechanism of the URDF robot at ``path``: with ``folder``, its model folder written
    there (frames, spec, dynamics, meshes) and loaded; without, built in memory (kinematics,
    limits and names; no inertials or meshes).

    Raises:
        ModelError: the file cannot be read, or holds a joint a model folder cannot express.
    """
    if folder is not None:
        write_model(Path(path), Path(folder), force, package_dirs, meshes)
        return load(folder)
    spec, frames = plan(read_urdf(Path(path)), Path(path).name).in_memory()
    return Mechanism(build_model(spec, frames))


def write_model(
    path: Path,
    folder: Path,
    force: bool = False,
    package_dirs: tuple[Path, ...] = (),
    meshes: bool = True,
) -> list[str]:
    """Write the model folder of the URDF at ``path``; returns notes for the user.

    Raises:
        ModelError: the file cannot be read, or holds a joint a model folder cannot express.
    """
    path = Path(path)
    draft = plan(read_urdf(path), path.name, path, package_dirs)
    write_draft(draft, folder, force, path.name, meshes)
    return draft.notes


def plan(
    robot: UrdfRobot, label: str, urdf: Path | None = None, package_dirs: tuple[Path, ...] = ()
) -> Draft:
    """The model folder of ``robot``: spec lines, frames (m), dynamics, and (given the file
    ``urdf`` its meshes are found from) the shapes to write."""
    problems = [
        Problem(
            label,
            f"joint {shown_name(j.name)}",
            f"a {j.type} joint: cad2sim has no such "
            "joint between two links (a floating base is the root link itself)",
        )
        for j in robot.joints
        if j.type in ("floating", "planar")
    ]
    children: dict[str, list[UrdfJoint]] = {}
    entering: dict[str, UrdfJoint] = {}
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint)
        if joint.child in entering:
            problems.append(Problem(label, f"link {shown_name(joint.child)}", "has two parents"))
        entering[joint.child] = joint
    if not robot.joints:
        problems.append(
            Problem(label, "", f"has {len(robot.links)} link(s) and no joint: no mechanism")
        )
    roots = [name for name in robot.links if name not in entering]
    if len(roots) != 1:
        problems.append(
            Problem(
                label,
                "",
                f"expected one root link, found {len(roots)}: "
                f"{', '.join(shown_name(r) for r in roots[:5]) or 'none (a cycle)'}",
            )
        )
    if problems:
        raise ModelError(problems)
    root = roots[0]
    world = {root: np.eye(4)}
    order = []  # links in tree order, root first
    frame_links = []  # massless shapeless leaves on fixed joints: frames of interest
    queue = deque([root])
    while queue:
        name = queue.popleft()
        order.append(name)
        for joint in children.get(name, []):
            world[joint.child] = world[name] @ joint.origin
            if _is_frame(robot, joint, children):
                frame_links.append(joint.child)
            else:
                queue.append(joint.child)
    if len(order) + len(frame_links) != len(robot.links):
        raise ModelError([Problem(label, "", "its joints do not connect every link (a cycle)")])
    if len(order) == 1:
        raise ModelError(
            [
                Problem(
                    label,
                    "",
                    "has no link beyond its root but frames (massless, shapeless "
                    "leaves): no mechanism",
                )
            ]
        )
    names = unique([identifier(n) for n in order])
    number = {link: k for k, link in enumerate(order, start=1)}
    link_name = dict(zip(order, names, strict=True))
    frames: dict[str, Array] = {}
    link_frames = {root: "F_world"}  # the root's frame is the world: no model frame needed
    joints, couplings, decide = [], [], {}
    variable = {}
    joint_names = dict(
        zip(
            [entering[n].name for n in order[1:]],
            unique([identifier(entering[n].name) for n in order[1:]]),
            strict=True,
        )
    )
    joint_keys = {}
    for name in order[1:]:
        joint = entering[name]
        i, j = number[joint.parent], number[name]
        turn = from_rt(z_onto(joint.axis), np.zeros(3)) if joint.type != "fixed" else np.eye(4)
        pose = world[name] @ turn
        frames[f"F_{i}_{j}_{i}"] = frames[f"F_{i}_{j}_{j}"] = pose
        link_frames[name] = f"F_{i}_{j}_{j}"
        if not np.allclose(turn, np.eye(4), atol=0, rtol=0):
            frame = f"F_{j}_{frame_suffix(name, 'link')}"
            frames[frame] = world[name]
            link_frames[name] = frame
        body: dict[str, object] = {"type": "revolute" if joint.type == "continuous" else joint.type}
        if joint.limits is not None and joint.type != "continuous":
            body["limits"] = [float(x) for x in joint.limits]
        if joint.type != "fixed":
            if joint.velocity:
                body["velocity"] = float(joint.velocity)
            if joint.effort:
                body["effort"] = float(joint.effort)
            variable[joint.name] = f"q_{i}_{j}"
        body["name"] = joint_names[joint.name]
        joint_keys[joint.name] = f"{i}-{j}"
        renamed = "" if joint_names[joint.name] == joint.name else f" {joint.name!r}"
        joints.append((i, j, body, f"URDF {joint.type} joint{renamed}"))
    for name in frame_links:
        joint = entering[name]
        frames[f"F_{number[joint.parent]}_{frame_suffix(name, 'frame')}"] = world[name]
        link_frames[name] = f"F_{number[joint.parent]}_{frame_suffix(name, 'frame')}"
    for joint in robot.joints:
        if joint.mimic is None or joint.name not in variable:
            continue
        leader, factor, offset = _mimic_root(robot, joint)
        if leader not in variable:
            decide[f"joints.{joint.name}"] = f"mimics {leader}, which is not a moving joint: free"
            continue
        couplings.append(
            {"follower": variable[joint.name], "leader": variable[leader], "ratio": factor}
            | ({"offset": offset} if offset else {})
        )
    dynamics = {}
    hostile: list[Problem] = []  # mesh references that leave the robot's folders, or devices
    meshes: dict[str, list[MeshMaker]] = {}
    notes: list[str] = []
    collision_only = []
    for name in order:
        link = robot.links[name]
        inertial = link.inertial
        if inertial is not None and inertial.mass > MASSLESS and not inertial.inertia.any():
            # a point mass (a sensor's 0.1 kg): kept, with the inertia of a 1 µm ball, which
            # every engine accepts and no dynamics notices (2/5 m r² = 4e-14 kg m² for 0.1 kg)
            tiny = 0.4 * inertial.mass * POINT_RADIUS**2 * np.eye(3)
            inertial = replace(inertial, inertia=tiny)
            decide[f"dynamics.{link_name[name]}"] = (
                f"a point mass ({inertial.mass:g} kg, zero inertia): given the inertia of a "
                f"{POINT_RADIUS * 1e6:g} µm ball"
            )
        problem = None if inertial is None else inertia_problem(inertial.inertia, "kg*m^2")
        if inertial is not None and inertial.mass > MASSLESS and problem:
            decide[f"dynamics.{link_name[name]}"] = (
                f"not imported: the URDF's inertia ({inertial.mass:g} kg) is no rigid body's: "
                f"{problem}"
            )
        elif inertial is not None and inertial.mass > MASSLESS:
            com = world[name] @ inertial.origin
            R = com[:3, :3]
            I = R @ inertial.inertia @ R.T
            dynamics[link_name[name]] = dynamics_entry(inertial.mass, com[:3, 3], I)
        if link.visuals and urdf is not None:
            hostile += _hostile_meshes(link.visuals, urdf, package_dirs, label, name)
            meshes[link_name[name]] = [
                partial(_placed, v, world[name] @ v.origin, urdf, package_dirs, notes)
                for v in link.visuals
            ]
        elif link.collisions:
            collision_only.append(name)
    if hostile:
        raise ModelError(hostile)
    if collision_only:
        decide["meshes"] = (
            f"{len(collision_only)} links have collision geometry only "
            f"({', '.join(collision_only[:4])}{', ...' if len(collision_only) > 4 else ''}): "
            "not imported (exports derive collision from the visual mesh)"
        )
    kinds: dict[str, int] = {}
    for item in robot.not_held:
        kind = item.split(">")[0] + ">"
        kinds[kind] = kinds.get(kind, 0) + 1
    for kind, count in kinds.items():
        decide[f"urdf {kind[1:-1]}"] = (
            f"{count} {kind} element(s) not imported: no place in a model folder"
        )
    spec = robot_spec(
        f"Imported by cad2sim import-urdf from {label} (robot {robot.name}).",
        identifier(robot.name),
        [link_name[n] for n in order],
        joints,
        couplings,
        decide,
    )
    notes[:0] = [
        f"{label}: {len(order)} links, {len(order) - 1} joints, {len(frame_links)} frames of "
        f"interest, {len(couplings)} mimic couplings"
    ]
    if decide:
        notes.append(f"{len(decide)} things the file holds are listed in the spec's draft: section")
    return Draft(spec, frames, dynamics, meshes, link_frames, joint_keys, link_name, notes)


def _is_frame(robot: UrdfRobot, joint: UrdfJoint, children: dict[str, list[UrdfJoint]]) -> bool:
    """A leaf on a fixed joint with no mass and no geometry: a frame, not a body."""
    link = robot.links[joint.child]
    massless = link.inertial is None or link.inertial.mass <= MASSLESS
    return (
        joint.type == "fixed"
        and massless
        and not link.visuals
        and not link.collisions
        and not children.get(joint.child)
    )


def _mimic_root(robot: UrdfRobot, joint: UrdfJoint) -> tuple[str, float, float]:
    """The joint a mimic chain ends at, with the composed multiplier and offset."""
    by_name = {j.name: j for j in robot.joints}
    assert joint.mimic is not None
    leader, factor, offset = joint.mimic
    seen = {joint.name}
    while leader in by_name and by_name[leader].mimic is not None and leader not in seen:
        seen.add(leader)
        next_leader, f, o = by_name[leader].mimic  # type: ignore[misc]
        leader, factor, offset = next_leader, factor * f, factor * o + offset
    return leader, factor, offset


def _hostile_meshes(
    visuals: list[Visual], urdf: Path, package_dirs: tuple[Path, ...], label: str, link: str
) -> list[Problem]:
    """The mesh references of a link that a stranger's file must not make cad2sim read: out of
    the URDF's and the packages' folders (``../``, symlinks, absolute paths), or not a regular
    file (a FIFO, /dev/zero).  A reference that is merely missing is a note, not one of these."""
    out = []
    for visual in visuals:
        if visual.kind != "mesh":
            continue
        where = f"link {shown_name(link)} mesh {_label(visual.filename)}"
        found = resolve(visual.filename, urdf, package_dirs)
        if isinstance(found, str):
            if "refused" in found:
                out.append(Problem(label, where, found))
            continue
        refusal = files.problem(found)
        if refusal is not None and found.exists():
            out.append(Problem(label, where, refusal))
    return out


def _placed(
    visual: Visual, pose: Array, urdf: Path, package_dirs: tuple[Path, ...], notes: list[str]
) -> trimesh.Trimesh | None:
    """A visual's shape at ``pose`` (model coordinates), or None and a note saying why."""
    shape = _shape(visual, urdf, package_dirs, notes)
    if shape is not None:
        shape.apply_transform(pose)
    return shape


def _shape(
    visual: Visual, urdf: Path, package_dirs: tuple[Path, ...], notes: list[str]
) -> trimesh.Trimesh | None:
    import trimesh

    if visual.kind == "box":
        return trimesh.creation.box(extents=visual.size)
    if visual.kind == "cylinder":
        radius, length = visual.size
        return trimesh.creation.cylinder(radius=radius, height=length)
    if visual.kind == "sphere":
        return trimesh.creation.icosphere(radius=visual.size[0])
    found = resolve(visual.filename, urdf, package_dirs)
    if isinstance(found, str):
        notes.append(f"mesh {_label(visual.filename)} not imported: {found}")
        return None
    status = found.stat()
    loaded = _mesh_file(found, status.st_mtime_ns, status.st_size)
    if isinstance(loaded, str):
        notes.append(f"mesh {_label(visual.filename)} not imported: {loaded}")
        return None
    mesh = loaded.copy()
    mesh.apply_scale(visual.scale)
    return mesh


@lru_cache(maxsize=256)
def _mesh_file(path: Path, mtime: int, size: int) -> trimesh.Trimesh | str:
    """The mesh in ``path``, read once however many links share it (a quadruped's four legs),
    or why it cannot be read (a stranger's mesh: any reader failure is a reason, not a crash);
    ``mtime`` and ``size`` key the cache, so a changed file is read again."""
    import trimesh

    try:
        data = files.read_bytes(path)
    except files.UnreadableFileError as error:
        return str(error)
    try:
        kind = path.suffix[1:].lower()
        mesh = trimesh.load(io.BytesIO(data), file_type=kind, force="mesh", process=False)
    except Exception as error:
        return inert(f"{type(error).__name__}: {error}")[:160]
    if not isinstance(mesh, trimesh.Trimesh) or mesh.is_empty:
        return "no triangles"
    return mesh


def resolve(filename: str, urdf: Path, package_dirs: tuple[Path, ...]) -> Path | str:
    """The file a URDF mesh reference names: ``package://pkg/...`` in a ``--package-dir`` or
    an ancestor folder named ``pkg`` (or holding it), ``file://`` or a path beside the URDF.
    A string says why there is none: missing (a note), or — for a file that is there — one that
    leaves the package (or the URDF's and the packages' folders) through ``../``, a symlink or
    an absolute path: refused."""
    base = urdf.resolve().parent
    refused = "outside the URDF's folder and the package folders: refused"
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        roots = [d / package for d in package_dirs] + [d for d in package_dirs if d.name == package]
        for ancestor in (base, *base.parents):
            roots += [ancestor] if ancestor.name == package else [ancestor / package]
        for root in roots:
            raw = root / rest
            if not raw.exists():
                continue
            candidate = raw.resolve()
            return candidate if candidate.is_relative_to(root.resolve()) else refused
        return f"package {shown_name(package)} not found (give its folder with --package-dir)"
    raw = Path(filename[len("file://") :]) if filename.startswith("file://") else base / filename
    if not raw.exists():
        return "no such file"
    candidate = raw.resolve()
    allowed = [base, *(d.resolve() for d in package_dirs)]
    if not any(candidate.is_relative_to(root) for root in allowed):
        return refused
    return candidate  # io.files says whether it is a regular file


def _label(filename: str) -> str:
    """A mesh reference as a note shows it: its end, where the file's own name is."""
    text = inert(filename)
    return text if len(text) <= 100 else "..." + text[-97:]
