"""Geometric Jacobians of frames, closed loops included.

For the spanning tree, the column of a variable v is its spatial twist ξ_v = (v, ω) (world axes)
turned into the velocity of the frame's origin p: (v + ω × p, ω).  In a closed loop the passive
variables follow the inputs (:meth:`LoopClosure.passive_derivative`, the implicit function
theorem) and couplings' followers their leaders, so J = J_tree · dq/dq_independent.
"""

from __future__ import annotations

import numpy as np

from cad2sim.ground.transforms import Array
from cad2sim.kinematics.assembly import Assembly
from cad2sim.kinematics.tree import TreeKinematics


def frame_jacobian(tree: TreeKinematics, assembly: Assembly, full: Array, frame: str) -> Array:
    """(N, 6, dof) Jacobian of ``frame`` at full configurations ``full`` (N, variables)."""
    pose, twists = tree.world_twists(full, frame)  # (N, 4, 4), (variables, 6, N)
    p = pose[:, :3, 3].T  # (3, N)
    v, w = twists[:, :3], twists[:, 3:]
    linear = v + np.cross(w, p[None], axis=1)
    J_full = np.concatenate([linear, w], axis=1).transpose(2, 1, 0)  # (N, 6, variables)
    return J_full @ dependence(assembly, full)


def dependence(assembly: Assembly, full: Array) -> Array:
    """d(full configuration)/d(independent coordinates): (N, variables, dof)."""
    n = full.shape[0]
    S = np.zeros((n, len(assembly.index), len(assembly.independent)))
    S[:, assembly.independent, np.arange(len(assembly.independent))] = 1.0
    for follower, leader, ratio, _ in assembly.couplings:  # leaders first
        S[:, follower] = ratio * S[:, leader]
    for loop in assembly.loops:  # the chain rule through the loop's inputs
        dx = loop.closure.passive_derivative(full[:, loop.inputs], full[:, loop.passive])
        S[:, loop.passive] = dx @ S[:, loop.inputs]
    return S


def dependence_bias(assembly: Assembly, full: Array, velocity: Array) -> Array:
    """Ġ q̇: the full accelerations (N, variables) while the coordinates' are zero, at full
    configurations moving with ``velocity`` = G q̇ (N, variables).  Zero for the coordinates and
    for couplings (linear); each loop adds its passive variables' rate products
    (:meth:`LoopClosure.passive_bias`) to what its inputs carry from earlier loops."""
    bias = np.zeros_like(full)
    for follower, leader, ratio, _ in assembly.couplings:
        bias[:, follower] = ratio * bias[:, leader]
    for loop in assembly.loops:
        u, x = full[:, loop.inputs], full[:, loop.passive]
        dx = loop.closure.passive_derivative(u, x)
        carried = np.einsum("npi,ni->np", dx, bias[:, loop.inputs])
        bias[:, loop.passive] = carried + loop.closure.passive_bias(
            u, x, velocity[:, loop.inputs], velocity[:, loop.passive]
        )
    return bias
