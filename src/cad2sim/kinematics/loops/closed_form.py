"""Closed-form solvers for the standard planar loops: four-bar, parallelogram, slider-crank.

Each reads its loop's geometry from the CAD zero configuration — link lengths, the plane, the
direction of every joint axis, and which of the two assembly branches the CAD shows — and then
solves any input exactly with circle intersections.  They are the reference the numeric solver is
tested against, and faster than it.

Angles: every link's rotation φ in the loop's plane is measured relative to its zero pose, about
the plane normal n (the ground link's φ is 0).  A revolute joint J_ij whose axis is s·n (s = ±1)
then has q_ij = s·(φ_j − φ_i); a prismatic joint's variable is the slide along its own axis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cad2sim.kinematics.loops import symbolic
from cad2sim.kinematics.loops.closure import LoopClosure, LoopSetupError
from cad2sim.kinematics.loops.symbolic import Expr, variable
from cad2sim.model.model import Joint
from cad2sim.transforms import Array


@dataclass(frozen=True)
class _Roles:
    """The four links of a single planar loop and the joints between them."""

    ground: int
    driven: int  # attached to the ground by the input joint
    other: int  # attached to the ground by the other ground joint
    coupler: int  # the link between driven and other
    input_joint: Joint
    other_joint: Joint


class PlanarLoop:
    """A single planar loop of four links (revolute joints, at most one prismatic) at zero."""

    kinds: tuple[str, ...] = ("revolute",)

    def __init__(self, loop: LoopClosure):
        self.loop = loop
        where = f"the {type(self).__name__} solver"
        joints = loop.joints
        if len(joints) != 4 or len(loop.cut_joints) != 1 or len(loop.inputs) != 1:
            raise LoopSetupError(
                f"{where} needs one loop of 4 joints with one input; this has "
                f"{len(joints)} joints, {len(loop.cut_joints)} cut joint(s)"
            )
        types = sorted(j.type for j in joints)
        if types != sorted(self._joint_types()):
            raise LoopSetupError(
                f"{where} needs joints {', '.join(sorted(self._joint_types()))}; "
                f"found {', '.join(types)}"
            )
        self.roles = self._roles(where)
        revolute = [j for j in joints if j.type == "revolute"]
        self.normal = self._axis(revolute[0])
        for j in joints:
            z = self._axis(j)
            cos = float(z @ self.normal)
            parallel = j.type == "revolute"
            off = math.acos(min(abs(cos), 1.0)) if parallel else abs(math.asin(min(abs(cos), 1.0)))
            if off > loop.tolerances.angle:
                relation = "parallel to" if parallel else "perpendicular to"
                raise LoopSetupError(
                    f"{where}: joint {j.label}'s axis is not {relation} the "
                    f"loop's normal (off by {math.degrees(off):.3g} deg)"
                )
        self.sign = {j.key: (1.0 if self._axis(j) @ self.normal > 0 else -1.0) for j in joints}
        e1 = np.cross(self.normal, [1.0, 0, 0])
        if np.linalg.norm(e1) < 0.5:
            e1 = np.cross(self.normal, [0, 1.0, 0])
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = np.cross(self.normal, self.e1)
        self.rotating = {self.roles.ground: False}

    def _joint_types(self) -> list[str]:
        return ["revolute"] * 4

    def _axis(self, joint: Joint) -> Array:
        return self.loop.frames[joint.frame(joint.key[1])][:3, 2]

    def point(self, a: int, b: int) -> Array:
        """Anchor of the joint between links a and b, in plane coordinates (m)."""
        joint = next(j for j in self.loop.joints if set(j.key) == {a, b})
        p = self.loop.frames[joint.frame(joint.key[1])][:3, 3]
        return np.array([p @ self.e1, p @ self.e2])

    def _roles(self, where: str) -> _Roles:
        ground = self.loop.root
        by_link: dict[int, list[Joint]] = {}
        for j in self.loop.joints:
            for link in j.key:
                by_link.setdefault(link, []).append(j)
        ground_joints = by_link.get(ground, [])
        input_joint = next(
            (j for j in ground_joints if any(v.name == self.loop.inputs[0] for v in j.variables)),
            None,
        )
        if len(ground_joints) != 2 or input_joint is None:
            raise LoopSetupError(
                f"{where} needs the input on a joint of the ground link "
                f"{ground}; use solver: auto for other inputs"
            )
        other_joint = next(j for j in ground_joints if j is not input_joint)
        driven = input_joint.key[1]
        other = other_joint.key[1]
        coupler = next(link for link in by_link if link not in (ground, driven, other))
        return _Roles(ground, driven, other, coupler, input_joint, other_joint)

    def passive(self, phi: dict[int, Any], slide: Any = None) -> dict[str, Any]:
        """The loop's passive variables from each link's plane rotation φ (and a slide); works
        on arrays and on symbolic expressions alike."""
        out = {}
        for name in self.loop.passive:
            joint = next(j for j in self.loop.joints if any(v.name == name for v in j.variables))
            if joint.type == "prismatic":
                out[name] = slide
            else:
                i, j = joint.key
                out[name] = self.sign[joint.key] * (phi[j] - phi[i])
        return out

    def solve(self, inputs: Array) -> Array:
        with np.errstate(invalid="ignore"):  # NaN where the loop cannot be assembled
            values = self.passive(*self.angles(inputs[:, 0], NUMERIC))
        return np.column_stack([_wrap_angle(values[n], n, self) for n in self.loop.passive])

    def symbolic(self) -> dict[str, Expr]:
        """Each passive variable as an exact expression of the input (for mimic equations)."""
        return self.passive(*self.angles(variable(), SYMBOLIC))

    def angles(self, u: Any, M: Any) -> tuple[dict[int, Any], Any]:
        raise NotImplementedError


class NUMERIC:
    cos, sin, sqrt, atan2 = np.cos, np.sin, np.sqrt, np.arctan2


class SYMBOLIC:
    cos, sin, sqrt, atan2 = (
        staticmethod(symbolic.cos),
        staticmethod(symbolic.sin),
        staticmethod(symbolic.sqrt),
        staticmethod(symbolic.atan2),
    )


def _wrap_angle(value: Array, name: str, loop: PlanarLoop) -> Array:
    """Revolute passive angles wrapped to (-π, π]; slides as they are."""
    joint = next(j for j in loop.loop.joints if any(v.name == name for v in j.variables))
    return value if joint.type == "prismatic" else (value + np.pi) % (2 * np.pi) - np.pi


def _rotated(p: Array, center: Array, angle: Any, M: Any) -> tuple[Any, Any]:
    """Point p turned by ``angle`` about ``center`` in the plane, as components."""
    rx, ry = p - center
    c, s = M.cos(angle), M.sin(angle)
    return center[0] + c * rx - s * ry, center[1] + s * rx + c * ry


def _circles(
    px: Any, py: Any, r: float, qx: Any, qy: Any, s: float, side: float, M: Any
) -> tuple[Any, Any]:
    """Intersection of circles (p, r) and (q, s) on ``side`` (±1) of the line p -> q, as
    components; NaN where they do not meet (the loop cannot be assembled)."""
    dx, dy = qx - px, qy - py
    d = M.sqrt(dx * dx + dy * dy)
    along = (r * r - s * s + d * d) / (2.0 * d)
    height = M.sqrt(r * r - along * along)
    return (px + (along * dx - side * height * dy) / d, py + (along * dy + side * height * dx) / d)


def _angle(v: Array) -> float:
    return float(np.arctan2(v[1], v[0]))


def _cross(a: Array, b: Array) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


class FourBar(PlanarLoop):
    """Planar four-bar: ground, crank (input), coupler, rocker; the CAD's assembly branch."""

    name = "fourbar"

    def __init__(self, loop: LoopClosure):
        super().__init__(loop)
        r = self.roles
        self.A, self.B0 = self.point(r.ground, r.driven), self.point(r.driven, r.coupler)
        self.C0, self.D = self.point(r.coupler, r.other), self.point(r.ground, r.other)
        self.coupler_length = float(np.linalg.norm(self.C0 - self.B0))
        self.rocker_length = float(np.linalg.norm(self.C0 - self.D))
        self.side = 1.0 if _cross(self.D - self.B0, self.C0 - self.B0) >= 0 else -1.0

    def angles(self, u: Any, M: Any) -> tuple[dict[int, Any], Any]:
        r = self.roles
        crank = self.sign[r.input_joint.key] * u
        bx, by = _rotated(self.B0, self.A, crank, M)
        cx, cy = _circles(
            bx, by, self.coupler_length, self.D[0], self.D[1], self.rocker_length, self.side, M
        )
        coupler = M.atan2(cy - by, cx - bx) - _angle(self.C0 - self.B0)
        rocker = M.atan2(cy - self.D[1], cx - self.D[0]) - _angle(self.C0 - self.D)
        return {r.ground: 0.0, r.driven: crank, r.coupler: coupler, r.other: rocker}, None


class Parallelogram(PlanarLoop):
    """Planar parallelogram: the coupler translates, the rocker turns exactly with the crank."""

    name = "parallelogram"

    def __init__(self, loop: LoopClosure):
        super().__init__(loop)
        r = self.roles
        A, B = self.point(r.ground, r.driven), self.point(r.driven, r.coupler)
        C, D = self.point(r.coupler, r.other), self.point(r.ground, r.other)
        gap = float(np.linalg.norm((B - A) - (C - D)))
        if gap > loop.tolerances.position:
            raise LoopSetupError(
                f"the parallelogram solver needs opposite sides equal and "
                f"parallel at the CAD pose; they differ by {gap * 1e3:.3g} mm"
            )

    def angles(self, u: Any, M: Any) -> tuple[dict[int, Any], Any]:
        r = self.roles
        crank = self.sign[r.input_joint.key] * u
        return {r.ground: 0.0, r.driven: crank, r.coupler: 0.0, r.other: crank}, None


class SliderCrank(PlanarLoop):
    """Planar slider-crank: crank and slider on the ground, a connecting rod between them.
    Either the crank angle or the slide may be the input."""

    name = "slider_crank"

    def _joint_types(self) -> list[str]:
        return ["revolute", "revolute", "revolute", "prismatic"]

    def __init__(self, loop: LoopClosure):
        super().__init__(loop)
        r = self.roles
        prismatic = next(j for j in loop.joints if j.type == "prismatic")
        if r.ground not in prismatic.key:
            raise LoopSetupError(
                "the slider_crank solver needs the prismatic joint on the ground link; "
                "use solver: auto"
            )
        self.crank_driven = r.input_joint.type == "revolute"
        crank, slider = (r.driven, r.other) if self.crank_driven else (r.other, r.driven)
        self.crank, self.slider = crank, slider
        self.A = self.point(r.ground, crank)
        self.B0, self.C0 = self.point(crank, r.coupler), self.point(r.coupler, slider)
        z = self._axis(prismatic)
        self.u = np.array([z @ self.e1, z @ self.e2])
        self.rod = float(np.linalg.norm(self.C0 - self.B0))
        self.crank_length = float(np.linalg.norm(self.B0 - self.A))
        self.slide_side = 1.0 if self.u @ (self.C0 - self.B0) >= 0 else -1.0
        self.crank_side = 1.0 if _cross(self.C0 - self.A, self.B0 - self.A) >= 0 else -1.0

    def angles(self, u: Any, M: Any) -> tuple[dict[int, Any], Any]:
        r = self.roles
        ux, uy = self.u
        if self.crank_driven:
            crank = self.sign[r.input_joint.key] * u
            bx, by = _rotated(self.B0, self.A, crank, M)
            wx, wy = self.C0[0] - bx, self.C0[1] - by
            uw = wx * ux + wy * uy
            slide = -uw + self.slide_side * M.sqrt(
                uw * uw - (wx * wx + wy * wy) + self.rod * self.rod
            )
            cx, cy = self.C0[0] + slide * ux, self.C0[1] + slide * uy
        else:
            slide = u
            cx, cy = self.C0[0] + slide * ux, self.C0[1] + slide * uy
            bx, by = _circles(
                self.A[0], self.A[1], self.crank_length, cx, cy, self.rod, self.crank_side, M
            )
            crank = M.atan2(by - self.A[1], bx - self.A[0]) - _angle(self.B0 - self.A)
        coupler = M.atan2(cy - by, cx - bx) - _angle(self.C0 - self.B0)
        return {r.ground: 0.0, self.crank: crank, r.coupler: coupler, self.slider: 0.0}, slide
