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

from cad2sim.ground.transforms import Array
from cad2sim.kinematics.loops import symbolic
from cad2sim.kinematics.loops.protocol import LoopSetupError, LoopView
from cad2sim.kinematics.loops.symbolic import Expr, variable
from cad2sim.model.model import Joint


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

    name: str  # as a spec's solver: names it
    kinds: tuple[str, ...] = ("revolute",)

    def __init__(self, loop: LoopView):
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
    cos, sin, sqrt = np.cos, np.sin, np.sqrt

    @staticmethod
    def atan2(y: Any, x: Any, squared: Any = None) -> Any:
        return np.arctan2(y, x)

    @staticmethod
    def corner_angle(squared: Any, near: float, far: float) -> Any:
        return np.arccos((squared + near * near - far * far) / (2.0 * near * np.sqrt(squared)))


class SYMBOLIC:
    cos, sin, sqrt, atan2, corner_angle = (
        staticmethod(symbolic.cos),
        staticmethod(symbolic.sin),
        staticmethod(symbolic.sqrt),
        staticmethod(symbolic.atan2),
        staticmethod(symbolic.corner_angle),
    )


def _wrap_angle(value: Array, name: str, loop: PlanarLoop) -> Array:
    """Revolute passive angles wrapped to (-π, π]; slides as they are."""
    joint = next(j for j in loop.loop.joints if any(v.name == name for v in j.variables))
    return value if joint.type == "prismatic" else (value + np.pi) % (2 * np.pi) - np.pi


def _turned(a: Array, b: Array, angle: Any, M: Any) -> tuple[Any, Any, Any]:
    """The vector a + R(angle)·b in the plane, as components, and its squared length with the
    constants folded (|a|² + |b|² + 2 a·R(angle)·b), so that formulas stay short."""
    c, s = M.cos(angle), M.sin(angle)
    x = a[0] + c * b[0] - s * b[1]
    y = a[1] + s * b[0] + c * b[1]
    dot, cross = float(a @ b), _cross(a, b)
    return x, y, float(a @ a + b @ b) + 2.0 * dot * c - 2.0 * cross * s


def _corner(x: Any, y: Any, squared: Any, near: float, far: float, M: Any) -> tuple[Any, Any]:
    """A triangle seen from one corner O, with the second corner at (x, y) from O (squared
    length ``squared``) and the third ``near`` from O and ``far`` from the second: the direction
    of the second corner and the angle between it and the third (law of cosines); NaN where no
    such triangle exists (the loop cannot be assembled)."""
    return M.atan2(y, x, squared), M.corner_angle(squared, near, far)


def _branch(base: float, spread: float, target: float) -> float:
    """±1: which side of ``base`` by ``spread`` the CAD pose shows (its angle ``target``)."""
    error = [abs(_wrap(base + side * spread - target)) for side in (1.0, -1.0)]
    return 1.0 if error[0] <= error[1] else -1.0


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _angle(v: Array) -> float:
    return float(np.arctan2(v[1], v[0]))


def _cross(a: Array, b: Array) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


class FourBar(PlanarLoop):
    """Planar four-bar: ground, crank (input), coupler, rocker; the CAD's assembly branch.

    With A, D the ground pivots and B(u) the crank pin, the triangle D-B-C (sides |DB|, the
    rocker, the coupler) gives the rocker's direction from D and the coupler's from B by the
    law of cosines, each on the side of DB the CAD shows.
    """

    name = "fourbar"

    def __init__(self, loop: LoopView):
        super().__init__(loop)
        r = self.roles
        self.A, self.B0 = self.point(r.ground, r.driven), self.point(r.driven, r.coupler)
        self.C0, self.D = self.point(r.coupler, r.other), self.point(r.ground, r.other)
        self.coupler_length = float(np.linalg.norm(self.C0 - self.B0))
        self.rocker_length = float(np.linalg.norm(self.C0 - self.D))
        x, y, q = _turned(self.A - self.D, self.B0 - self.A, 0.0, NUMERIC)
        base, spread = _corner(x, y, q, self.rocker_length, self.coupler_length, NUMERIC)
        self.rocker_side = _branch(base, spread, _angle(self.C0 - self.D))
        base, spread = _corner(-x, -y, q, self.coupler_length, self.rocker_length, NUMERIC)
        self.coupler_side = _branch(base, spread, _angle(self.C0 - self.B0))

    def angles(self, u: Any, M: Any) -> tuple[dict[int, Any], Any]:
        r = self.roles
        crank = self.sign[r.input_joint.key] * u
        x, y, q = _turned(self.A - self.D, self.B0 - self.A, crank, M)  # B - D
        base, spread = _corner(x, y, q, self.rocker_length, self.coupler_length, M)
        rocker = base + self.rocker_side * spread - _angle(self.C0 - self.D)
        base, spread = _corner(x, y, q, self.coupler_length, self.rocker_length, M)
        # seen from B the base direction (D - B) is the opposite one: π further
        coupler = base + self.coupler_side * spread + (math.pi - _angle(self.C0 - self.B0))
        return {r.ground: 0.0, r.driven: crank, r.coupler: coupler, r.other: rocker}, None


class Parallelogram(PlanarLoop):
    """Planar parallelogram: the coupler translates, the rocker turns exactly with the crank."""

    name = "parallelogram"

    def __init__(self, loop: LoopView):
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

    def __init__(self, loop: LoopView):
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
        p = self.C0 - self.A
        q = float(p @ p)
        base, spread = _corner(p[0], p[1], q, self.crank_length, self.rod, NUMERIC)
        self.crank_side = _branch(base, spread, _angle(self.B0 - self.A))
        base, spread = _corner(p[0], p[1], q, self.rod, self.crank_length, NUMERIC)
        self.coupler_side = _branch(base, spread, _angle(self.C0 - self.B0))

    def angles(self, u: Any, M: Any) -> tuple[dict[int, Any], Any]:
        r = self.roles
        if self.crank_driven:
            crank = self.sign[r.input_joint.key] * u
            # w = C0 - B(u); the slide s along û solves |w + s·û| = rod on the CAD's side
            wx, wy, w2 = _turned(self.C0 - self.A, self.A - self.B0, crank, M)
            along = wx * self.u[0] + wy * self.u[1]
            across = wx * -self.u[1] + wy * self.u[0]
            reach = self.slide_side * M.sqrt(along * along - w2 + self.rod * self.rod)
            slide = reach - along
            # the rod C - B = w + s·û has components (reach, across) along û and across it
            rod_squared = self.rod * self.rod  # |C - B|² = reach² + across²
            coupler = M.atan2(across, reach, rod_squared) + (
                _angle(self.u) - _angle(self.C0 - self.B0)
            )
        else:
            slide = u
            a = self.C0 - self.A  # C - A = a + s·û, |C - A|² = |a|² + 2 s a·û + s²
            px, py = a[0] + slide * self.u[0], a[1] + slide * self.u[1]
            q = float(a @ a) + (2.0 * float(a @ self.u) + slide) * slide
            base, spread = _corner(px, py, q, self.crank_length, self.rod, M)
            crank = base + self.crank_side * spread - _angle(self.B0 - self.A)
            # seen from C, A is at -P; B - C turned by π is the rod's direction C - B
            base, spread = _corner(px, py, q, self.rod, self.crank_length, M)
            coupler = base + self.coupler_side * spread - _angle(self.C0 - self.B0)
        return {r.ground: 0.0, self.crank: crank, r.coupler: coupler, self.slider: 0.0}, slide


CLOSED_FORMS = (Parallelogram, FourBar, SliderCrank)  # every exact solver, tried in this order
