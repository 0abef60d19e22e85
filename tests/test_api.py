"""The public Python API: names, shapes, immutability, clear errors."""

from __future__ import annotations

import numpy as np
import pytest

import cad2sim
from conftest import EXAMPLES


def test_public_names():
    assert sorted(cad2sim.__all__) == sorted(
        [
            "AssemblyError",
            "Cad2SimError",
            "Cad2SimWarning",
            "ExportError",
            "IMPORTERS",
            "Imported",
            "InexpressibleError",
            "InputError",
            "LimitWarning",
            "Mechanism",
            "MechanismSpec",
            "ModelError",
            "Problem",
            "Viewer",
            "Workspace",
            "__version__",
            "build",
            "import_",
            "import_freecad",
            "import_mjcf",
            "import_sdf",
            "import_step",
            "import_urdf",
            "load",
            "workspace",
        ]
    )
    assert issubclass(cad2sim.ModelError, cad2sim.Cad2SimError)
    assert issubclass(cad2sim.InputError, ValueError)


def test_coordinates_frames_and_shapes():
    mech = cad2sim.load(EXAMPLES / "arm_6r")
    assert mech.coordinates == ["q_1_2", "q_2_3", "q_3_4", "q_4_5", "q_5_6", "q_6_7"]
    assert "F_7_tool" in mech.frames and len(mech.frames) == 15
    assert mech.fk(np.zeros(6))["F_7_tool"].shape == (4, 4)
    batch = mech.fk(np.zeros((11, 6)))
    assert set(batch) == set(mech.frames)
    assert batch["F_7_tool"].shape == (11, 4, 4)
    only = mech.fk(np.zeros((3, 6)), frames=["F_7_tool"])
    assert list(only) == ["F_7_tool"]
    np.testing.assert_allclose(mech.limits[0], np.deg2rad([-170, 170]))


def test_model_is_immutable():
    mech = cad2sim.load(EXAMPLES / "scara")
    frame = mech.model.frames[0]
    with pytest.raises(ValueError, match="read-only"):
        frame.pose[0, 3] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        mech.model.inertials[1].com[0] = 1.0
    with pytest.raises(AttributeError):
        mech.model.name = "other"  # type: ignore[misc]


def test_units_are_converted_once_at_the_boundary():
    mech = cad2sim.load(EXAMPLES / "scara")  # mm, deg, kg in the files
    base = mech.model.frame["F_1_2_1"]
    assert base.pose[2, 3] == pytest.approx(0.400)
    assert mech.model.joint[(3, 4)].limits[0] == pytest.approx((0.0, 0.200))
    assert mech.model.joint[(1, 2)].velocity[0] == pytest.approx(np.deg2rad(420))
    inertial = mech.model.inertials[1]
    assert inertial.com[2] == pytest.approx(0.200)
    # dynamics.yaml gives kg*mm^2; SI inside
    assert inertial.inertia[0, 0] == pytest.approx(698810e-6, rel=1e-5)


def test_wrong_q_shape_and_unknown_frame():
    mech = cad2sim.load(EXAMPLES / "planar_2r")
    with pytest.raises(cad2sim.InputError, match=r"q must have shape \(2,\) or \(N, 2\)"):
        mech.fk(np.zeros(3))
    with pytest.raises(cad2sim.InputError, match="unknown frame"):
        mech.fk(np.zeros(2), frames=["F_9_x"])


def test_build_from_memory_uses_spec_units():
    T = np.eye(4)
    T2 = np.eye(4)
    T2[0, 3] = 500.0  # mm
    mech = cad2sim.build(
        {
            "name": "slide",
            "units": {"length": "mm"},
            "links": {1: "rail", 2: "carriage"},
            "joints": {"1-2": {"type": "prismatic"}},
        },
        {"F_1_2_1": T, "F_1_2_2": T, "F_2_tip": T2},
    )
    tip = mech.fk([0.25])["F_2_tip"]
    np.testing.assert_allclose(tip[:3, 3], [0.5, 0, 0.25])


@pytest.mark.filterwarnings("ignore::cad2sim.ground.errors.LimitWarning")  # geometry, any q
def test_python_spec_matches_equivalent_yaml(tmp_path, example_copy):
    rig = example_copy("camera_rig")
    yaml_text = """
name: camera_rig
units: {length: mm, angle: deg, mass: kg}
links: {1: floor, 2: cart, 3: mast, 4: head}
joints:
  1-2: {type: planar, limits: [[-3000, 3000], [-3000, 3000], null]}
  2-3: {type: cylindrical, limits: [null, [0, 600]]}
  3-4: {type: spherical, limits: [[-180, 180], [-60, 60], [-30, 30]]}
"""
    from_python = cad2sim.load(rig.folder)
    (rig.folder / "mechanism.py").unlink()
    rig.write("mechanism.yaml", yaml_text)
    from_yaml = cad2sim.load(rig.folder)
    assert from_python.model.joints == from_yaml.model.joints
    q = np.random.default_rng(1).uniform(-1, 1, (5, 8))
    np.testing.assert_array_equal(from_python.fk(q)["F_4_camera"], from_yaml.fk(q)["F_4_camera"])


def test_a_configuration_outside_the_limits_warns_once_in_model_units():
    mech = cad2sim.load(EXAMPLES / "scara")
    q = np.radians([[200.0, 0, 0, 0], [10.0, 0, 0, 0], [-140.0, 0, 0, 0]])
    q[:, 2] = 0.1  # inside 0..200 mm
    with pytest.warns(cad2sim.LimitWarning) as caught:
        mech.fk(q)
    (warning,) = caught
    assert str(warning.message) == (
        "scara: outside the joint limits in 2 of 3 configurations: "
        "q_1_2 = 200 deg (limits -132..132 deg)"
    )
    assert mech.outside_limits(q[1]) is None


def test_the_cli_says_it_once_per_command():
    from typer.testing import CliRunner

    from cad2sim.cli import app

    result = CliRunner().invoke(app, ["fk", str(EXAMPLES / "scara"), "--q", "0 0 250 0"])
    assert result.exit_code == 0
    assert result.output.count("outside the joint limits") == 1
    assert "q_3_4 = 250 mm (limits 0..200 mm)" in result.output
