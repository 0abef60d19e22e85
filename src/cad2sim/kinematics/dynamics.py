"""Rigid-body dynamics of a model's spanning tree, batched, in world coordinates (numpy).

Every joint variable v has a spatial twist S_v = (v_O, ω) in world axes at the world origin
(:func:`cad2sim.kinematics.tree.walk` records it), and every link b a spatial inertia M_b about
the world origin (from its mass, COM and inertia about the COM, carried with the link).  With
J_b the twists of the variables on b's path (zero for the others):

- mass matrix (composite rigid body, as a sum):  M = Σ_b J_bᵀ M_b J_b;
- inverse dynamics (recursive Newton–Euler):  V_b = J_b q̇,  A_b = a_0 + Σ_{v on b's path}
  (Ṡ_v q̇_v + S_v q̈_v) with Ṡ_v = (the velocity of the frame carrying v's axis) ×ₘ S_v,
  F_b = M_b A_b + V_b ×_f M_b V_b,  τ_v = S_vᵀ Σ_{b below v} F_b; gravity enters as the base
  accelerating by −g (a_0 = (−g, 0)).

All in world axes at the origin, so no frame changes between links: the backward pass is a sum
over each subtree.  Closed loops and couplings (gears, racks) enter through the dependence
matrix G = d(full variables)/d(coordinates) (:mod:`cad2sim.kinematics.jacobian`): the full
state is q̇_full = G q̇, q̈_full = G q̈ + Ġ q̇ (the loops' rate products, exact), and by virtual
work the coordinates' forces are τ_q = Gᵀ τ_tree, M_q = Gᵀ M G.  With loops, the coordinates
are the actuated inputs, so τ_q is what their actuators must give; the passive joints carry
the loops' internal forces, which no actuator sees.
"""

from __future__ import annotations

import numpy as np

from cad2sim.ground.transforms import Array, invert
from cad2sim.kinematics.jacobian import dependence, dependence_bias
from cad2sim.kinematics.model_kinematics import Kinematics
from cad2sim.kinematics.spatial import force_cross, motion_cross, skew
from cad2sim.kinematics.tree import chains, tree_steps, walk
from cad2sim.model.graph import BASE, body_pose

GRAVITY = np.array([0.0, 0.0, -9.81])  # m/s^2 along the model's z unless given
Payload = tuple[float, str] | None  # (kg, frame of interest): a point mass at the frame


class Dynamics:
    """Mass matrix and inverse dynamics of a model in its coordinates, loops included, SI."""

    def __init__(self, kinematics: Kinematics):
        model = kinematics.model
        self.kinematics = kinematics
        column = {v.name: n for n, v in enumerate(model.variables)}
        self.steps = tree_steps(model, model.tree, column)
        self.links = [step.child for step in self.steps]
        slot = {link: k for k, link in enumerate(self.links)}
        # path[b, v]: v moves link b; before[v, u]: u is earlier than v on v's path
        self.path, self.before = chains(self.steps, len(model.variables))
        zero = {link.index: body_pose(model, link.index) for link in model.links}
        # mass, COM (3) and inertia (6) in the body frame
        self.inertial = np.zeros((len(self.links), 10))
        for link, k in slot.items():
            inertial = model.inertials.get(link)
            if inertial is None:
                continue
            R, p = zero[link][:3, :3], zero[link][:3, 3]
            com = R.T @ (np.asarray(inertial.com) - p)
            I = R.T @ np.asarray(inertial.inertia) @ R
            self.inertial[k] = [inertial.mass, *com, *I[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]]
        self.base_mass = model.inertials.get(BASE)  # held by the world: no dynamics

    def mass_matrix(self, Q: Array, payload: Payload = None) -> Array:
        """(N, dof, dof) mass matrix in the coordinates ``Q`` (N, dof): Gᵀ M G."""
        full = self.kinematics.solve(Q)
        G = dependence(self.kinematics.assembly, full)
        return np.einsum("nvi,nvw,nwj->nij", G, self.mass_matrix_full(full, payload), G)

    def inverse_dynamics(
        self, Q: Array, Qd: Array, Qdd: Array, gravity: Array, payload: Payload = None
    ) -> Array:
        """(N, dof) generalized forces of the coordinates: Gᵀ τ_tree(q, G q̇, G q̈ + Ġ q̇)."""
        assembly = self.kinematics.assembly
        full = self.kinematics.solve(Q)
        G = dependence(assembly, full)
        velocity = np.einsum("nvi,ni->nv", G, Qd)
        acceleration = np.einsum("nvi,ni->nv", G, Qdd) + dependence_bias(assembly, full, velocity)
        tau = self.inverse_dynamics_full(full, velocity, acceleration, gravity, payload)
        return np.einsum("nvi,nv->ni", G, tau)

    def mass_matrix_full(self, full: Array, payload: Payload = None) -> Array:
        """(N, variables, variables) mass matrix of the tree at full configurations."""
        S, Mb = self._twists_and_inertias(full, payload)
        J = S[:, None] * self.path[None, :, :, None]  # (N, links, variables, 6)
        return np.einsum("nbvi,nbij,nbwj->nvw", J, Mb, J)

    def inverse_dynamics_full(
        self,
        full: Array,
        velocity: Array,
        acceleration: Array,
        gravity: Array = GRAVITY,
        payload: Payload = None,
    ) -> Array:
        """(N, variables) generalized forces of the tree for full q, q̇, q̈ (N, variables)."""
        S, Mb = self._twists_and_inertias(full, payload)
        V = np.einsum("bv,nvi,nv->nbi", self.path, S, velocity)
        carrier = np.einsum("vu,nui,nu->nvi", self.before, S, velocity)
        S_dot = motion_cross(carrier, S)
        a0 = np.concatenate([-np.asarray(gravity, dtype=float), np.zeros(3)])
        A = a0 + np.einsum(
            "bv,nvi->nbi", self.path, S_dot * velocity[..., None] + S * acceleration[..., None]
        )
        momentum = np.einsum("nbij,nbj->nbi", Mb, V)
        F = np.einsum("nbij,nbj->nbi", Mb, A) + force_cross(V, momentum)
        return np.einsum("nvi,bv,nbi->nv", S, self.path, F)

    def _twists_and_inertias(self, full: Array, payload: Payload) -> tuple[Array, Array]:
        """Every variable's twist (N, variables, 6) and every link's spatial inertia about the
        world origin in world axes (N, links, 6, 6), rows (v, ω) as the twists."""
        n, nv = full.shape[0], full.shape[1]
        twists = np.zeros((nv, 6, n))
        poses = walk(self.steps, full, BASE, twists)
        S = twists.transpose(2, 0, 1)
        P = np.stack([poses[link] for link in self.links])  # (links, 3, 4, N)
        R = P[:, :, :3].transpose(3, 0, 1, 2)  # (N, links, 3, 3)
        p = P[:, :, 3].transpose(2, 0, 1)  # (N, links, 3)
        mass = self.inertial[:, 0]
        com = np.einsum("nbij,bj->nbi", R, self.inertial[:, 1:4]) + p
        i = self.inertial[:, 4:]
        local = np.stack(
            [
                np.stack([i[:, 0], i[:, 3], i[:, 4]], -1),
                np.stack([i[:, 3], i[:, 1], i[:, 5]], -1),
                np.stack([i[:, 4], i[:, 5], i[:, 2]], -1),
            ],
            -2,
        )
        I = np.einsum("nbij,bjk,nblk->nbil", R, local, R)
        C = skew(com)
        m = mass[None, :, None, None]
        Mb = np.zeros((n, len(self.links), 6, 6))
        Mb[..., :3, :3] = m * np.eye(3)
        Mb[..., :3, 3:] = -m * C
        Mb[..., 3:, :3] = m * C
        Mb[..., 3:, 3:] = I - m * (C @ C)
        if payload is not None:  # a point mass at a frame's origin, carried by its link
            mass_kg, frame = payload
            link = self.kinematics.model.frame[frame].link
            if link != BASE:
                k = self.links.index(link)
                local = (
                    invert(body_pose(self.kinematics.model, link))
                    @ self.kinematics.model.frame[frame].pose
                )[:3, 3]
                point = skew(np.einsum("nij,j->ni", R[:, k], local) + p[:, k])
                Mb[:, k, :3, :3] += mass_kg * np.eye(3)
                Mb[:, k, :3, 3:] -= mass_kg * point
                Mb[:, k, 3:, :3] += mass_kg * point
                Mb[:, k, 3:, 3:] -= mass_kg * (point @ point)
        return S, Mb
