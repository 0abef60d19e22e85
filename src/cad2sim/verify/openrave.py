"""A strict reader of the OpenRAVE XML cad2sim writes, and forward kinematics from it alone.

OpenRAVE cannot be installed here, so this applies its reader's rules (docs/openrave-format.md) and
refuses everything OpenRAVE would silently misread: unknown tags (it drops them), bodies after
joints, unknown body references, missing or zero axes (its default axis is zero), joint types other
than hinge/slider (they become hinges), limits that are not 2 numbers with lower <= upper, masses
that are not ``custom`` with total, com and inertia (it would use 1 kg), mimic equations naming
unknown joints or with joint names inside function names (its substitution is textual).

FK is rebuilt the way OpenRAVE does it: the written poses are the zero configuration; a joint moves
its child about (or along) its axis through its anchor, both fixed in the parent at their zero
pose; mimic joints are evaluated from their equations; passive joints without one stay at zero.
"""

from __future__ import annotations

import ast
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cad2sim.ground.errors import Cad2SimError
from cad2sim.ground.transforms import Array, from_rt, invert

BODY_TAGS = {"translation", "rotationmat", "quat", "geom", "mass", "offsetfrom"}
JOINT_TAGS = {"body", "offsetfrom", "axis", "anchor", "limits", "limitsrad", "maxvel", "maxtorque"}
JOINT_ATTRIBUTES = {"name", "type", "enable", "circular", "mimic_pos", "mimic_vel"}
MANIPULATOR_TAGS = {"base", "effector", "translation", "rotationmat", "quat", "direction"}
FUNCTIONS = {
    "cos": math.cos,
    "sin": math.sin,
    "tan": math.tan,
    "atan2": math.atan2,
    "sqrt": math.sqrt,
    "acos": math.acos,
    "asin": math.asin,
    "atan": math.atan,
    "abs": abs,
    "exp": math.exp,
    "log": math.log,
}


class OpenRaveFormatError(Cad2SimError):
    """The file breaks a rule of OpenRAVE's reader (it would misread or reject it)."""


@dataclass
class RaveJoint:
    name: str
    kind: str  # hinge or slider
    parent: str
    child: str
    axis: Array  # world axes, at the zero configuration
    anchor: Array
    active: bool
    limits: tuple[float, float] | None
    mimic: str | None


@dataclass
class RaveManipulator:
    name: str
    base: str
    effector: str
    tool: Array  # T_effector_tool


@dataclass
class RaveRobot:
    bodies: dict[str, Array] = field(default_factory=dict)  # zero pose of each body
    joints: list[RaveJoint] = field(default_factory=list)
    manipulators: list[RaveManipulator] = field(default_factory=list)

    def fk(self, values: dict[str, Array]) -> dict[str, Array]:
        """World pose (N, 4, 4) of every body for active joint values (name -> (N,))."""
        n = len(next(iter(values.values()))) if values else 1
        joint_values = dict(values)
        poses = {self.root: np.broadcast_to(self.bodies[self.root], (n, 4, 4))}
        pending = list(self.joints)
        while pending:
            progressed = False
            for joint in list(pending):
                if joint.parent not in poses or not self._ready(joint, joint_values):
                    continue
                q = self._value(joint, joint_values, n)
                joint_values[joint.name] = q
                poses[joint.child] = (
                    poses[joint.parent]
                    @ invert(self.bodies[joint.parent])
                    @ _motion(joint, q)
                    @ self.bodies[joint.child]
                )
                pending.remove(joint)
                progressed = True
            if not progressed:
                names = ", ".join(j.name for j in pending)
                raise OpenRaveFormatError(f"joints {names} cannot be reached from the root body")
        return poses

    @property
    def root(self) -> str:
        return next(iter(self.bodies))

    def _ready(self, joint: RaveJoint, values: dict[str, Array]) -> bool:
        return joint.mimic is None or all(name in values for name in _names(joint.mimic))

    def _value(self, joint: RaveJoint, values: dict[str, Array], n: int) -> Array:
        if joint.mimic is not None:
            return np.asarray(_evaluate(joint.mimic, values), dtype=float) * np.ones(n)
        if joint.active:
            if joint.name not in values:
                raise OpenRaveFormatError(f"no value given for active joint {joint.name}")
            return values[joint.name]
        return np.zeros(n)  # a passive joint without mimic keeps its (zero) value


def read_openrave(path: Path) -> RaveRobot:
    """Parse and check a robot file; raise with every rule it breaks."""
    problems: list[str] = []
    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as error:
        raise OpenRaveFormatError(f"{path.name}: not well-formed XML: {error}") from None
    robot = RaveRobot()
    if root.tag.lower() != "robot":
        problems.append(f"root element is <{root.tag}>, expected <Robot>")
    kinbodies = [c for c in root if c.tag.lower() == "kinbody"]
    for child in root:
        if child.tag.lower() not in ("kinbody", "manipulator"):
            problems.append(f"<{child.tag}> under <Robot> would be ignored by OpenRAVE")
    if len(kinbodies) != 1:
        problems.append(f"expected one <KinBody> in <Robot>, found {len(kinbodies)}")
    else:
        _read_kinbody(kinbodies[0], robot, path.parent, problems)
    for node in root:
        if node.tag.lower() == "manipulator":
            _read_manipulator(node, robot, problems)
    if problems:
        raise OpenRaveFormatError(f"{path.name}: " + "; ".join(problems))
    return robot


def _read_kinbody(node: ET.Element, robot: RaveRobot, folder: Path, problems: list[str]) -> None:
    seen_joint = False
    lower_names: set[str] = set()
    joint_nodes = []
    for child in node:
        tag = child.tag.lower()
        if tag == "body":
            if seen_joint:
                problems.append(
                    f"body {child.get('name')} comes after a joint; OpenRAVE needs "
                    f"every body declared first"
                )
            name = child.get("name", "")
            if name.lower() in lower_names:
                problems.append(f"body {name} is declared twice (OpenRAVE merges them)")
            lower_names.add(name.lower())
            robot.bodies[name] = _read_body(child, folder, problems)
        elif tag == "joint":
            seen_joint = True
            joint_nodes.append(child)
        elif tag == "adjacent":
            names = (child.text or "").split()
            if len(names) != 2 or any(n not in robot.bodies for n in names):
                problems.append(f"<adjacent>{child.text}</adjacent> does not name two bodies")
        else:
            problems.append(f"<{child.tag}> in <KinBody> would be ignored by OpenRAVE")
    names = [j.get("name", "") for j in joint_nodes]
    for joint in joint_nodes:
        parsed = _read_joint(joint, robot, names, problems)
        if parsed is not None:
            robot.joints.append(parsed)


def _read_body(node: ET.Element, folder: Path, problems: list[str]) -> Array:
    name = node.get("name")
    for child in node:
        if child.tag.lower() not in BODY_TAGS:
            problems.append(f"body {name}: <{child.tag}> would be ignored")
    T = _transform(node, f"body {name}", problems)
    masses = [c for c in node if c.tag.lower() == "mass"]
    if len(masses) != 1 or masses[0].get("type") != "custom":
        problems.append(f'body {name}: needs one <Mass type="custom"> (else OpenRAVE uses 1 kg)')
    else:
        mass = {c.tag.lower(): _floats(c.text) for c in masses[0]}
        sizes = {"total": 1, "com": 3, "inertia": 9}
        if {k: len(mass.get(k, [])) for k in sizes} != sizes:
            problems.append(f"body {name}: <Mass> needs total (1), com (3) and inertia (9 numbers)")
        elif (
            mass["total"][0] <= 0
            or np.linalg.eigvalsh(np.reshape(mass["inertia"], (3, 3))).min() <= 0
        ):
            problems.append(f"body {name}: mass and principal inertias must be positive")
    for geom in (c for c in node if c.tag.lower() == "geom"):
        if geom.get("type") != "trimesh":
            problems.append(f"body {name}: only trimesh geoms are written by cad2sim")
        for mesh in geom:
            if mesh.tag.lower() not in ("render", "data"):
                problems.append(f"body {name}: <{mesh.tag}> in <Geom> would be ignored")
            elif not (folder / (mesh.text or "").split()[0]).is_file():
                problems.append(
                    f"body {name}: mesh {mesh.text} not found (OpenRAVE drops the geometry)"
                )
    return T


def _read_joint(
    node: ET.Element, robot: RaveRobot, names: list[str], problems: list[str]
) -> RaveJoint | None:
    name = node.get("name", "")
    where = f"joint {name}"
    for attribute in node.attrib:
        if attribute.lower() not in JOINT_ATTRIBUTES:
            problems.append(f"{where}: attribute {attribute} would be ignored")
    for child in node:
        if child.tag.lower() not in JOINT_TAGS:
            problems.append(f"{where}: <{child.tag}> would be ignored")
    kind = node.get("type", "hinge")
    if kind not in ("hinge", "slider"):
        problems.append(
            f"{where}: type {kind!r} is not hinge or slider (OpenRAVE would read a hinge)"
        )
        return None
    for function in FUNCTIONS:
        if name and name.lower() in function:
            problems.append(f"{where}: its name occurs inside the function name {function}")
    bodies = [c.text or "" for c in node if c.tag.lower() == "body"]
    offset = [c.text or "" for c in node if c.tag.lower() == "offsetfrom"]
    if len(bodies) != 2 or any(b not in robot.bodies for b in bodies):
        problems.append(f"{where}: needs two declared <Body> names, found {bodies}")
        return None
    if len(offset) != 1 or offset[0] not in robot.bodies:
        problems.append(f"{where}: needs <offsetfrom> naming a declared body, found {offset}")
        return None
    axis = _one(node, "axis", 3, where, problems)
    if axis is None or np.linalg.norm(axis) < 1e-12:
        problems.append(f"{where}: needs a non-zero <axis> (OpenRAVE's default is zero)")
        return None
    anchor = _one(node, "anchor", 3, where, problems) if kind == "hinge" else np.zeros(3)
    if anchor is None:
        problems.append(f"{where}: a hinge needs an <anchor>")
        return None
    limit_nodes = [c for c in node if c.tag.lower() in ("limits", "limitsrad")]
    limits = None
    if limit_nodes:
        values = _floats(limit_nodes[0].text)
        if len(values) != 2 or values[0] > values[1]:
            problems.append(f"{where}: limits must be 2 numbers, lower <= upper; found {values}")
        else:
            limits = (values[0], values[1])
    circular = node.get("circular") == "true"
    enable = node.get("enable", "true") not in ("false", "0")
    if not circular and limits is None and kind == "hinge" and enable:
        problems.append(f'{where}: an unlimited hinge must be circular="true" (else ±π)')
    mimic = node.get("mimic_pos")
    if mimic is not None:
        unknown = [n for n in _names(mimic) if n not in names]
        if unknown:
            problems.append(f"{where}: mimic_pos names unknown joints {unknown}")
        if not node.get("mimic_vel", "").startswith("|"):
            problems.append(f"{where}: mimic_pos needs mimic_vel of the form '|joint expr'")
    T_offset = robot.bodies[offset[0]]
    R, p = T_offset[:3, :3], T_offset[:3, 3]
    axis = axis / np.linalg.norm(axis)
    return RaveJoint(
        name,
        kind,
        bodies[0],
        bodies[1],
        R @ axis,
        R @ anchor + p,
        enable and mimic is None,
        limits,
        mimic,
    )


def _read_manipulator(node: ET.Element, robot: RaveRobot, problems: list[str]) -> None:
    name = node.get("name", "")
    for child in node:
        if child.tag.lower() not in MANIPULATOR_TAGS:
            problems.append(f"manipulator {name}: <{child.tag}> would be ignored")
    links = {c.tag.lower(): c.text or "" for c in node if c.tag.lower() in ("base", "effector")}
    if set(links) != {"base", "effector"} or any(v not in robot.bodies for v in links.values()):
        problems.append(f"manipulator {name}: needs <base> and <effector> naming bodies")
        return
    tool = _transform(node, f"manipulator {name}", problems)
    robot.manipulators.append(RaveManipulator(name, links["base"], links["effector"], tool))


def _transform(node: ET.Element, where: str, problems: list[str]) -> Array:
    translations = [c for c in node if c.tag.lower() == "translation"]
    rotations = [c for c in node if c.tag.lower() in ("rotationmat", "quat")]
    if len(translations) != 1 or len(rotations) != 1:
        problems.append(
            f"{where}: write one <Translation> and one <RotationMat> (OpenRAVE "
            f"compounds several in a way that is easy to get wrong)"
        )
        return np.eye(4)
    t = _floats(translations[0].text)
    r = _floats(rotations[0].text)
    if len(t) != 3 or len(r) != 9:
        problems.append(f"{where}: <Translation> needs 3 numbers, <RotationMat> 9")
        return np.eye(4)
    R = np.reshape(r, (3, 3))
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-9:
        problems.append(f"{where}: <RotationMat> is not a rotation")
    return from_rt(R, t)


def _one(node: ET.Element, tag: str, size: int, where: str, problems: list[str]) -> Array | None:
    found = [c for c in node if c.tag.lower() == tag]
    if not found:
        return None
    values = _floats(found[0].text)
    if len(values) != size:
        problems.append(f"{where}: <{tag}> needs {size} numbers, found {len(values)}")
        return None
    return np.array(values)


def _floats(text: str | None) -> list[float]:
    try:
        return [float(v) for v in (text or "").split()]
    except ValueError:
        return []


def _motion(joint: RaveJoint, q: Array) -> Array:
    """The joint's motion in world axes at the zero configuration, (N, 4, 4)."""
    a = joint.axis
    if joint.kind == "slider":
        out = np.repeat(np.eye(4)[None], len(q), axis=0)
        out[:, :3, 3] = q[:, None] * a
        return out
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    s, c = np.sin(q)[:, None, None], np.cos(q)[:, None, None]
    R = np.eye(3) + s * K + (1 - c) * (K @ K)  # Rodrigues
    out = np.repeat(np.eye(4)[None], len(q), axis=0)
    out[:, :3, :3] = R
    out[:, :3, 3] = joint.anchor - R @ joint.anchor
    return out


def _names(expression: str) -> list[str]:
    tree = ast.parse(expression, mode="eval")
    return sorted({n.id for n in ast.walk(tree) if isinstance(n, ast.Name)} - set(FUNCTIONS))


def _evaluate(expression: str, values: dict[str, Array]) -> Array:
    """Evaluate a mimic equation (fparser arithmetic with ^ for powers) on arrays of values."""
    tree = ast.parse(expression.replace("^", "**"), mode="eval")
    operators = {
        ast.Add: np.add,
        ast.Sub: np.subtract,
        ast.Mult: np.multiply,
        ast.Div: np.divide,
        ast.Pow: np.power,
    }
    functions = {
        "cos": np.cos,
        "sin": np.sin,
        "tan": np.tan,
        "atan2": np.arctan2,
        "sqrt": np.sqrt,
        "acos": np.arccos,
        "asin": np.arcsin,
        "atan": np.arctan,
        "abs": np.abs,
        "exp": np.exp,
        "log": np.log,
    }

    def walk(node: ast.AST) -> Array:
        if isinstance(node, ast.Expression):
            return walk(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
            return np.asarray(float(node.value))
        if isinstance(node, ast.Name):
            return values[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in operators:
            return operators[type(node.op)](walk(node.left), walk(node.right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            value = walk(node.operand)
            return -value if isinstance(node.op, ast.USub) else value
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Name)
            and node.func.id in functions
        ):
            return functions[node.func.id](*[walk(a) for a in node.args])
        raise OpenRaveFormatError(
            f"mimic equation {expression!r}: {ast.dump(node)} is not arithmetic cad2sim writes"
        )

    return walk(tree)
