"""import-mjcf on MuJoCo models nobody here wrote (dm_control's suite, Apache-2.0, copied in
tests/data/mjcf): every body's pose agrees with MuJoCo's own kinematics at random
configurations, and the inertials are MuJoCo's compiled ones."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

mujoco = pytest.importorskip("mujoco")

import cad2sim  # noqa: E402
from cad2sim.cli import app  # noqa: E402
from cad2sim.imports import import_mjcf  # noqa: E402
from cad2sim.imports.robot import plan_robot  # noqa: E402
from cad2sim.io.robots.mjcf import mjcf_record  # noqa: E402

SUITE = Path(__file__).parent / "data" / "mjcf" / "dm_control_suite"
MODELS = sorted(p for p in SUITE.glob("*.xml"))


def body_poses_in_mujoco(path: Path, mech: cad2sim.Mechanism, full: np.ndarray, keys) -> dict:
    """Every body's world pose in MuJoCo with each imported joint at qpos0 + cad2sim's value."""
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    columns = {
        f"{joint.key[0]}-{joint.key[1]}": [mech.variables.index(v.name) for v in joint.variables]
        for joint in mech.model.joints
    }
    out: dict[str, list[np.ndarray]] = {}
    for row in full:
        set_qpos(model, data, row, keys, columns)
        mujoco.mj_kinematics(model, data)
        for b in range(model.nbody):
            T = np.eye(4)
            T[:3, :3], T[:3, 3] = data.xmat[b].reshape(3, 3), data.xpos[b]
            out.setdefault(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b), []).append(T)
    return {name: np.array(T) for name, T in out.items()}


def set_qpos(model, data, row, keys, columns) -> None:
    """MuJoCo's qpos for cad2sim's full configuration ``row``: a hinge or slide at qpos0 plus
    its variable, a ball's quaternion from its three (Rz·Ry·Rx in the body's axes)."""
    data.qpos[:] = model.qpos0
    for name, key in keys.items():
        j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        adr, values = model.jnt_qposadr[j], row[columns[key]]
        if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_BALL:
            a, b, c = values
            R = axis(2, a) @ axis(1, b) @ axis(0, c)
            quat = np.zeros(4)
            mujoco.mju_mat2Quat(quat, R.ravel())
            data.qpos[adr : adr + 4] = quat
        else:
            data.qpos[adr] += values[0]


def axis(k: int, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    i, j = [(1, 2), (2, 0), (0, 1)][k]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_every_body_agrees_with_mujoco(path, tmp_path):
    import_mjcf(path, tmp_path / "m", meshes=False)
    mech = cad2sim.load(tmp_path / "m", kernel="numpy")
    draft = plan_robot(mjcf_record(path))
    lower = np.where(np.isfinite(mech.limits[:, 0]), mech.limits[:, 0], -np.pi)
    upper = np.where(np.isfinite(mech.limits[:, 1]), mech.limits[:, 1], np.pi)
    Q = np.random.default_rng(0).uniform(lower, upper, size=(100, mech.dof))
    full = mech.solve(Q)
    expected = body_poses_in_mujoco(path, mech, full, draft.joint_keys)
    poses = mech.fk(Q)
    for body, frame in draft.link_frames.items():
        got = np.broadcast_to(np.eye(4), (len(Q), 4, 4)) if frame == "F_world" else poses[frame]
        np.testing.assert_allclose(got, expected[body], rtol=0, atol=1e-9, err_msg=body)
    model = mujoco.MjModel.from_xml_path(str(path))
    total = sum(i.mass for i in mech.model.inertials.values())
    assert total == pytest.approx(float(model.body_mass.sum()), rel=1e-12)


def test_the_cli_writes_meshes_and_names_what_it_left(tmp_path):
    result = CliRunner().invoke(
        app, ["import-mjcf", str(SUITE / "cheetah.xml"), "-o", str(tmp_path / "c")]
    )
    assert result.exit_code == 0, result.output
    assert len(list((tmp_path / "c" / "meshes").glob("*.stl"))) >= 7
    spec = (tmp_path / "c" / "mechanism.yaml").read_text()
    assert "6 actuator element(s) not imported" in spec
    mech = cad2sim.import_mjcf(SUITE / "cheetah.xml").mechanism
    assert mech.dof == 9  # rootx, rootz, rooty and six leg hinges: a body with three joints


def test_a_free_joint_is_welded_and_said(tmp_path):
    draft = plan_robot(mjcf_record(SUITE / "humanoid.xml"))
    assert "free joint" in draft.text()


def test_what_mujoco_cannot_read_is_a_located_error(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body><joint type='nope'/></body></worldbody></mujoco>")
    result = CliRunner().invoke(app, ["import-mjcf", str(bad), "-o", str(tmp_path / "m")])
    assert result.exit_code == 2 and "MuJoCo cannot read it" in result.output, result.output
    assert not (tmp_path / "m").exists()


LOOPED = ["fourbar", "slider_crank", "palletizer", "platform_3rrr", "rssr", "v4_engine"]


@pytest.mark.parametrize("example", LOOPED)
def test_connect_equalities_close_loops_that_mujoco_finds_closed(example, tmp_path):
    """cad2sim's MJCF export of a looped example, imported back: its connects become cut
    joints of substructures cad2sim solves; at every solution MuJoCo's own connect constraints
    hold (anchor gaps) and every body is where MuJoCo's kinematics puts it."""
    from cad2sim.export import export
    from conftest import EXAMPLES

    original = cad2sim.load(EXAMPLES / example, kernel="numpy")
    xml = export(original, "mjcf", tmp_path / "x").main["mjcf"]
    import_mjcf(xml, tmp_path / "m", meshes=False)
    mech = cad2sim.load(tmp_path / "m", kernel="numpy")
    assert mech.model.substructures, "the connects became loops"
    Q = mech.sample(50, np.random.default_rng(0))
    full = mech.solve(Q)
    draft = plan_robot(mjcf_record(xml))
    expected = body_poses_in_mujoco(xml, mech, full, draft.joint_keys)
    poses = mech.fk(Q)
    for body, frame in draft.link_frames.items():
        got = np.broadcast_to(np.eye(4), (len(Q), 4, 4)) if frame == "F_world" else poses[frame]
        np.testing.assert_allclose(got, expected[body], rtol=0, atol=1e-9, err_msg=body)
    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    columns = {
        f"{j.key[0]}-{j.key[1]}": [mech.variables.index(v.name) for v in j.variables]
        for j in mech.model.joints
    }
    worst = 0.0
    for row in full:
        set_qpos(model, data, row, draft.joint_keys, columns)
        mujoco.mj_kinematics(model, data)
        for e in range(model.neq):
            b1, b2 = model.eq_obj1id[e], model.eq_obj2id[e]
            p1 = data.xpos[b1] + data.xmat[b1].reshape(3, 3) @ model.eq_data[e, :3]
            p2 = data.xpos[b2] + data.xmat[b2].reshape(3, 3) @ model.eq_data[e, 3:6]
            worst = max(worst, float(np.linalg.norm(p1 - p2)))
    assert worst < 1e-9, f"MuJoCo's connect anchors {worst:.1e} m apart"


BALLS = """<mujoco><worldbody><body name="upper" pos="0 0 1" euler="0 30 0">
  <joint name="shoulder" type="ball" pos="0 0 0.1"/>
  <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.02"/>
  <body name="lower" pos="0.3 0 0"><joint name="elbow" type="hinge" axis="0 1 1"/>
    <joint name="wrist" type="ball" range="0 40"/>
    <geom type="box" size="0.1 0.02 0.02"/><site name="tip" pos="0.1 0 0"/></body>
</body></worldbody></mujoco>"""


def test_ball_joints_are_spherical_joints_with_mujocos_rotation(tmp_path):
    path = tmp_path / "balls.xml"
    path.write_text(BALLS)
    import_mjcf(path, tmp_path / "m", meshes=False)
    mech = cad2sim.load(tmp_path / "m", kernel="numpy")
    assert [j.type for j in mech.model.joints if j.variables] == [
        "spherical",
        "revolute",
        "spherical",
    ]
    draft = plan_robot(mjcf_record(path))
    Q = np.random.default_rng(2).uniform(-2, 2, size=(40, mech.dof))
    full = mech.solve(Q)
    expected = body_poses_in_mujoco(path, mech, full, draft.joint_keys)
    poses = mech.fk(Q)
    for body, frame in draft.link_frames.items():
        if frame != "F_world":
            np.testing.assert_allclose(poses[frame], expected[body], rtol=0, atol=1e-9)
    assert "cone limit (40 deg)" in (tmp_path / "m" / "mechanism.yaml").read_text()


RSSR = """<mujoco><worldbody>
  <body name="crank"><joint name="motor" type="hinge" axis="0 0 1"/>
    <geom type="capsule" fromto="0 0 0 0.1 0 0" size="0.01"/>
    <body name="rod" pos="0.1 0 0"><joint name="ball" type="ball"/>
      <geom type="capsule" fromto="0 0 0 0.2 0.25 0.05" size="0.01"/></body></body>
  <body name="rocker" pos="0.3 0.25 0"><joint name="pivot" type="hinge" axis="1 0 0"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.05" size="0.01"/></body>
</worldbody>
<equality><connect body1="rod" body2="rocker" anchor="0.2 0.25 0.05"/></equality>
<actuator><motor joint="motor"/></actuator></mujoco>"""


def test_a_loop_through_a_rod_on_balls_keeps_the_files_motor_and_idles_the_spin(tmp_path):
    """A spatial RSSR closed by <connect> (a leg linkage's shape): the input is the joint the
    file actuates, the rod's spin about itself is idle (not a second input, not a refusal), and
    at every input the loop closes where MuJoCo's own connect says it does."""
    xml = tmp_path / "rssr.xml"
    xml.write_text(RSSR)
    result = import_mjcf(xml, tmp_path / "m", meshes=False)
    mech = result.mechanism
    (sub,) = mech.model.substructures
    motor = result.draft.joint_keys["motor"].replace("-", "_")
    assert sub.inputs == (f"q_{motor}",) and len(sub.idle) == 1, (sub.inputs, sub.idle)
    assert not any(k.startswith("substructures") for k in result.draft.decide)
    Q = np.linspace(-0.4, 0.4, 9)[:, None]
    full = mech.solve(Q)
    model = mujoco.MjModel.from_xml_path(str(xml))
    data = mujoco.MjData(model)
    columns = {
        f"{j.key[0]}-{j.key[1]}": [mech.variables.index(v.name) for v in j.variables]
        for j in mech.model.joints
    }
    for row in full:
        set_qpos(model, data, row, result.draft.joint_keys, columns)
        mujoco.mj_kinematics(model, data)
        b1, b2 = model.eq_obj1id[0], model.eq_obj2id[0]
        p1 = data.xpos[b1] + data.xmat[b1].reshape(3, 3) @ model.eq_data[0, :3]
        p2 = data.xpos[b2] + data.xmat[b2].reshape(3, 3) @ model.eq_data[0, 3:6]
        assert np.linalg.norm(p1 - p2) < 1e-9
