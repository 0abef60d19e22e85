"""Denavit–Hartenberg parameters of a serial chain, derived from its two-frame model.

The two-frame model gives every joint axis as a line at the zero configuration (origin and z of
``F_i_j_j``).  DH frames are then built the textbook way — z on the joint axes, x along the common
normal of consecutive axes (through their intersection if they meet, through the previous origin if
they are parallel) — and each frame-to-frame transform is read as DH parameters.  A fixed base
transform (world to DH frame 0) and a tool transform (last DH frame to the chosen frame) complete
the model, so that

    classic:  T_world_tool(q) = B · Π_i Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i) · T
    modified: T_world_tool(q) = B · Π_i Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i) · T

with θ_i = θ_i⁰ + q_i for revolute joints and d_i = d_i⁰ + q_i for prismatic ones.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cad2sim.ground.transforms import Array, invert
from cad2sim.model.graph import BASE, children
from cad2sim.model.model import Model


@dataclass(frozen=True)
class DHRow:
    joint: str  # the cad2sim joint, "i-j"
    kind: str  # revolute or prismatic
    theta: float  # rad, at the zero configuration
    d: float  # m
    a: float  # m
    alpha: float  # rad


@dataclass(frozen=True)
class DHTable:
    convention: str  # "classic" or "modified"
    rows: tuple[DHRow, ...]
    base: Array  # T_world_frame0
    tool: Array  # T_frameN_tool
    tool_frame: str


def serial_chain(model: Model) -> tuple[list[str], str | None]:
    """The chain's joints from the base, or (joints found, why there is no DH table)."""
    if model.substructures:
        return [], "it has closed loops"
    below = children(model.tree)
    chain: list[str] = []
    link = BASE
    while link in below:
        if len(below[link]) > 1:
            return chain, f"link {model.link[link].name} branches (a tree, not a chain)"
        child = below[link][0]
        joint = model.joint[(link, child)]
        if joint.type not in ("revolute", "prismatic"):
            return (
                chain,
                f"joint {joint.label} is {joint.type}; DH describes revolute and "
                f"prismatic joints only",
            )
        chain.append(joint.label)
        link = child
    return chain, None


def dh_table(model: Model, convention: str, tool_frame: str | None = None) -> DHTable:
    """The chain's DH table in ``convention`` ("classic" or "modified"), ending at
    ``tool_frame`` (default: the last frame listed on the last link).

    Raises:
        ValueError: the model is not a serial chain of revolute and prismatic joints.
    """
    chain, why = serial_chain(model)
    if why is not None:
        raise ValueError(f"{model.name} has no DH parameters: {why}")
    joints = [model.joint[(int(label.split("-")[0]), int(label.split("-")[1]))] for label in chain]
    axes = [model.frame[j.frame(j.key[1])].pose for j in joints]  # z and a point of each axis
    last = joints[-1].key[1]
    if tool_frame is None:
        on_last = [f.name for f in model.frames if f.link == last]
        tool_frame = on_last[-1]
    tool_pose = model.frame[tool_frame].pose
    tol = model.tolerances
    frames = _frames(axes, tool_pose, convention, tol.position, tol.angle)
    rows = []
    for n, joint in enumerate(joints):
        T = invert(frames[n]) @ frames[n + 1]
        rows.append(_row(T, convention, joint.label, joint.type))
    table = DHTable(convention, tuple(rows), frames[0], invert(frames[-1]) @ tool_pose, tool_frame)
    if np.abs(dh_fk(table, np.zeros(len(rows))) - tool_pose).max() > 10 * tol.position:
        raise ValueError(f"{model.name}: the DH frames do not reproduce the CAD pose")  # a bug
    return table


def dh_fk(table: DHTable, q: Array) -> Array:
    """The tool pose from the table at coordinates q (dof,): the convention's product."""
    T = table.base.copy()
    for row, value in zip(table.rows, q, strict=True):
        theta = row.theta + (value if row.kind == "revolute" else 0.0)
        d = row.d + (value if row.kind == "prismatic" else 0.0)
        if table.convention == "classic":
            T = T @ _rz(theta) @ _t(2, d) @ _t(0, row.a) @ _rx(row.alpha)
        else:
            T = T @ _rx(row.alpha) @ _t(0, row.a) @ _rz(theta) @ _t(2, d)
    return T @ table.tool


def _frames(
    axes: list[Array], tool: Array, convention: str, gap: float, angle: float
) -> list[Array]:
    """DH frames at the zero configuration, n + 1 of them for n joints.  Axes closer than ``gap``
    (m) meet, axes within ``angle`` (rad) are parallel: the CAD's placement tolerances."""
    lines = [(T[:3, 3], T[:3, 2]) for T in axes]

    def _normal(
        first: tuple[Array, Array], second: tuple[Array, Array], near: Array
    ) -> tuple[Array, Array, Array | None]:
        return common_normal(first, second, near, gap, angle)

    n = len(lines)
    foot = _foot(lines[-1], tool[:3, 3])  # the last frame sits on the last axis, below the tool
    if convention == "classic":  # frame k on the axis of joint k + 1
        if n == 1:
            first = _frame(foot, lines[0][1], None, tool)
            return [first, _last_classic(lines[0], first, tool, gap)]
        start, _, x = _normal(lines[0], lines[1], lines[0][0])
        frames = [_frame(start, lines[0][1], x, tool)]
        for k in range(1, n):
            _, origin, x = _normal(lines[k - 1], lines[k], frames[-1][:3, 3])
            frames.append(
                _frame(origin, lines[k][1], x if x is not None else frames[-1][:3, 0], tool)
            )
        frames.append(_last_classic(lines[-1], frames[-1], tool, gap))
        return frames
    frames = []  # modified: frame k on the axis of joint k, x towards the next axis
    near = lines[0][0]
    for k in range(n - 1):
        origin, near, x = _normal(lines[k], lines[k + 1], near)
        frames.append(
            _frame(
                origin,
                lines[k][1],
                x if x is not None else (frames[-1][:3, 0] if frames else None),
                tool,
            )
        )
    frames.append(_frame(foot, lines[-1][1], frames[-1][:3, 0] if frames else None, tool))
    return [frames[0].copy(), *frames]  # frame 0 coincides with frame 1 at the zero pose


def _last_classic(line: tuple[Array, Array], previous: Array, tool: Array, gap: float) -> Array:
    """The last classic DH frame: at the tool's origin when it is off the last axis (x from the
    axis towards it, so the offset is a link length a_n), else on the axis below the tool."""
    foot = _foot(line, tool[:3, 3])
    offset = tool[:3, 3] - foot
    if np.linalg.norm(offset) <= gap:
        return _frame(foot, line[1], previous[:3, 0], tool)
    x = offset / np.linalg.norm(offset)
    z = tool[:3, 2] - (tool[:3, 2] @ x) * x
    if np.linalg.norm(z) < 1e-6:
        z = line[1]
    T = _frame(tool[:3, 3], z, x, tool)
    return T


def _foot(line: tuple[Array, Array], point: Array) -> Array:
    p, z = line
    return p + z * ((point - p) @ z)


def common_normal(
    first: tuple[Array, Array], second: tuple[Array, Array], near: Array, gap: float, angle: float
) -> tuple[Array, Array, Array | None]:
    """The common normal of two axes: its feet on the first and on the second, and its direction
    from the first to the second (None when the axes coincide).  Parallel axes have a normal
    everywhere: the one through ``near``'s foot on the first is taken."""
    (p, u), (q, v) = first, second
    cross = np.cross(u, v)
    if np.linalg.norm(cross) < angle:
        a = _foot(first, near)
        b = _foot(second, a)
        offset = b - a
        return a, b, offset / np.linalg.norm(offset) if np.linalg.norm(offset) > gap else None
    w = p - q
    uv = u @ v
    s = (uv * (v @ w) - (u @ w)) / (1 - uv**2)
    t = ((v @ w) - uv * (u @ w)) / (1 - uv**2)
    a, b = p + s * u, q + t * v
    offset = b - a
    if np.linalg.norm(offset) < gap:  # intersecting axes: x along u × v
        return a, b, cross / np.linalg.norm(cross)
    return a, b, offset / np.linalg.norm(offset)


def _frame(origin: Array, z: Array, x: Array | None, tool: Array) -> Array:
    z = z / np.linalg.norm(z)
    if x is None or np.linalg.norm(x - (x @ z) * z) < 1e-9:
        x = tool[:3, 0]  # any x will do: take the tool's, else a world axis
        if np.linalg.norm(x - (x @ z) * z) < 1e-6:
            x = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = x - (x @ z) * z
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
    T[:3, 3] = origin
    return T


def _row(T: Array, convention: str, joint: str, kind: str) -> DHRow:
    R, p = T[:3, :3], T[:3, 3]
    if convention == "classic":  # Rz(θ) Tz(d) Tx(a) Rx(α)
        theta = float(np.arctan2(R[1, 0], R[0, 0]))
        alpha = float(np.arctan2(R[2, 1], R[2, 2]))
        a = float(p[0] * np.cos(theta) + p[1] * np.sin(theta))
        return DHRow(joint, kind, theta, float(p[2]), a, alpha)
    # Rx(α) Tx(a) Rz(θ) Tz(d)
    alpha = float(np.arctan2(-R[1, 2], R[2, 2]))
    theta = float(np.arctan2(-R[0, 1], R[0, 0]))
    a = float(p[0])
    d = float(-p[1] * np.sin(alpha) + p[2] * np.cos(alpha))
    return DHRow(joint, kind, theta, d, a, alpha)


def _rz(a: float) -> Array:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rx(a: float) -> Array:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _t(axis: int, value: float) -> Array:
    T = np.eye(4)
    T[axis, 3] = value
    return T
