"""Couplings (gears, racks, screws, belts): a follower moves by its leader's ratio, in the
kinematics, the Jacobians and every exported format's engine."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
import yaml

import cad2sim
from cad2sim.export import export
from conftest import EXAMPLES

GEARS = EXAMPLES / "gear_rack"
PINION = 0.020  # m, pitch radius
GEAR = 0.050


@pytest.fixture(scope="module")
def mech() -> cad2sim.Mechanism:
    return cad2sim.load(GEARS)


def test_the_gear_and_the_rack_follow_the_pinion(mech):
    assert mech.coordinates == ["q_1_2"]
    for angle in (-2.5, -0.4, 0.0, 1.0, 3.0):
        full = mech.solve([angle])
        np.testing.assert_allclose(full, [angle, -angle * PINION / GEAR, PINION * angle])
        poses = mech.fk([angle])
        # the marker sits on the gear 50 mm from its axis at (70, 0) mm, turning the other way
        turn = -angle * PINION / GEAR
        marker = [0.070 + 0.050 * math.cos(turn), 0.050 * math.sin(turn), 0.006]
        np.testing.assert_allclose(poses["F_3_marker"][:3, 3], marker, atol=1e-12)
        np.testing.assert_allclose(
            poses["F_4_tip"][:3, 3], [0.060 + PINION * angle, -0.026, 0], atol=1e-12
        )


def test_jacobians_follow_the_ratio(mech):
    q = np.array([0.7])
    step = 1e-6
    for frame in ("F_3_marker", "F_4_tip"):
        J = mech.jacobian(q, frame)
        plus, minus = mech.fk(q + step)[frame], mech.fk(q - step)[frame]
        np.testing.assert_allclose(J[:3, 0], (plus[:3, 3] - minus[:3, 3]) / (2 * step), atol=1e-9)
    J = mech.jacobian(q, "F_3_marker")
    np.testing.assert_allclose(J[3:, 0], [0, 0, -PINION / GEAR], atol=1e-12)


def test_the_urdf_mimic_moves_the_followers_in_pinocchio(mech, tmp_path):
    pin = pytest.importorskip("pinocchio")
    urdf = export(mech, "urdf", tmp_path).main["urdf"]
    model = pin.buildModelFromUrdf(str(urdf), mimic=True)  # the followers as mimic joints
    assert model.nq == 1
    data = model.createData()
    for angle in (-1.2, 0.3, 2.0):
        pin.forwardKinematics(model, data, np.array([angle]))
        pin.updateFramePlacements(model, data)
        for frame in ("F_3_marker", "F_4_tip"):
            T = data.oMf[model.getFrameId(frame)].homogeneous
            np.testing.assert_allclose(T, mech.fk([angle])[frame], atol=1e-9)


def test_the_mjcf_equalities_hold_where_cad2sim_puts_the_followers(mech, tmp_path):
    mujoco = pytest.importorskip("mujoco")
    path = export(mech, "mjcf", tmp_path).main["mjcf"]
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    assert model.neq == 2
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, k) for k in range(model.njnt)]
    for angle in (-1.0, 0.5):
        full = mech.solve([angle])
        data.qpos[:] = [full[mech.variables.index(n.replace("J_", "q_"))] for n in names]
        mujoco.mj_forward(model, data)
        equality = data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert equality.sum() == 2 and np.abs(data.efc_pos[equality]).max() < 1e-12
        data.qpos[names.index("J_1_3")] += 0.01  # the gear off its mesh: the equality says so
        mujoco.mj_forward(model, data)
        equality = data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY
        assert np.abs(data.efc_pos[equality]).max() == pytest.approx(0.01)


def test_openrave_and_sdf_write_the_relation(mech, tmp_path):
    result = export(mech, "openrave,sdf", tmp_path)
    robot = result.main["openrave"].read_text()
    assert 'mimic_pos="-0.4*J_1_2"' in robot and 'mimic_pos="0.02*J_1_2"' in robot
    sdf = result.main["sdf"].read_text()
    assert "<multiplier>-0.4</multiplier>" in sdf and "<multiplier>0.02</multiplier>" in sdf
    from cad2sim.verify import verify

    checks = {c.format: c for c in verify(mech, "openrave,sdf", n=20)}
    assert all(c.status in ("pass", "skipped") for c in checks.values())


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_compiled_kernel_follows_couplings_into_a_loop(example_copy, rng):
    """The palletizer's parallelogram input q_3_4 made to follow its shoulder q_2_3 (a belt
    with a ratio and an offset): the generated C, compiled, reproduces numpy's FK and
    Jacobians, the chain rule going through the coupling and the loop's closed form."""
    model = example_copy("palletizer")
    spec = yaml.safe_load(model.text("mechanism.yaml"))
    spec["couplings"] = [{"follower": "q_3_4", "leader": "q_2_3", "ratio": -0.5, "offset": 5}]
    model.write("mechanism.yaml", yaml.safe_dump(spec))
    reference = cad2sim.load(model.folder, kernel="numpy")
    assert reference.coordinates == ["q_1_2", "q_2_3", "q_5_7"]
    compiled = cad2sim.load(model.folder, kernel="auto")
    compiled.compile()
    assert compiled.kernel is not None
    Q = reference.sample(200, rng)
    for frame in reference.frames:
        np.testing.assert_allclose(
            compiled.fk(Q, frames=[frame])[frame], reference.fk(Q)[frame], atol=1e-12
        )
        np.testing.assert_allclose(
            compiled.jacobian(Q[:20], frame), reference.jacobian(Q[:20], frame), atol=1e-12
        )


@pytest.mark.parametrize(
    ("couplings", "message"),
    [
        ([{"follower": "q_9_9", "leader": "q_1_2", "ratio": 1}], "no variable q_9_9"),
        ([{"follower": "q_1_2", "leader": "q_1_2", "ratio": 1}], "cannot follow itself"),
        (
            [
                {"follower": "q_1_3", "leader": "q_1_2", "ratio": 1},
                {"follower": "q_1_3", "leader": "q_1_4", "ratio": 1},
            ],
            "q_1_3 already follows q_1_2",
        ),
        (
            [
                {"follower": "q_1_3", "leader": "q_1_2", "ratio": 1},
                {"follower": "q_1_2", "leader": "q_1_3", "ratio": 1},
            ],
            "in a circle: q_1_3 -> q_1_2 -> q_1_3",
        ),
        ([{"follower": "q_1_4", "leader": "q_1_2", "radii": [20, 50]}], "radii tie two angles"),
        ([{"follower": "q_1_3", "leader": "q_1_2", "pitch": 5}], "pitch ties an angle"),
        ([{"follower": "q_1_3", "leader": "q_1_2"}], "exactly one of ratio, radii or pitch"),
        ([{"follower": "q_1_3", "leader": "q_1_2", "radii": [0, 50]}], "radii must be positive"),
    ],
)
def test_bad_couplings_are_refused_with_what_is_wrong(example_copy, couplings, message):
    model = example_copy("gear_rack")
    spec = yaml.safe_load(model.text("mechanism.yaml"))
    spec["couplings"] = couplings
    model.write("mechanism.yaml", yaml.safe_dump(spec))
    with pytest.raises(cad2sim.ModelError, match=message):
        cad2sim.load(model.folder)


def test_a_loop_passive_variable_cannot_follow(example_copy):
    model = example_copy("fourbar")
    spec = yaml.safe_load(model.text("mechanism.yaml"))
    spec["couplings"] = [{"follower": "q_2_3", "leader": "q_1_2", "ratio": 2}]
    model.write("mechanism.yaml", yaml.safe_dump(spec))
    with pytest.raises(cad2sim.ModelError, match="q_2_3 is solved by its loop"):
        cad2sim.load(model.folder)


def test_an_offset_in_model_units_and_a_negative_ratio(example_copy):
    """planar_2r's elbow follows its shoulder: q_2_3 = -2 q_1_2 + 10 deg."""
    arm = example_copy("planar_2r")
    spec = yaml.safe_load(arm.text("mechanism.yaml"))
    spec["couplings"] = [{"follower": "q_2_3", "leader": "q_1_2", "ratio": -2, "offset": 10}]
    arm.write("mechanism.yaml", yaml.safe_dump(spec))
    mech = cad2sim.load(arm.folder)
    assert mech.coordinates == ["q_1_2"]
    np.testing.assert_allclose(mech.solve([0.5]), [0.5, -1.0 + math.radians(10)])
    J = mech.jacobian([0.5], mech.frames[-1])
    step = 1e-6
    plus, minus = mech.fk([0.5 + step])[mech.frames[-1]], mech.fk([0.5 - step])[mech.frames[-1]]
    np.testing.assert_allclose(J[:3, 0], (plus[:3, 3] - minus[:3, 3]) / (2 * step), atol=1e-9)
