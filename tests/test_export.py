"""Exports proven in their engines (pinocchio for URDF, MuJoCo for MJCF), golden files, assets,
mass properties against closed forms, and failures that leave nothing behind."""

from __future__ import annotations

import os
import shutil
import xml.etree.ElementTree as ET

import numpy as np
import pytest
import trimesh

import cad2sim
from cad2sim.export import export
from cad2sim.export.assets import TINY_MASS
from cad2sim.io.meshes import mass_from_mesh
from cad2sim.model.mass import combine
from cad2sim.verify import verify
from conftest import EXAMPLE_NAMES, EXAMPLES, assert_matches_golden

GOLDEN = os.path.join(os.path.dirname(__file__), "golden")
FORMATS = ["urdf", "mjcf", "sdf"]


@pytest.mark.parametrize("example", EXAMPLE_NAMES)
def test_every_example_reproduces_cad2sim_in_every_engine(example):
    mech = cad2sim.load(EXAMPLES / example)
    for check in verify(mech, FORMATS, n=40, seed=3):
        assert check.passed, check
        assert check.position < 1e-9 and check.rotation < 1e-9
        if mech.model.substructures:
            assert check.closure is not None and check.closure < 1e-9
        assert check.dynamics is not None and check.dynamics < 1e-9  # every example has inertials


@pytest.mark.parametrize("fault", ["COM at the body origin", "inertia in world axes", "half mass"])
def test_a_wrong_inertial_fails_verify_in_every_engine(fault, monkeypatch):
    """The classic exporter faults planted in the plan every writer reads: a COM lost (no
    parallel-axis shift), the inertia left in CAD axes, a mass lost.  The poses still match;
    the inertials column catches it."""
    import dataclasses

    import cad2sim.export.plan as plan_module

    original = plan_module.body_assets
    target = "link4"

    def planted(model, body, folder, warnings):
        assets = original(model, body, folder, warnings)
        if body.name != target:
            return assets
        inertial = assets.inertial
        R = body.T_world_body[:3, :3]
        changed = {
            "COM at the body origin": {"com": np.zeros(3)},
            "inertia in world axes": {"inertia": R @ inertial.inertia @ R.T},
            "half mass": {"mass": inertial.mass / 2},
        }[fault]
        return dataclasses.replace(assets, inertial=dataclasses.replace(inertial, **changed))

    monkeypatch.setattr(plan_module, "body_assets", planted)
    mech = cad2sim.load(EXAMPLES / "arm_7dof")
    assert any(b.name == target for b in plan_module.build_structure(mech).bodies)
    for check in verify(mech, FORMATS, n=20):
        assert check.status == "FAIL", check
        assert check.position < 1e-9 and check.rotation < 1e-9
        assert check.dynamics is not None and check.dynamics > 1e-6
        assert "inertials: forces or mass matrix off by" in check.reason


@pytest.mark.parametrize(
    ("example", "fmt", "suffix"),
    [
        ("scara", "urdf", ".urdf"),
        ("scara", "mjcf", ".xml"),
        ("fourbar", "urdf", ".urdf"),
        ("fourbar", "mjcf", ".xml"),
        ("scara", "sdf", ".sdf"),
        ("fourbar", "sdf", ".sdf"),
    ],
)
def test_golden_files(example, fmt, suffix, tmp_path):
    """The written text, so unintended changes show up in review."""
    result = export(cad2sim.load(EXAMPLES / example), fmt, tmp_path)
    assert_matches_golden(result.main[fmt].read_text(), os.path.join(GOLDEN, f"{example}{suffix}"))


def test_mujoco_compiles_and_steps_without_warnings(tmp_path):
    mujoco = pytest.importorskip("mujoco")
    for example in EXAMPLE_NAMES:
        path = export(cad2sim.load(EXAMPLES / example), "mjcf", tmp_path / example).main["mjcf"]
        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        for _ in range(200):
            mujoco.mj_step(model, data)
        assert not [w.number for w in data.warning if w.number], example


@pytest.mark.parametrize(
    ("example", "inputs"),
    [
        ("fourbar", {"J_1_2": 1.0}),
        ("slider_crank", {"J_1_2": 2.0}),
        ("palletizer", {"J_1_2": 0.3, "J_2_3": 0.2, "J_3_4": -0.4, "J_5_7": 1.0}),
        ("platform_3rrr", {"J_1_2": 0.05, "J_1_3": -0.04, "J_1_4": 0.02}),
    ],
)
def test_mujoco_closes_the_loops_by_itself(example, inputs, tmp_path):
    """Inputs held, passive joints started off by 0.05 rad: MuJoCo's equality constraints pull the
    loop closed, onto cad2sim's solution."""
    mujoco = pytest.importorskip("mujoco")
    mech = cad2sim.load(EXAMPLES / example)
    path = export(mech, "mjcf", tmp_path).main["mjcf"]
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    model.opt.gravity[:] = 0
    model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    q = np.array([inputs[f"J_{c[2:]}"] for c in mech.coordinates])
    full = mech.solve(q)
    joints = {
        f"J_{v[2:]}": value
        for v, value in zip(mech.variables, full, strict=True)
        if v not in set(mech.model.cut_joints_variables())
    }
    for name, value in joints.items():
        data.qpos[model.joint(name).qposadr[0]] = value + (0.0 if name in inputs else 0.05)
    for _ in range(3000):
        for name, value in inputs.items():
            data.qpos[model.joint(name).qposadr[0]] = value
            data.qvel[model.joint(name).dofadr[0]] = 0.0
        mujoco.mj_step(model, data)
    for name, value in joints.items():
        assert abs(data.qpos[model.joint(name).qposadr[0]] - value) < 1e-6, name


def test_urdf_mimics_parallelogram_and_describes_open_loops(tmp_path):
    palletizer = export(cad2sim.load(EXAMPLES / "palletizer"), "urdf", tmp_path / "p")
    assert not [w for w in palletizer.warnings if "cannot close" in w]
    joints = {j.get("name"): j for j in ET.parse(palletizer.main["urdf"]).getroot().iter("joint")}
    mimic = joints["J_3_6"].find("mimic")
    assert mimic is not None and mimic.get("joint") == "J_3_4" and mimic.get("multiplier") == "1"
    assert joints["J_4_5"].find("mimic").get("multiplier") == "-1"
    fourbar = export(cad2sim.load(EXAMPLES / "fourbar"), "urdf", tmp_path / "f")
    assert any("a plain URDF consumer will not close them" in w for w in fourbar.warnings)
    sidecar = (tmp_path / "f" / "fourbar.loops.yaml").read_text()
    assert "joint: J_3_4" in sidecar and "inputs:\n  - J_1_2" in sidecar


def test_links_without_meshes_or_dynamics(tmp_path):
    T = np.eye(4)
    tip = np.eye(4)
    tip[0, 3] = 400.0
    mech = cad2sim.build(
        {
            "name": "bare",
            "units": {"length": "mm"},
            "links": {1: "rail", 2: "carriage"},
            "joints": {"1-2": {"type": "prismatic", "limits": [0, 300]}},
        },
        {"F_1_2_1": T, "F_1_2_2": T, "F_2_tip": tip},
    )
    result = export(mech, "all", tmp_path)
    assert any("link carriage has no dynamics" in w for w in result.warnings)
    mass = ET.parse(result.main["urdf"]).getroot().find("link[@name='carriage']/inertial/mass")
    assert float(mass.get("value")) == TINY_MASS
    assert all(c.passed for c in verify(mech, FORMATS, n=20))


def test_export_into_a_folder_with_spaces_and_ampersands(tmp_path):
    target = tmp_path / "my robots & co" / "out dir"
    mech = cad2sim.load(EXAMPLES / "scara")
    result = export(mech, "all", target)
    assert (target / "meshes" / "arm1.stl").is_file()
    assert all(c.passed for c in verify(mech, FORMATS, n=10))
    assert result.main["urdf"].parent == target


# --- mass properties ---------------------------------------------------------------------------


def test_box_and_cylinder_mass_properties_are_analytic():
    box = trimesh.creation.box(extents=[0.4, 0.2, 0.1])
    box.apply_translation([1.0, 2.0, 3.0])
    mass, com, inertia = mass_from_mesh(box, 2700.0)
    expected_mass = 0.4 * 0.2 * 0.1 * 2700
    assert mass == pytest.approx(expected_mass)
    np.testing.assert_allclose(com, [1, 2, 3], atol=1e-12)
    expected = expected_mass / 12 * np.diag([0.2**2 + 0.1**2, 0.4**2 + 0.1**2, 0.4**2 + 0.2**2])
    np.testing.assert_allclose(inertia, expected, rtol=1e-9, atol=1e-12)
    r, h = 0.05, 0.3
    cylinder = trimesh.creation.cylinder(radius=r, height=h, sections=512)
    mass, com, inertia = mass_from_mesh(cylinder, 1000.0)
    m = np.pi * r**2 * h * 1000
    assert mass == pytest.approx(m, rel=1e-4)  # a 512-gon, not a circle
    np.testing.assert_allclose(
        np.diag(inertia), [m * (3 * r**2 + h**2) / 12] * 2 + [m * r**2 / 2], rtol=1e-3
    )


def test_parts_combine_by_the_parallel_axis_theorem():
    a = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    b = trimesh.creation.box(extents=[0.1, 0.1, 0.1])
    b.apply_translation([0.5, 0, 0])
    _, com, inertia = mass_from_mesh(trimesh.util.concatenate([a, b]), 1000.0)
    m = 1.0  # each cube
    np.testing.assert_allclose(com, [0.25, 0, 0], atol=1e-12)
    own = m * (0.1**2 + 0.1**2) / 12
    np.testing.assert_allclose(
        np.diag(inertia),
        [2 * own, 2 * own + 2 * m * 0.25**2, 2 * own + 2 * m * 0.25**2],
        rtol=1e-9,
    )
    _, _, same = combine([m, m], [np.zeros(3), np.array([0.5, 0, 0])], [np.eye(3) * own] * 2)
    np.testing.assert_allclose(same, inertia, rtol=1e-9)


def test_open_mesh_with_a_density_fails_at_check_time(example_copy):
    model = example_copy("planar_2r")
    mesh = trimesh.load(model.folder / "meshes" / "upper.stl")
    mesh.update_faces(np.arange(len(mesh.faces)) > 3)  # punch a hole
    mesh.export(model.folder / "meshes" / "upper.stl")
    text = model.text("dynamics.yaml")
    start = text.index("upper:")
    end = text.index("fore:")
    model.write("dynamics.yaml", text[:start] + "upper: {density: 2700}\n" + text[end:])
    with pytest.raises(cad2sim.ModelError) as error:
        cad2sim.load(model.folder)
    (problem,) = error.value.problems
    assert str(problem).startswith("dynamics.yaml: link upper: density: upper.stl: 1 of its 1")
    assert "not closed" in str(problem)


def test_density_gives_the_mass_of_the_mesh(example_copy, tmp_path):
    model = example_copy("planar_2r")
    text = model.text("dynamics.yaml")
    start = text.index("upper:")
    end = text.index("fore:")
    model.write("dynamics.yaml", text[:start] + "upper: {density: 2700}\n" + text[end:])
    result = export(cad2sim.load(model.folder), "urdf", tmp_path)
    mass = ET.parse(result.main["urdf"]).getroot().find("link[@name='upper']/inertial/mass")
    original = cad2sim.load(EXAMPLES / "planar_2r").model.inertials[2].mass  # from CAD, 2.7 g/cm^3
    assert float(mass.get("value")) == pytest.approx(original, rel=1e-5)
    shutil.rmtree(tmp_path)


def test_density_without_a_mesh_fails_at_check_time(example_copy):
    model = example_copy("planar_2r")
    (model.folder / "meshes" / "upper.stl").unlink()
    text = model.text("dynamics.yaml")
    start, end = text.index("upper:"), text.index("fore:")
    model.write("dynamics.yaml", text[:start] + "upper: {density: 2700}\n" + text[end:])
    with pytest.raises(cad2sim.ModelError, match="link upper: a density needs a mesh"):
        cad2sim.load(model.folder)
