"""Dynamics of trees against pinocchio (rnea, crba) on robots nobody here wrote and on the URDF
exports of the shipped examples, couplings through their dependence matrix, and the identities
forward(inverse) = identity and M symmetric positive definite."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

import cad2sim  # noqa: E402
from cad2sim.export import export  # noqa: E402
from cad2sim.export.names import export_names  # noqa: E402
from cad2sim.imports import import_urdf  # noqa: E402
from cad2sim.imports.robot import plan_robot  # noqa: E402
from cad2sim.io.robots.urdf import urdf_record  # noqa: E402
from cad2sim.kinematics.jacobian import dependence  # noqa: E402
from conftest import EXAMPLES  # noqa: E402
from robot_collection import collection, configurations  # noqa: E402

ROBOTS = ["panda.urdf", "ur5_robot.urdf", "solo12.urdf", "talos_reduced.urdf", "z1.urdf"]


def relative(got: np.ndarray, expected: np.ndarray) -> float:
    return float(np.abs(got - expected).max() / max(np.abs(expected).max(), 1e-12))


def pinocchio_dynamics(urdf, mech, names, full, velocity, acceleration):
    """pinocchio's rnea and crba on ``urdf`` at cad2sim's full states (variables order);
    ``names``: the model's variable index -> the URDF's joint name."""
    model = pin.buildModelFromUrdf(str(urdf))
    data = model.createData()
    taus, masses = [], []
    for q_full, v_full, a_full in zip(full, velocity, acceleration, strict=True):
        q, v, a = pin.neutral(model), np.zeros(model.nv), np.zeros(model.nv)
        index = np.zeros(model.nv, dtype=int)
        for column, name in names.items():
            joint = model.joints[model.getJointId(name)]
            if joint.nq == 2:
                q[joint.idx_q : joint.idx_q + 2] = np.cos(q_full[column]), np.sin(q_full[column])
            else:
                q[joint.idx_q] = q_full[column]
            v[joint.idx_v], a[joint.idx_v] = v_full[column], a_full[column]
            index[joint.idx_v] = column
        tau = np.zeros(len(mech.variables))
        tau[index] = pin.rnea(model, data, q, v, a)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        full_M = np.zeros((len(mech.variables),) * 2)
        full_M[np.ix_(index, index)] = M
        taus.append(tau)
        masses.append(full_M)
    return np.array(taus), np.array(masses)


@pytest.mark.parametrize("name", ROBOTS)
def test_real_robots_inverse_dynamics_and_mass_matrix_equal_pinocchios(name, tmp_path):
    urdf = next(p for p in collection() if p.name == name)
    import_urdf(urdf, tmp_path / "m", meshes=False)
    mech = cad2sim.load(tmp_path / "m", kernel="numpy")
    draft = plan_robot(urdf_record(urdf))
    key_of = {f"{j.key[0]}-{j.key[1]}": j for j in mech.model.joints}
    names = {
        mech.variables.index(key_of[key].variables[0].name): joint
        for joint, key in draft.joint_keys.items()
        if key_of[key].variables
    }
    rng = np.random.default_rng(0)
    Q = configurations(mech, 50, rng)
    Qd, Qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    full = mech.solve(Q)
    G = dependence(mech.kinematics.assembly, full)
    velocity, acceleration = np.einsum("nvi,ni->nv", G, Qd), np.einsum("nvi,ni->nv", G, Qdd)
    tau, M = pinocchio_dynamics(urdf, mech, names, full, velocity, acceleration)
    assert relative(mech.inverse_dynamics(Q, Qd, Qdd), np.einsum("nvi,nv->ni", G, tau)) < 1e-10
    assert relative(mech.mass_matrix(Q), np.einsum("nvi,nvw,nwj->nij", G, M, G)) < 1e-10


@pytest.mark.parametrize("example", ["planar_2r", "scara", "arm_6r", "arm_7dof", "gear_rack"])
def test_the_urdf_export_of_each_example_has_cad2sims_dynamics_in_pinocchio(example, tmp_path):
    """The inertials cad2sim writes (parallel-axis shifts, frames, couplings as mimic joints
    that pinocchio leaves independent: compared through G)."""
    mech = cad2sim.load(EXAMPLES / example, kernel="numpy")
    urdf = export(mech, "urdf", tmp_path).main["urdf"]
    exported = export_names(mech.model).joint
    names = {
        mech.variables.index(j.variables[0].name): exported[j.key]
        for j in mech.model.joints
        if j.variables
    }
    rng = np.random.default_rng(1)
    Q = mech.sample(30, rng)
    Qd, Qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    full = mech.solve(Q)
    G = dependence(mech.kinematics.assembly, full)
    velocity, acceleration = np.einsum("nvi,ni->nv", G, Qd), np.einsum("nvi,ni->nv", G, Qdd)
    tau, M = pinocchio_dynamics(urdf, mech, names, full, velocity, acceleration)
    # the URDF holds the inertials to 12 significant digits
    assert relative(mech.inverse_dynamics(Q, Qd, Qdd), np.einsum("nvi,nv->ni", G, tau)) < 1e-9
    assert relative(mech.mass_matrix(Q), np.einsum("nvi,nvw,nwj->nij", G, M, G)) < 1e-9


@pytest.mark.parametrize("example", ["arm_7dof", "gear_rack", "camera_rig", "screw_jack"])
def test_forward_dynamics_inverts_inverse_dynamics(example):
    mech = cad2sim.load(EXAMPLES / example, kernel="numpy")
    rng = np.random.default_rng(2)
    Q = mech.sample(20, rng)
    Qd, Qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    tau = mech.inverse_dynamics(Q, Qd, Qdd)
    assert relative(mech.forward_dynamics(Q, Qd, tau), Qdd) < 1e-10
    M = mech.mass_matrix(Q)
    np.testing.assert_allclose(M, np.swapaxes(M, 1, 2), rtol=0, atol=1e-12 * np.abs(M).max())
    assert (np.linalg.eigvalsh(M) > 0).all()
    np.testing.assert_allclose(mech.gravity(Q[0]), mech.inverse_dynamics(Q[0], 0 * Q[0], 0 * Q[0]))


def test_gravity_is_the_gradient_of_the_potential_energy():
    """An independent check of g(q): central differences of Σ m g·c(q), the links' COMs from FK."""
    mech = cad2sim.load(EXAMPLES / "arm_6r", kernel="numpy")
    g = np.array([0.3, -1.0, -9.5])
    model = mech.model
    entering = {j.key[1]: j.frame(j.key[1]) for j in model.joints}

    def potential(q):
        poses = mech.fk(q)
        energy = 0.0
        for link, inertial in model.inertials.items():
            if link == 1:
                continue
            from cad2sim.model.graph import body_pose

            T = poses[entering[link]] @ np.linalg.inv(body_pose(model, link))
            c = T[:3, :3] @ np.asarray(inertial.com) + T[:3, 3]
            energy -= inertial.mass * g @ c
        return energy

    q = mech.sample(1, np.random.default_rng(3))[0]
    h = 1e-6
    numeric = [(potential(q + h * e) - potential(q - h * e)) / (2 * h) for e in np.eye(mech.dof)]
    np.testing.assert_allclose(mech.gravity(q, g), numeric, rtol=1e-6, atol=1e-6)


def test_bad_shapes_are_refused_by_name():
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    with pytest.raises(cad2sim.InputError, match="qd must have the shape of q"):
        mech.inverse_dynamics([0, 0], [0, 0, 0], [0, 0])
    with pytest.raises(cad2sim.InputError, match="g must be a finite 3-vector"):
        mech.gravity([0, 0], g=[0, 0])


def test_a_payload_adds_a_point_mass_at_its_frame():
    """Against the point mass's own mechanics: its weight through the frame's linear Jacobian,
    m J_vᵀ J_v in the mass matrix, and m J_vᵀ a in the torques of a motion."""
    mech = cad2sim.load(EXAMPLES / "arm_7dof", kernel="numpy")
    rng = np.random.default_rng(4)
    Q = mech.sample(10, rng)
    Qd, Qdd = rng.normal(size=Q.shape), rng.normal(size=Q.shape)
    m, frame, g = 2.5, "F_8_tcp", np.array([0.0, 0.0, -9.81])
    J = mech.jacobian(Q, frame)[:, :3]  # (N, 3, dof): the point's linear velocity per q̇
    extra_M = mech.mass_matrix(Q, payload=(m, frame)) - mech.mass_matrix(Q)
    np.testing.assert_allclose(extra_M, m * np.swapaxes(J, 1, 2) @ J, atol=1e-10)
    extra_g = mech.gravity(Q, payload=(m, frame)) - mech.gravity(Q)
    np.testing.assert_allclose(extra_g, -m * np.einsum("nij,i->nj", J, g), atol=1e-10)
    # the point's acceleration: J q̈ + (J̇ q̇) with J̇ q̇ from a central difference along q̇
    h = 1e-6
    Jp, Jm = mech.jacobian(Q + h * Qd, frame)[:, :3], mech.jacobian(Q - h * Qd, frame)[:, :3]
    a = np.einsum("nij,nj->ni", J, Qdd) + np.einsum("nij,nj->ni", (Jp - Jm) / (2 * h), Qd)
    extra_tau = mech.inverse_dynamics(Q, Qd, Qdd, payload=(m, frame)) - mech.inverse_dynamics(
        Q, Qd, Qdd
    )
    np.testing.assert_allclose(extra_tau, m * np.einsum("nij,ni->nj", J, a - g), atol=1e-6)
    with pytest.raises(cad2sim.InputError, match="payload frame 'F_nope'"):
        mech.gravity(Q[0], payload=(1.0, "F_nope"))


def test_check_warns_of_implausible_inertials_with_the_link_and_numbers(tmp_path):
    """A near-zero mass, a point-like inertia and a COM in the wrong units, planted in a copy of
    arm_7dof: check says each (and the shipped examples trigger none)."""
    import shutil

    import yaml
    from typer.testing import CliRunner

    from cad2sim.cli import app

    folder = tmp_path / "arm"
    shutil.copytree(EXAMPLES / "arm_7dof", folder)
    dynamics = yaml.safe_load((folder / "dynamics.yaml").read_text())
    dynamics["link3"]["mass"] = 1e-6
    dynamics["link5"]["inertia"] = [1e-12, 1e-12, 1e-12, 0, 0, 0]
    dynamics["link7"]["com"] = [x * 1000 for x in dynamics["link7"]["com"]]  # mm read as m
    (folder / "dynamics.yaml").write_text(yaml.safe_dump(dynamics))
    result = CliRunner().invoke(app, ["check", str(folder)])
    assert result.exit_code == 0, result.output
    assert "link link3: mass 1e-06 kg is near zero for a moving link" in result.output
    assert "link link5: smallest principal inertia 1e-12 kg*mm^2 is tiny" in result.output
    assert "link link7: COM" in result.output and "in the right axes and units?" in result.output
    for example in ("arm_7dof", "scara", "v4_engine", "palletizer"):
        clean = CliRunner().invoke(app, ["check", str(EXAMPLES / example)])
        assert "warning: link" not in clean.output, clean.output


def test_a_double_pendulum_moves_as_mujoco_integrates_the_exported_mjcf(tmp_path):
    """planar_2r with gravity in its plane, released from rest: cad2sim's forward dynamics
    integrated by scipy (RK45, tight tolerances) against MuJoCo's RK4 on the exported MJCF."""
    mujoco = pytest.importorskip("mujoco")
    from scipy.integrate import solve_ivp

    mech = cad2sim.load(EXAMPLES / "planar_2r", kernel="numpy")
    xml = export(mech, "mjcf", tmp_path).main["mjcf"]
    model = mujoco.MjModel.from_xml_path(str(xml))
    g = np.array([0.0, -9.81, 0.0])
    model.opt.gravity[:] = g
    model.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    model.opt.timestep = 2e-4
    model.jnt_limited[:] = 0  # free swinging: no limits,
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT  # no contacts of the meshes
    data = mujoco.MjData(model)
    names = export_names(mech.model).joint
    address = [model.joint(names[j.key]).qposadr[0] for j in mech.model.joints if j.variables]
    q0 = np.array([0.9, -0.6])
    data.qpos[address] = q0
    steps = 5000  # 1 s
    for _ in range(steps):
        mujoco.mj_step(model, data)

    def rate(_, state):
        q, qd = state[:2], state[2:]
        return np.concatenate([qd, mech.forward_dynamics(q, qd, np.zeros(2), g)])

    answer = solve_ivp(rate, (0, steps * model.opt.timestep), [*q0, 0, 0], rtol=1e-11, atol=1e-12)
    final = answer.y[:, -1]
    assert np.abs(final[:2] - q0).max() > 0.3  # it swung
    np.testing.assert_allclose(data.qpos[address], final[:2], atol=1e-7)
    np.testing.assert_allclose(
        data.qvel[[model.joint(names[j.key]).dofadr[0] for j in mech.model.joints if j.variables]],
        final[2:],
        atol=1e-6,
    )
