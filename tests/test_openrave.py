"""OpenRAVE export, checked by the strict reader (the rules of OpenRAVE's XML reader) whose FK is
itself checked against pinocchio."""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import cad2sim
from cad2sim.export import export
from cad2sim.export.structure import build_structure
from cad2sim.verify import verify
from cad2sim.verify.engines import Pinocchio, engine_values
from cad2sim.verify.openrave import OpenRaveFormatError, read_openrave
from conftest import EXAMPLE_NAMES, EXAMPLES, assert_matches_golden

GOLDEN = os.path.join(os.path.dirname(__file__), "golden")
EXPRESSIBLE = [e for e in EXAMPLE_NAMES if e != "platform_3rrr"]


@pytest.mark.parametrize("example", EXPRESSIBLE)
def test_every_example_reproduces_cad2sim(example):
    (check,) = verify(cad2sim.load(EXAMPLES / example), ["openrave"], n=40, seed=5)
    assert check.passed, check


def test_a_multi_input_loop_is_reported_not_silently_dropped(tmp_path):
    mech = cad2sim.load(EXAMPLES / "platform_3rrr")
    result = export(mech, "openrave", tmp_path)
    (reasons,) = result.inexpressible.values()
    assert any("platform has 3 inputs" in w for w in reasons)
    assert any("passive joints J_2_5, J_3_6" in w for w in reasons)
    (check,) = verify(mech, ["openrave"], n=10)
    assert check.status == "not expressible" and "platform has 3 inputs" in check.reason
    assert not check.failed  # a limit of the format, not a mismatch: verify exits 0


def test_four_bar_and_slider_crank_get_exact_equations(tmp_path):
    result = export(cad2sim.load(EXAMPLES / "fourbar"), "openrave", tmp_path)
    assert not result.warnings  # exact: no fit to report
    root = ET.parse(result.main["openrave"]).getroot()
    joints = {j.get("name"): j for j in root.iter("Joint")}
    assert "atan2" in joints["J_1_4"].get("mimic_pos")
    assert joints["J_1_4"].get("enable") == "false"
    assert joints["J_1_2"].get("circular") == "true"
    assert "J_3_4" not in joints  # the cut joint ...
    assert root.find("KinBody/adjacent").text == "coupler rocker"  # ... replaced by <adjacent>


@pytest.mark.parametrize("example", ["fourbar", "slider_crank", "wiper"])
def test_exact_equations_are_short_enough_to_read(example, tmp_path):
    path = export(cad2sim.load(EXAMPLES / example), "openrave", tmp_path).main["openrave"]
    equations = [
        j.get(a)
        for j in ET.parse(path).getroot().iter("Joint")
        for a in ("mimic_pos", "mimic_vel")
        if j.get("mimic_pos") and not j.get("name").endswith("slide")
    ]
    assert len(equations) == 4
    assert all(len(e) < 2000 for e in equations), [len(e) for e in equations]
    assert os.path.getsize(path) < 12_000


@pytest.mark.parametrize("example", ["fourbar", "slider_crank", "wiper"])
def test_mimic_velocity_is_the_derivative_of_the_position(example, tmp_path):
    from cad2sim.verify.openrave import _evaluate

    path = export(cad2sim.load(EXAMPLES / example), "openrave", tmp_path).main["openrave"]
    u = np.linspace(-3, 3, 61)
    h = 1e-6
    for joint in ET.parse(path).getroot().iter("Joint"):
        if joint.get("mimic_pos") is None or joint.get("name").endswith("slide"):
            continue
        position, velocity = joint.get("mimic_pos"), joint.get("mimic_vel")
        leader, expression = velocity[1:].split(" ", 1)
        numeric = _evaluate(position, {leader: u + h}) - _evaluate(position, {leader: u - h})
        numeric = (numeric + np.pi) % (2 * np.pi) - np.pi  # atan2 may wrap between the two
        np.testing.assert_allclose(_evaluate(expression, {leader: u}), numeric / (2 * h), atol=1e-6)


def test_other_single_input_loops_get_fitted_equations_with_their_error(example_copy, tmp_path):
    model = example_copy("fourbar")  # driven at the coupler: no closed form for that
    model.replace("mechanism.yaml", "inputs: [q_1_2]", "inputs: [q_2_3]")
    mech = cad2sim.load(model.folder)
    result = export(mech, "openrave", tmp_path)
    fitted = [w for w in result.warnings if "fitted expression" in w]
    assert fitted and all("largest error" in w for w in fitted)
    error = max(float(w.split("largest error ")[1].split()[0]) for w in fitted)
    (check,) = verify(mech, ["openrave"], n=30, tolerance=max(1e-9, 10 * error))
    assert check.passed, check


def test_parallelogram_and_screw_are_exact_mimics(tmp_path):
    pallet = export(cad2sim.load(EXAMPLES / "palletizer"), "openrave", tmp_path / "p")
    assert not pallet.warnings
    joints = {j.get("name"): j for j in ET.parse(pallet.main["openrave"]).getroot().iter("Joint")}
    assert joints["J_3_6"].get("mimic_pos") == "1*J_3_4"
    assert joints["J_4_5"].get("mimic_pos") == "-1*J_3_4"
    jack = export(cad2sim.load(EXAMPLES / "screw_jack"), "openrave", tmp_path / "s")
    joints = {j.get("name"): j for j in ET.parse(jack.main["openrave"]).getroot().iter("Joint")}
    slide = joints["J_1_2_slide"]
    assert slide.get("type") == "slider" and slide.get("enable") == "false"
    assert float(slide.get("mimic_pos").split("*")[0]) == pytest.approx(0.006 / (2 * np.pi))


def test_manipulator_for_the_end_effector(tmp_path):
    mech = cad2sim.load(EXAMPLES / "arm_6r")
    root = ET.parse(export(mech, "openrave", tmp_path).main["openrave"]).getroot()
    manipulator = root.find("Manipulator")
    assert manipulator.get("name") == "F_7_tool"
    assert manipulator.find("base").text == "pedestal"
    assert manipulator.find("effector").text == "flange"
    bodies = [b.get("name") for b in root.iter("Body") if b.get("name")]
    assert "F_7_flange" in bodies and "F_1_cell" in bodies  # other frames: dummy bodies


def test_fixed_joint_uses_the_static_idiom(tmp_path):
    T = np.eye(4)
    tip = np.eye(4)
    tip[:3, 3] = [0.1, 0.2, 0.3]
    mech = cad2sim.build(
        {
            "name": "bracket",
            "links": {1: "base", 2: "plate", 3: "sensor"},
            "joints": {"1-2": {"type": "revolute", "limits": [-1, 1]}, "2-3": {"type": "fixed"}},
        },
        {"F_1_2_1": T, "F_1_2_2": T, "F_2_3_2": tip, "F_2_3_3": tip},
    )
    root = ET.parse(export(mech, "openrave", tmp_path).main["openrave"]).getroot()
    fixed = next(j for j in root.iter("Joint") if j.get("name") == "J_2_3")
    assert fixed.get("enable") == "false" and fixed.find("limitsrad").text == "0 0"
    (check,) = verify(mech, ["openrave"], n=10)
    assert check.passed


def test_golden_file(tmp_path):
    text = (
        export(cad2sim.load(EXAMPLES / "scara"), "openrave", tmp_path).main["openrave"].read_text()
    )
    assert_matches_golden(text, os.path.join(GOLDEN, "scara.robot.xml"))


@pytest.mark.parametrize("example", ["arm_7dof", "camera_rig", "screw_jack", "palletizer"])
def test_the_readers_fk_agrees_with_pinocchio_on_the_urdf(example, tmp_path, rng):
    """The strict reader is itself an FK engine: check it against pinocchio, independently of
    cad2sim's own FK, on the same mechanism exported as URDF."""
    pytest.importorskip("pinocchio")
    mech = cad2sim.load(EXAMPLES / example)
    result = export(mech, "all", tmp_path)
    structure = build_structure(mech)
    lower = np.where(np.isfinite(mech.limits[:, 0]), mech.limits[:, 0], -np.pi)
    upper = np.where(np.isfinite(mech.limits[:, 1]), mech.limits[:, 1], np.pi)
    full = mech.solve(rng.uniform(lower, upper, (30, mech.dof)))
    robot = read_openrave(result.main["openrave"])
    values = engine_values(structure, full, mech.variables)
    rave = robot.fk({j.name: values[j.name] for j in robot.joints if j.active})
    pin = Pinocchio.poses(result.main["urdf"], structure, full, mech.variables).poses
    for body in structure.bodies:
        if body.link is not None:
            np.testing.assert_allclose(rave[body.name], pin[body.name], atol=1e-9)


BROKEN = {
    "unknown tag": (
        '<Body name="turret"',
        '<Bogus/><Body name="turret"',
        "<Bogus> in <KinBody> would be ignored",
    ),
    "body after a joint": (
        "</KinBody>",
        '<Body name="late" type="dynamic"><Translation>0 0 0'
        "</Translation><RotationMat>1 0 0 0 1 0 0 0 1</RotationMat><Mass "
        'type="custom"><total>1</total><com>0 0 0</com><inertia>1 0 0 0 1 0 '
        "0 0 1</inertia></Mass></Body></KinBody>",
        "body late comes after a joint",
    ),
    "missing axis": ("<axis>0 0 1</axis>", "", "needs a non-zero <axis>"),
    "revolute type": ('type="hinge"', 'type="revolute"', "is not hinge or slider"),
    "reversed limits": (
        "<limitsrad>-2.96705972839 2.96705972839</limitsrad>",
        "<limitsrad>2.9 -2.9</limitsrad>",
        "lower <= upper",
    ),
    "unknown body": (
        "<Body>pedestal</Body>",
        "<Body>pedstal</Body>",
        "needs two declared <Body> names",
    ),
    "default mass": ('<Mass type="custom">', "<Mass>", 'needs one <Mass type="custom">'),
    "joint name inside a function name": (
        'name="J_1_2"',
        'name="co"',
        "occurs inside the function name cos",
    ),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_the_strict_reader_refuses_what_openrave_would_misread(case, tmp_path):
    old, new, message = BROKEN[case]
    path = export(cad2sim.load(EXAMPLES / "arm_6r"), "openrave", tmp_path).main["openrave"]
    text = path.read_text()
    assert old in text, old
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(OpenRaveFormatError, match=message.replace("(", r"\(").replace(")", r"\)")):
        read_openrave(path)


@pytest.mark.parametrize("example", ["fourbar", "slider_crank", "wiper", "palletizer"])
def test_passive_joints_take_the_values_cad2sim_solves_not_another_turn(example, tmp_path, rng):
    """OpenRAVE evaluates each passive joint from its mimic equation: the value must be the
    one mech.solve gives (continuous along the branch), not the same pose a turn away, or a
    controller reading the joint values sees a jump of 2π."""
    from cad2sim.verify.openrave import _evaluate, read_openrave

    mech = cad2sim.load(EXAMPLES / example)
    robot = read_openrave(export(mech, "openrave", tmp_path).main["openrave"])
    names = {f"q_{i}_{j}": f"J_{i}_{j}" for i, j in (j.key for j in mech.model.joints)}
    Q = mech.sample(200, rng)
    full = mech.solve(Q)
    values = {names[c]: Q[:, k] for k, c in enumerate(mech.coordinates)}
    checked = 0
    for joint in robot.joints:
        if joint.mimic is None or joint.name in values:
            continue
        variable = next(v for v, n in names.items() if n == joint.name)
        engine = np.asarray(_evaluate(joint.mimic, values), dtype=float)
        expected = full[:, mech.variables.index(variable)]
        np.testing.assert_allclose(engine, expected, rtol=0, atol=1e-9, err_msg=joint.name)
        checked += 1
    assert checked
