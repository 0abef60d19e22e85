"""Dynamics through closed loops, tested by physics rather than by another implementation (no
engine computes actuator forces through a loop the same way):

- power balance: the inputs' power τ·q̇ equals the rate of the mechanism's energy, kinetic plus
  potential, with the energy summed from every link's own mass, COM velocity, inertia and angular
  velocity, those from finite differences of the link poses FK gives (no dynamics code);
- virtual work: gravity(q) is the gradient of the potential energy through the loop solve;
- the loops' exact rate term Ġ q̇ against a second difference of the assembled configuration;
- forward dynamics inverts inverse dynamics; the reduced mass matrix is symmetric positive;
- the slider-crank against the textbook: Lagrange's equation in the crank angle with the
  slider-crank's kinematic coefficients written out by hand, to 1e-11.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import cad2sim
from cad2sim.kinematics.jacobian import dependence, dependence_bias
from conftest import EXAMPLES

LOOPED = ["fourbar", "slider_crank", "rssr", "wiper", "palletizer", "platform_3rrr", "v4_engine"]
G = np.array([0.4, -0.7, -9.81])


def path(mech: cad2sim.Mechanism, t: np.ndarray) -> np.ndarray:
    """A smooth path q(t) (len(t), dof) inside the limits: cranks without limits turn, the
    others swing about the middle of their range."""
    bounded = np.isfinite(mech.limits).all(axis=1)
    lo, hi = np.where(bounded[:, None], mech.limits, 0.0).T
    middle, swing = (lo + hi) / 2, 0.35 * (hi - lo) / 2
    phase = np.arange(mech.dof) * 0.9
    turning = np.where(bounded, 0.0, 1.3 * t[:, None] + 0.2 * np.sin(2.1 * t[:, None]))
    return middle + swing * np.sin(1.7 * t[:, None] + phase) + turning


def link_motions(mech: cad2sim.Mechanism, q: np.ndarray) -> dict[int, np.ndarray]:
    """Each massive moving link's rigid motion (N, 4, 4) from its zero pose, from FK alone."""
    model = mech.model
    frame_of = {}
    for frame in model.frames:
        frame_of.setdefault(frame.link, frame.name)
    poses = mech.fk(q, frames=[frame_of[link] for link in model.inertials if link != 1])
    return {
        link: poses[frame_of[link]] @ np.linalg.inv(model.frame[frame_of[link]].pose)
        for link in model.inertials
        if link != 1
    }


def energy(mech: cad2sim.Mechanism, t: float, h: float = 1e-5) -> float:
    """Kinetic + potential energy (J) at time t along :func:`path`, link by link."""
    motions = [link_motions(mech, path(mech, np.array([t + s]))) for s in (-h, 0.0, h)]
    total = 0.0
    for link, inertial in mech.model.inertials.items():
        if link == 1:
            continue
        before, now, after = (m[link][0] for m in motions)
        com = np.append(inertial.com, 1.0)
        c = now @ com
        v = (after @ com - before @ com)[:3] / (2 * h)
        dR = after[:3, :3] @ before[:3, :3].T  # ≈ exp([ω] 2h)
        omega = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / (4 * h)
        R = now[:3, :3]
        inertia = R @ np.asarray(inertial.inertia) @ R.T
        total += 0.5 * inertial.mass * v @ v + 0.5 * omega @ inertia @ omega
        total -= inertial.mass * G @ c[:3]
    return total


@pytest.mark.parametrize("example", LOOPED)
def test_the_inputs_power_is_the_rate_of_the_mechanisms_energy(example):
    mech = cad2sim.load(EXAMPLES / example, kernel="numpy")
    times = np.array([0.3, 1.1, 2.0])
    dt = 1e-3
    q = path(mech, times)
    qd = (path(mech, times + dt) - path(mech, times - dt)) / (2 * dt)
    qdd = (path(mech, times + dt) - 2 * q + path(mech, times - dt)) / dt**2
    power = np.einsum("ni,ni->n", mech.inverse_dynamics(q, qd, qdd, g=G), qd)
    rate = np.array([(energy(mech, t + dt) - energy(mech, t - dt)) / (2 * dt) for t in times])
    scale = np.abs(power).max()
    assert scale > 1e-3  # the path moves something
    np.testing.assert_allclose(power, rate, rtol=0, atol=2e-5 * scale)


@pytest.mark.parametrize("example", LOOPED)
def test_gravity_through_the_loops_is_the_gradient_of_the_potential(example):
    mech = cad2sim.load(EXAMPLES / example, kernel="numpy")
    model = mech.model

    def potential(q: np.ndarray) -> float:
        motions = link_motions(mech, q[None])
        return -sum(
            inertial.mass * G @ (motions[link][0] @ np.append(inertial.com, 1.0))[:3]
            for link, inertial in model.inertials.items()
            if link != 1
        )

    q = path(mech, np.array([0.7]))[0]
    h = 1e-6
    numeric = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(mech.dof)]
    gravity = mech.gravity(q, G)
    np.testing.assert_allclose(gravity, numeric, rtol=0, atol=1e-6 * np.abs(gravity).max())


@pytest.mark.parametrize("example", LOOPED)
def test_the_loops_rate_term_is_the_second_derivative_of_the_assembly(example):
    mech = cad2sim.load(EXAMPLES / example, kernel="numpy")
    kin = mech.kinematics
    rng = np.random.default_rng(5)
    q = path(mech, rng.uniform(0, 3, 4))
    qd = rng.normal(size=q.shape)
    full = kin.solve(q)
    velocity = np.einsum("nvi,ni->nv", dependence(kin.assembly, full), qd)
    bias = dependence_bias(kin.assembly, full, velocity)
    h = 1e-3  # Newton-solved loops close to ~1e-12: a smaller step amplifies that
    second = (kin.solve(q + h * qd) - 2 * full + kin.solve(q - h * qd)) / h**2
    np.testing.assert_allclose(bias, second, rtol=0, atol=1e-5 * max(np.abs(bias).max(), 1.0))


@pytest.mark.parametrize("example", LOOPED)
def test_forward_dynamics_inverts_inverse_dynamics_through_the_loops(example):
    mech = cad2sim.load(EXAMPLES / example, kernel="numpy")
    rng = np.random.default_rng(6)
    q = path(mech, rng.uniform(0, 3, 10))
    qd, qdd = rng.normal(size=q.shape), rng.normal(size=q.shape)
    tau = mech.inverse_dynamics(q, qd, qdd)
    np.testing.assert_allclose(mech.forward_dynamics(q, qd, tau), qdd, rtol=0, atol=1e-9)
    M = mech.mass_matrix(q)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-12 * np.abs(M).max())
    assert (np.linalg.eigvalsh(M) > 0).all()


def test_the_slider_crank_has_the_textbook_dynamics_of_an_engine():
    """The single-cylinder engine's crank torque from Lagrange's equation in the crank angle,
    with the kinematic coefficients of a slider-crank written out (crank pin B turning about x,
    piston on the z bore, the rod's and crank's COMs at their midpoints as the CAD has them):
    τ = m(q) q̈ + ½ m'(q) q̇² + V'(q), m = Σ m_i |c_i'|² + I_i ω_i'²."""
    mech = cad2sim.load(EXAMPLES / "slider_crank", kernel="numpy")
    model = mech.model
    # the geometry as the CAD placed it (SI, the y-z plane of the bore), the inertials as given
    b0 = model.frame["F_2_3_2"].pose[1:3, 3]  # the crank pin
    c0 = model.frame["F_3_4_3"].pose[1:3, 3]  # the piston pin, on the bore (y = 0)
    rod = float(np.linalg.norm(c0 - b0))
    crank, rod_link, piston = (model.inertials[k] for k in (2, 3, 4))
    crank_com0 = crank.com[1:3]  # its x offset does not move
    along = (c0 - b0) / rod
    across = np.array([-along[1], along[0]])
    rod_com = ((rod_link.com[1:3] - b0) @ along, (rod_link.com[1:3] - b0) @ across)
    m_crank, I_crank = crank.mass, crank.inertia[0, 0]  # about the COM, x: the turning axis
    m_rod, I_rod = rod_link.mass, rod_link.inertia[0, 0]
    m_piston = piston.mass
    g = 9.81

    def turn(p, q):  # about +x: (y, z) -> (y cos q - z sin q, y sin q + z cos q)
        return np.array(
            [p[0] * math.cos(q) - p[1] * math.sin(q), p[0] * math.sin(q) + p[1] * math.cos(q)]
        )

    def torque(q, qd, qdd):
        B = turn(b0, q)
        dB, ddB = np.array([-B[1], B[0]]), -B
        s = math.sqrt(rod**2 - B[0] ** 2)
        ds = -B[0] * dB[0] / s
        dds = -(dB[0] ** 2 + B[0] * ddB[0] + ds**2) / s
        dCz, ddCz = dB[1] + ds, ddB[1] + dds
        dgamma = dB[0] / s  # the rod's angle about x
        ddgamma = (ddB[0] * s - dB[0] * ds) / s**2
        c = turn(crank_com0, q)
        dc, ddc = np.array([-c[1], c[0]]), -c
        # the rod's COM at (along, across) of its pin-to-pin line, which turns by gamma
        e = np.array([-B[0], s]) / rod  # from B to C
        n = np.array([-e[1], e[0]])
        de, dn = n * dgamma, -e * dgamma
        dde, ddn = n * ddgamma - e * dgamma**2, -e * ddgamma - n * dgamma**2
        dr = dB + rod_com[0] * de + rod_com[1] * dn
        ddr = ddB + rod_com[0] * dde + rod_com[1] * ddn
        mass = m_crank * dc @ dc + I_crank + m_rod * dr @ dr + I_rod * dgamma**2 + m_piston * dCz**2
        dmass = 2 * (m_crank * dc @ ddc + m_rod * dr @ ddr + I_rod * dgamma * ddgamma)
        dmass += 2 * m_piston * dCz * ddCz
        dV = g * (m_crank * dc[1] + m_rod * dr[1] + m_piston * dCz)
        return mass * qdd + 0.5 * dmass * qd**2 + dV

    rng = np.random.default_rng(8)
    q = rng.uniform(-math.pi, math.pi, 50)
    qd, qdd = rng.normal(0, 30, 50), rng.normal(0, 500, 50)  # an engine at a few hundred rpm
    expected = np.array([torque(*state) for state in zip(q, qd, qdd, strict=True)])
    got = mech.inverse_dynamics(q[:, None], qd[:, None], qdd[:, None])[:, 0]
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-11 * np.abs(expected).max())
