"""The closure equations of one parallel substructure, with their Jacobian from the joint screws.

For a cut joint J_ab the tree gives both of its frames.  The loop is closed when ``F_a_b_b`` sits
where the joint would put it:

    W = P_{F_a_b_a}(q) · D_ab · J_ab(q_ab)        E = W^-1 · P_{F_a_b_b}(q) = I

The residual is e = (t_E, rotvec R_E) in W's axes: 3 lengths (m) and 3 angles (rad).  A variable
v moving frames by the spatial twist ξ_v changes E, to first order, by the twist
σ_v = ±Ad_{W^-1} ξ_v: + when v lies on the tree path to b, − when it lies on the path to a or is
the cut joint's own variable.  At a closed configuration (E = I) σ_v is exactly de/dv, which is
what Newton's method and the implicit-function Jacobian need.

Poses are computed relative to the substructure's root link (the loops' common tree ancestor),
laid out configuration-last, (3, 4, N), like the tree traversal.  Plugin solvers receive its
read-only :attr:`LoopClosure.view` (:mod:`cad2sim.kinematics.loops.protocol`).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from cad2sim.ground.transforms import Array, invert
from cad2sim.kinematics.loops.protocol import LoopSetupError, LoopView
from cad2sim.kinematics.spatial import motion_cross
from cad2sim.kinematics.tree import chains, move, tree_steps, walk
from cad2sim.model.graph import body_pose, tree_path
from cad2sim.model.joints import Motion
from cad2sim.model.model import Joint, Model, Substructure, frozen
from cad2sim.model.naming import JointKey


@dataclass(frozen=True)
class _Cut:
    key: JointKey
    a: int
    b: int
    offset_a_T: Array  # E_a(0)^-1 · P_{F_a_b_a}(0) · D_ab, transposed
    offset_b_T: Array  # E_b(0)^-1 · P_{F_a_b_b}(0), transposed
    motions: tuple[Motion, ...]
    columns: slice
    sign: Array  # (n_variables,): +1 on the path to b, -1 on the path to a, 0 elsewhere


class LoopClosure:
    """Closure residuals and Jacobians of one substructure, batched over configurations.

    Attributes:
        name: The substructure's name.
        variables: Its joint variables, lexicographic: the columns of ``x`` below.
        inputs, passive: Names of its input and passive variables.
        input_index, passive_index: Their positions in ``variables``.
        joints: Its joints (model objects, SI), cut joints included.
        cut_joints: Keys of its cut joints.
        frames: Pose at the zero configuration (world, m) of every frame of its joints.
        length: A characteristic length of the loop (m), to weigh lengths against angles.
    """

    def __init__(self, model: Model, substructure: Substructure, check: bool = True):
        """``check``: refuse (LoopSetupError) inputs that do not match the loop's mobility or
        that leave it singular at the CAD pose; off only to choose inputs
        (:func:`cad2sim.kinematics.loops.mobility.choose_inputs`)."""
        self.name = substructure.name
        self.root = substructure.root
        self.tolerances = model.tolerances
        self.joints: tuple[Joint, ...] = tuple(model.joint[k] for k in substructure.joints)
        self.cut_joints = substructure.cut_joints
        self.variables = tuple(v.name for j in self.joints for v in j.variables)
        self.inputs = substructure.inputs
        self.passive = substructure.passive
        self.idle = substructure.idle  # held at zero: neither solved for nor given
        self.input_index = np.array([self.variables.index(v) for v in self.inputs], dtype=int)
        self.passive_index = np.array([self.variables.index(v) for v in self.passive], dtype=int)
        self.frames = {j.frame(k): model.frame[j.frame(k)].pose for j in self.joints for k in j.key}
        column = {name: n for n, name in enumerate(self.variables)}

        def columns(joint: Joint) -> slice:
            start = column[joint.variables[0].name] if joint.variables else 0
            return slice(start, start + len(joint.variables))

        tree = [j.key for j in self.joints if j.key not in set(self.cut_joints)]
        entering = {link.index: body_pose(model, link.index) for link in model.links}
        self._steps = tree_steps(model, tree, column)  # the tree kernel, on the loop's variables
        self._cuts = []
        for key in self.cut_joints:
            a, b = key
            joint = model.joint[key]
            to_a, to_b, _ = tree_path(model.tree, a, b)
            sign = np.zeros(len(self.variables))
            for path, s in ((to_a, -1.0), (to_b, 1.0)):
                for k in path:
                    sign[columns(model.joint[k])] = s
            P_b = self.frames[joint.frame(b)]
            self._cuts.append(
                _Cut(
                    key,
                    a,
                    b,
                    offset_a_T=frozen((invert(entering[a]) @ P_b).T),  # P_a · D_ab = P_b at zero
                    offset_b_T=frozen((invert(entering[b]) @ P_b).T),
                    motions=joint.motions,
                    columns=columns(joint),
                    sign=frozen(sign),
                )
            )
        anchors = np.array([T[:3, 3] for T in self.frames.values()])
        self.length = float(max(np.ptp(anchors, axis=0).max(), 1e-3))
        # Residual rows weighted so lengths count relative to the loop's size, like angles.
        self.row_weight = frozen(np.tile([1 / self.length] * 3 + [1.0] * 3, len(self._cuts)))
        self.column_weight = frozen(
            np.array(
                [
                    self.length if v.quantity == "length" else 1.0
                    for j in self.joints
                    for v in j.variables
                ]
            )
        )
        self.constraints = self._independent_constraints(model.tolerances.angle, check)

    def zero_pose_jacobian(self) -> Array:
        """The weighted closure Jacobian (rows, variables) at the zero configuration."""
        _, J = self.residual_and_jacobian(np.zeros((1, len(self.variables))))
        return self.weigh(J)[0]

    def _independent_constraints(self, relative_tolerance: float, check: bool) -> Array:
        """Orthonormal basis U (6·cuts, r) of the closure equations that constrain the loop.

        A planar loop written in space has 6 equations per cut joint but only 3 that constrain
        anything; the others hold identically (up to CAD rounding).  The zero configuration's
        weighted Jacobian tells them apart: directions whose singular value is below the CAD
        angle tolerance, relative to the largest, are redundant.  The substructure's mobility is
        then ``variables - r``, and its inputs must fix it.
        """
        Jw = self.zero_pose_jacobian()
        U, s, _ = np.linalg.svd(Jw)
        rank = int((s > relative_tolerance * s[0]).sum()) if s.size and s[0] > 0 else 0
        mobility = len(self.variables) - rank
        if not check:
            return frozen(U[:, :rank])
        if len(self.inputs) + len(self.idle) != mobility:
            raise LoopSetupError(
                f"its loops have {rank} independent closure equations for "
                f"{len(self.variables)} variables, so {mobility} degree(s) of freedom, but "
                f"{len(self.inputs)} input(s) ({', '.join(self.inputs) or 'none'}) and "
                f"{len(self.idle)} idle; give {mobility} in all (idle: motions such as a "
                f"coupler's spin about its own axis, held at zero)"
            )
        basis = frozen(U[:, :rank])
        A = (basis.T @ Jw)[:, self.passive_index]
        s_passive = np.linalg.svd(A, compute_uv=False) if A.size else np.array([1.0])
        if rank and s_passive.min() < relative_tolerance * s[0]:
            raise LoopSetupError(
                f"the inputs {', '.join(self.inputs)} do not determine the passive variables at "
                f"the CAD configuration (a singular, dead-point pose); draw the CAD away from "
                f"the singularity or choose other inputs"
            )
        return basis

    def weigh(self, J: Array) -> Array:
        """Residual Jacobian (N, rows, variables) in weighted units: rows by ``row_weight``,
        length variables per loop size (``column_weight``)."""
        return J * self.row_weight[:, None] * self.column_weight

    def local(self, inputs: Array, passive: Array) -> Array:
        """The loop's variable vector (N, variables) from inputs (N, k) and passive (N, m);
        idle variables stay at zero."""
        x = np.zeros((len(inputs), len(self.variables)))
        x[:, self.input_index] = inputs
        x[:, self.passive_index] = passive
        return x

    def gaps(self, inputs: Array, passive: Array) -> Array:
        """What each cut joint leaves open, (N, cuts, 2): the distance of its frames' origins (m)
        and the angle between them (rad); NaN where the passive variables are not finite."""
        e = self.residual(self.local(inputs, np.nan_to_num(passive))).reshape(len(inputs), -1, 2, 3)
        gaps = np.linalg.norm(e, axis=3)
        gaps[~np.isfinite(passive).all(axis=1)] = np.nan
        return gaps

    def closes(self, gaps: Array) -> NDArray[np.bool_]:
        """Rows whose every cut joint is closed within the CAD's placement tolerances (the loop
        closes as well as the CAD's own frames agree)."""
        ok = (gaps[:, :, 0] <= self.tolerances.position) & (gaps[:, :, 1] <= self.tolerances.angle)
        return np.asarray(ok.all(axis=1))

    @property
    def view(self) -> LoopView:
        """The substructure as a plugin solver sees it."""
        return LoopView(
            name=self.name,
            root=self.root,
            joints=self.joints,
            cut_joints=self.cut_joints,
            inputs=self.inputs,
            passive=self.passive,
            idle=self.idle,
            frames=MappingProxyType(self.frames),
            tolerances=self.tolerances,
            gaps=self.gaps,
        )

    def passive_derivative(self, inputs: Array, passive: Array) -> Array:
        """d passive / d inputs (N, passive, inputs), SI, at closed configurations: from the
        independent closure equations C, C_p dx_p + C_u du = 0 gives dx_p/du = −C_p⁻¹ C_u (the
        implicit function theorem); a least-squares answer where C_p is singular."""
        _, J = self.residual_and_jacobian(self.local(inputs, passive))
        C = np.einsum("ir,nij->nrj", self.constraints, self.weigh(J))
        C_p, C_u = C[:, :, self.passive_index], C[:, :, self.input_index]
        try:
            dx = -np.linalg.solve(C_p, C_u)
        except np.linalg.LinAlgError:
            dx = -np.linalg.pinv(C_p) @ C_u
        w = self.column_weight
        return dx * w[self.passive_index][:, None] / w[self.input_index][None, :]

    def passive_bias(
        self, inputs: Array, passive: Array, input_rates: Array, passive_rates: Array
    ) -> Array:
        """The passive variables' accelerations (N, passive), SI, while the inputs' are zero, at
        closed configurations moving with rates that keep them closed (``passive_rates`` =
        :meth:`passive_derivative` · ``input_rates``): the exact Ġ u̇ of ẍ_p = G ü + Ġ u̇.

        Differentiating the closure twice: each cut joint's frames have equal spatial
        accelerations, Σ σ_v ẍ_v + k = 0, where k gathers the rate products Ṡ_v ẋ_v of the two
        sides (Ṡ_v = V_carrier ×ₘ S_v, the axis carried by the body before it).  In the
        residual's rows, k is mapped like σ, so the independent equations give
        C_p ẍ_p = −C_u ü − Uᵀ k.
        """
        x, rates = self.local(inputs, passive), self.local(input_rates, passive_rates)
        n, count = x.shape[0], len(self.variables)
        twists = np.zeros((count, 6, n))
        poses = walk(self._steps, x, self.root, twists)
        S = twists.transpose(2, 0, 1)  # (N, variables, 6), root axes
        path, before = chains(self._steps, count)
        carrier = np.einsum("vu,nui,nu->nvi", before, S, rates)
        products = motion_cross(carrier, S) * rates[..., None]  # Ṡ_v ẋ_v
        slot = {step.child: k for k, step in enumerate(self._steps)}
        k_rows = np.empty((n, 6 * len(self._cuts)))
        for c, cut in enumerate(self._cuts):
            cut_twists = np.zeros_like(twists)
            W = move(
                np.matmul(cut.offset_a_T, poses[cut.a]), cut.motions, x, cut.columns, cut_twists
            )
            k = np.einsum("v,nvi->ni", cut.sign, products)
            carried = (  # the velocity of link a, then of each cut motion's carrier
                np.einsum("v,nvi,nv->ni", path[slot[cut.a]], S, rates)
                if cut.a in slot
                else np.zeros((n, 6))
            )
            for v in dict.fromkeys(cut.columns.start + m.variable for m in cut.motions):
                axis = cut_twists[v].T
                k -= motion_cross(carried, axis) * rates[:, v, None]
                carried = carried + axis * rates[:, v, None]
            R_W, p_W = W[:, :3], W[:, 3]  # as σ: (R_Wᵀ (v − p_W × ω), R_Wᵀ ω)
            linear, angular = k[:, :3].T, k[:, 3:].T
            linear = linear - _cross(p_W[None], angular[None])[0]
            k_rows[:, 6 * c : 6 * c + 3] = np.einsum("ijn,in->nj", R_W, linear)
            k_rows[:, 6 * c + 3 : 6 * c + 6] = np.einsum("ijn,in->nj", R_W, angular)
        _, J = self.residual_and_jacobian(x)
        C = np.einsum("ir,nij->nrj", self.constraints, self.weigh(J))
        C_p = C[:, :, self.passive_index]
        rhs = -np.einsum("ir,ni->nr", self.constraints, k_rows * self.row_weight)
        try:
            scaled = np.linalg.solve(C_p, rhs[..., None])[..., 0]
        except np.linalg.LinAlgError:
            scaled = np.einsum("npr,nr->np", np.linalg.pinv(C_p), rhs)
        return scaled * self.column_weight[self.passive_index]

    def residual(self, x: Array) -> Array:
        """Closure residuals (N, 6·cuts): per cut joint (t_E in m, rotvec R_E in rad)."""
        return self._evaluate(x, with_jacobian=False)[0]

    def residual_and_jacobian(self, x: Array) -> tuple[Array, Array]:
        """Residuals (N, 6·cuts) and their derivatives (N, 6·cuts, variables) at ``x``
        (N, variables); the derivatives are exact where the loops are closed."""
        e, J = self._evaluate(x, with_jacobian=True)
        assert J is not None
        return e, J

    def _evaluate(self, x: Array, with_jacobian: bool) -> tuple[Array, Array | None]:
        n = x.shape[0]
        twists = np.zeros((len(self.variables), 6, n)) if with_jacobian else None
        poses = walk(self._steps, x, self.root, twists)
        residual = np.empty((6 * len(self._cuts), n))
        jacobian = (
            np.empty((6 * len(self._cuts), len(self.variables), n)) if with_jacobian else None
        )
        for c, cut in enumerate(self._cuts):
            cut_twists = np.zeros_like(twists) if twists is not None else None
            W = move(
                np.matmul(cut.offset_a_T, poses[cut.a]), cut.motions, x, cut.columns, cut_twists
            )
            P_b = np.matmul(cut.offset_b_T, poses[cut.b])
            R_W, p_W = W[:, :3], W[:, 3]
            # E = W^-1 P_b: R_E = R_W^T R_b, t_E = R_W^T (p_b - p_W); R_W[k] is row k, (3, N)
            R_E: Array = (
                R_W[0][:, None] * P_b[0, :3][None]
                + R_W[1][:, None] * P_b[1, :3][None]
                + R_W[2][:, None] * P_b[2, :3][None]
            )
            d = P_b[:, 3] - p_W
            residual[6 * c : 6 * c + 3] = sum(R_W[k] * d[k] for k in range(3))
            residual[6 * c + 3 : 6 * c + 6] = rotation_vector(R_E)
            if jacobian is not None and twists is not None and cut_twists is not None:
                xi = twists * cut.sign[:, None, None] - cut_twists  # (variables, 6, N)
                v, w = xi[:, :3], xi[:, 3:]
                # σ = Ad_{W^-1} ξ = (R_W^T (v - p_W × ω), R_W^T ω)
                v = v - _cross(p_W[None], w)
                jacobian[6 * c : 6 * c + 3] = sum(R_W[k][:, None] * v[:, k][None] for k in range(3))
                jacobian[6 * c + 3 : 6 * c + 6] = sum(
                    R_W[k][:, None] * w[:, k][None] for k in range(3)
                )
        return residual.T, None if jacobian is None else jacobian.transpose(2, 0, 1)


def _cross(a: Array, b: Array) -> Array:
    """Cross products along axis 1 of (..., 3, N) arrays, written out (faster than np.cross)."""
    return np.stack(
        [
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ],
        axis=1,
    )


def rotation_vector(R: Array) -> Array:
    """Rotation vectors (3, N) of rotations R (3, 3, N), accurate near zero angle."""
    skew = np.stack([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    sin2 = np.linalg.norm(skew, axis=0)  # 2 sin(angle)
    angle = np.arctan2(sin2, R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    small = angle < 1e-6
    factor = np.where(small, 0.5 + angle**2 / 12.0, angle / np.where(small, 1.0, sin2))
    return factor * skew
