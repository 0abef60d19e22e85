"""Read a URDF robot: links (inertials, visual geometry), joints (origin, axis, limits, mimic),
and what a model folder cannot hold, as plain records in SI, and as the neutral robot record
(:func:`urdf_record`) every robot import is planned from.

The file comes from strangers: it is read through :mod:`cad2sim.ground.files` (a regular file of a
bounded size), a document type declaration is refused before parsing (URDF needs none; entity
expansion is how an XML bomb works), and every problem is reported at once, located by element
and name.  A ``.xacro`` file is macro source, not a robot: the message says how to expand it.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import shown, shown_name
from cad2sim.ground.transforms import Array, from_rpy
from cad2sim.io.robots.meshes import label, mesh_shape, primitive, refusal
from cad2sim.io.robots.record import RobotJoint, RobotLink, RobotRecord

if TYPE_CHECKING:
    import trimesh

JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
GEOMETRY = ("mesh", "box", "cylinder", "sphere")
HELD = {"link", "joint", "material"}  # top-level elements a model folder holds
DOCTYPE = re.compile(r"<!DOCTYPE|<!ENTITY", re.I)
DECLARED = re.compile(r"""(<\?xml[^>]*encoding\s*=\s*["'])[^"']*(["'])""")
BOMS = (  # longest first: a UTF-32 mark begins like a UTF-16 one
    (b"\x00\x00\xfe\xff", "utf-32-be"),
    (b"\xff\xfe\x00\x00", "utf-32-le"),
    (b"\xef\xbb\xbf", "utf-8-sig"),
    (b"\xfe\xff", "utf-16-be"),
    (b"\xff\xfe", "utf-16-le"),
)


@dataclass(frozen=True)
class Visual:
    """One visual (or collision) geometry of a link, in the link frame (m)."""

    kind: str  # mesh, box, cylinder, sphere
    origin: Array
    filename: str = ""
    scale: tuple[float, float, float] = (1.0, 1.0, 1.0)
    size: tuple[float, ...] = ()  # box (x, y, z); cylinder (radius, length); sphere (radius,)


@dataclass(frozen=True)
class UrdfInertial:
    mass: float  # kg
    origin: Array  # the COM frame in the link frame
    inertia: Array  # (3, 3) about the COM, in the COM frame's axes, kg m^2


@dataclass
class UrdfLink:
    name: str
    inertial: UrdfInertial | None = None
    visuals: list[Visual] = field(default_factory=list)
    collisions: list[Visual] = field(default_factory=list)


@dataclass(frozen=True)
class UrdfJoint:
    name: str
    type: str
    parent: str
    child: str
    origin: Array  # the joint (and child link) frame in the parent link frame
    axis: Array  # unit, in the joint frame
    limits: tuple[float, float] | None  # rad or m
    velocity: float | None
    effort: float | None
    mimic: tuple[str, float, float] | None  # (leader joint, multiplier, offset)


@dataclass
class UrdfRobot:
    name: str
    links: dict[str, UrdfLink]
    joints: list[UrdfJoint]
    not_held: list[str]  # what the file has that a model folder cannot hold, said in words


def read_urdf(path: Path) -> UrdfRobot:
    """The robot of the URDF file at ``path``.

    Raises:
        ModelError: every problem of the file, located.
    """
    label = path.name
    if path.suffix == ".xacro" or path.name.endswith(".urdf.xacro"):
        raise ModelError(
            [
                Problem(
                    label,
                    "",
                    "is a xacro macro file, not a URDF: expand it first "
                    f"(xacro {shown_name(path.name)} > robot.urdf) and import the result",
                )
            ]
        )
    data = read_markup(path)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as error:
        raise ModelError([Problem(label, "", f"malformed XML: {error}")]) from None
    if root.tag != "robot":
        raise ModelError([Problem(label, "", f"expected a <robot> element, found <{root.tag}>")])
    if root.find("xacro:include") is not None or any("xacro" in k for k in root.attrib):
        raise ModelError(
            [Problem(label, "", "uses xacro macros: expand it first (xacro file > robot.urdf)")]
        )
    reader = _Reader(label)
    robot = UrdfRobot(root.get("name", path.stem), {}, [], [])
    for node in root:
        tag = node.tag if isinstance(node.tag, str) else ""
        if tag == "link":
            link = reader.link(node)
            if link.name in robot.links:
                reader.add(f"link {link.name}", "defined twice")
            robot.links[link.name] = link
        elif tag == "joint":
            joint = reader.joint(node)
            if joint is not None:
                robot.joints.append(joint)
        elif tag not in HELD:
            robot.not_held.append(
                f"<{shown_name(tag or 'comment')}> {shown_name(node.get('name', ''))}".strip()
            )
    for joint in robot.joints:
        for end in (joint.parent, joint.child):
            if end not in robot.links:
                reader.add(
                    f"joint {joint.name}", f"names the link {shown(end)}, which is not defined"
                )
    if reader.problems:
        raise ModelError(reader.problems)
    return robot


def read_markup(path: Path) -> bytes:
    """A robot description's bytes (URDF, MJCF, SDFormat) as UTF-8: a regular file of a
    bounded size, declaring no document type or entities (robot descriptions need none; entity
    expansion is how an XML bomb works) — looked for in the decoded text, so that no encoding
    (UTF-16, UTF-32) hides one.

    Raises:
        ModelError: it is not such a file.
    """
    try:
        data = files.read_bytes(path, files.TEXT_LIMIT)
    except files.UnreadableFileError as error:
        raise ModelError([Problem(path.name, "", str(error))]) from None
    encoding = next((name for bom, name in BOMS if data.startswith(bom)), None)
    if encoding is None and b"\x00" in data[:4096]:
        raise ModelError(
            [
                Problem(
                    path.name,
                    "",
                    "is not UTF-8 text (NUL bytes, no byte order mark): save it as UTF-8",
                )
            ]
        )
    try:
        text = data.decode(encoding or "utf-8")
    except UnicodeDecodeError as error:
        raise ModelError(
            [
                Problem(
                    path.name,
                    "",
                    f"is not {encoding or 'UTF-8'} text: {error.reason} at byte {error.start}",
                )
            ]
        ) from None
    if DOCTYPE.search(text):
        raise ModelError(
            [Problem(path.name, "", "declares a document type or entities: refused (none needed)")]
        )
    if encoding is None:
        return data
    # re-encoded as UTF-8: its declaration says so too
    return DECLARED.sub(r"\1utf-8\2", text.lstrip("\ufeff"), count=1).encode("utf-8")


class _Reader:
    """Reads elements, collecting located problems."""

    def __init__(self, label: str):
        self.label = label
        self.problems: list[Problem] = []

    def add(self, where: str, what: str) -> None:
        self.problems.append(Problem(self.label, where, what))

    def numbers(self, text: str | None, count: int, where: str, default: tuple) -> tuple:
        if text is None:
            return default
        try:
            values = tuple(float(x) for x in text.split())
        except ValueError:
            values = ()
        if len(values) != count or not all(math.isfinite(v) for v in values):
            self.add(where, f"expected {count} finite numbers, found {shown(text)}")
            return default
        return values

    def origin(self, node: ET.Element | None, where: str) -> Array:
        if node is None:
            return np.eye(4)
        xyz = self.numbers(node.get("xyz"), 3, f"{where} origin xyz", (0.0, 0.0, 0.0))
        rpy = self.numbers(node.get("rpy"), 3, f"{where} origin rpy", (0.0, 0.0, 0.0))
        T = from_rpy(*rpy)
        T[:3, 3] = xyz
        return T

    def link(self, node: ET.Element) -> UrdfLink:
        name = node.get("name", "")
        where = f"link {shown_name(name)}"
        if not name:
            self.add("link", "has no name")
        link = UrdfLink(name)
        inertial = node.find("inertial")
        if inertial is not None:
            mass_node = inertial.find("mass")
            mass = self.numbers(
                None if mass_node is None else mass_node.get("value"), 1, f"{where} mass", (0.0,)
            )[0]
            moments = inertial.find("inertia")
            keys = ("ixx", "iyy", "izz", "ixy", "ixz", "iyz")
            values = [
                self.numbers(
                    None if moments is None else moments.get(k, "0"), 1, f"{where} {k}", (0.0,)
                )[0]
                for k in keys
            ]
            ixx, iyy, izz, ixy, ixz, iyz = values
            inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
            if mass < 0:
                self.add(f"{where} mass", f"is negative ({mass:g} kg)")
            link.inertial = UrdfInertial(mass, self.origin(inertial.find("origin"), where), inertia)
        for kind, out in (("visual", link.visuals), ("collision", link.collisions)):
            for shape in node.findall(kind):
                visual = self.geometry(shape, f"{where} {kind}")
                if visual is not None:
                    out.append(visual)
        return link

    def geometry(self, node: ET.Element, where: str) -> Visual | None:
        geometry = node.find("geometry")
        child = None if geometry is None else next(iter(geometry), None)
        if child is None or child.tag not in GEOMETRY:
            self.add(where, f"expected a geometry of {', '.join(GEOMETRY)}")
            return None
        origin = self.origin(node.find("origin"), where)
        if child.tag == "mesh":
            scale = self.numbers(child.get("scale"), 3, f"{where} mesh scale", (1.0, 1.0, 1.0))
            return Visual("mesh", origin, child.get("filename", ""), scale)
        fields = {"box": ("size",), "cylinder": ("radius", "length"), "sphere": ("radius",)}
        if child.tag == "box":
            size = self.numbers(child.get("size"), 3, f"{where} box size", (0.0, 0.0, 0.0))
        else:
            size = tuple(
                self.numbers(child.get(k), 1, f"{where} {child.tag} {k}", (0.0,))[0]
                for k in fields[child.tag]
            )
        return Visual(child.tag, origin, size=size)

    def joint(self, node: ET.Element) -> UrdfJoint | None:
        name = node.get("name", "")
        where = f"joint {shown_name(name)}"
        kind = node.get("type", "")
        if kind not in JOINT_TYPES:
            self.add(where, f"type {shown(kind)}: expected one of {', '.join(JOINT_TYPES)}")
            return None
        parent, child = node.find("parent"), node.find("child")
        if parent is None or child is None:
            self.add(where, "needs a <parent link=...> and a <child link=...>")
            return None
        axis_node = node.find("axis")
        axis = np.array(
            self.numbers(
                None if axis_node is None else axis_node.get("xyz"),
                3,
                f"{where} axis",
                (1.0, 0.0, 0.0),
            )
        )
        largest = float(np.abs(axis).max())
        axis = axis / largest if largest > 0 else axis  # 1e308 components: no overflow
        norm = float(np.linalg.norm(axis))
        if norm < 1e-9:  # a fixed joint's axis means nothing; a moving one's must be given
            if kind not in ("fixed", "floating"):
                self.add(f"{where} axis", "is zero")
            axis, norm = np.array([0.0, 0.0, 1.0]), 1.0
        limit = node.find("limit")
        limits = velocity = effort = None
        if limit is not None:
            lower = self.numbers(limit.get("lower"), 1, f"{where} limit lower", (0.0,))[0]
            upper = self.numbers(limit.get("upper"), 1, f"{where} limit upper", (0.0,))[0]
            bounded = limit.get("lower") is not None or limit.get("upper") is not None
            if kind in ("revolute", "prismatic") and bounded:  # effort, velocity only: unbounded
                limits = (lower, upper)
                if lower > upper:
                    self.add(f"{where} limit", f"lower {lower:g} is above upper {upper:g}")
            if limit.get("velocity") is not None:
                velocity = self.numbers(limit.get("velocity"), 1, f"{where} velocity", (0.0,))[0]
            if limit.get("effort") is not None:
                effort = self.numbers(limit.get("effort"), 1, f"{where} effort", (0.0,))[0]
        elif kind in ("revolute", "prismatic"):
            self.add(where, f"a {kind} joint needs <limit lower upper effort velocity>")
        mimic_node = node.find("mimic")
        mimic = None
        if mimic_node is not None:
            factor = self.numbers(mimic_node.get("multiplier"), 1, f"{where} mimic", (1.0,))[0]
            offset = self.numbers(mimic_node.get("offset"), 1, f"{where} mimic", (0.0,))[0]
            mimic = (mimic_node.get("joint", ""), factor, offset)
        return UrdfJoint(
            name,
            kind,
            parent.get("link", ""),
            child.get("link", ""),
            self.origin(node.find("origin"), where),
            axis / norm,
            limits,
            velocity,
            effort,
            mimic,
        )


def urdf_record(path: Path, package_dirs: tuple[Path, ...] = ()) -> RobotRecord:
    """The URDF robot at ``path`` as the neutral record, at the URDF's zero configuration;
    its meshes found from the file's folder and ``package_dirs``.

    Raises:
        ModelError: every problem of the file, located; a floating or planar joint (no such
            joint between two links); a mesh reference that leaves the allowed folders.
    """
    robot = read_urdf(path)
    label_ = path.name
    problems = [
        Problem(
            label_,
            f"joint {shown_name(j.name)}",
            f"a {j.type} joint: cad2sim has no such "
            "joint between two links (a floating base is the root link itself)",
        )
        for j in robot.joints
        if j.type in ("floating", "planar")
    ]
    world = _world_poses(robot)
    links: dict[str, RobotLink] = {}
    notes: list[str] = []
    for name, link in robot.links.items():
        pose = world.get(name, np.eye(4))
        out = RobotLink(name, pose, collision_only=bool(link.collisions and not link.visuals))
        if link.inertial is not None:
            com = pose @ link.inertial.origin
            R = com[:3, :3]
            out.mass, out.com = link.inertial.mass, com[:3, 3]
            out.inertia = R @ link.inertial.inertia @ R.T
        for visual in link.visuals:
            if visual.kind == "mesh":
                why = refusal(visual.filename, path, package_dirs)
                if why is not None:
                    where = f"link {shown_name(name)} mesh {label(visual.filename)}"
                    problems.append(Problem(label_, where, why))
            placement = pose @ visual.origin
            out.shapes.append(partial(_shape, visual, placement, path, package_dirs, notes))
        links[name] = out
    if problems:
        raise ModelError(problems)
    joints = [
        RobotJoint(
            j.name,
            j.type,
            "revolute" if j.type == "continuous" else j.type,
            j.parent,
            j.child,
            world.get(j.child, np.eye(4)),
            None if j.type == "fixed" else j.axis,
            None if j.type == "continuous" else j.limits,
            j.velocity,
            j.effort,
            j.mimic,
        )
        for j in robot.joints
    ]
    decide: dict[str, str] = {}
    kinds: dict[str, int] = {}
    for item in robot.not_held:
        kind = item.split(">")[0] + ">"
        kinds[kind] = kinds.get(kind, 0) + 1
    for kind, count in kinds.items():
        decide[f"urdf {kind[1:-1]}"] = (
            f"{count} {kind} element(s) not imported: no place in a model folder"
        )
    return RobotRecord(
        "URDF",
        label_,
        robot.name,
        "at the URDF's zero configuration",
        links,
        joints,
        decide=decide,
        notes=notes,
    )


def _world_poses(robot: UrdfRobot) -> dict[str, Array]:
    """Each link's pose at the zero configuration, walking from the links no joint enters (a
    broken tree is the planner's to report: links on a cycle are left out here)."""
    children: dict[str, list[UrdfJoint]] = {}
    entered = set()
    for joint in robot.joints:
        children.setdefault(joint.parent, []).append(joint)
        entered.add(joint.child)
    world = {name: np.eye(4) for name in robot.links if name not in entered}
    stack = list(world)
    while stack:
        name = stack.pop()
        for joint in children.get(name, []):
            if joint.child not in world:
                world[joint.child] = world[name] @ joint.origin
                stack.append(joint.child)
    return world


def _shape(
    visual: Visual, pose: Array, urdf: Path, package_dirs: tuple[Path, ...], notes: list[str]
) -> trimesh.Trimesh | None:
    """A visual's shape at ``pose`` (world coordinates), or None and a note saying why."""
    if visual.kind == "mesh":
        shape = mesh_shape(visual.filename, np.array(visual.scale), urdf, package_dirs, notes)
    else:
        shape = primitive(visual.kind, visual.size)
    if shape is not None:
        shape.apply_transform(pose)
    return shape
