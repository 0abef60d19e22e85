"""What every exporter must get right whatever the model: names a format reserves or that clash,
rotations at the roll-pitch-yaw singularity, warnings said once, and verify's one row per format."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

import cad2sim
from cad2sim.cli import app
from cad2sim.export import FORMATS, export
from cad2sim.export.names import export_names
from cad2sim.verify import verify
from cad2sim.verify.engines import ENGINES
from conftest import EXAMPLES

ENGINE_FORMATS = ["urdf", "mjcf", "sdf", "openrave"]


def pose(position, rotation=None) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = position
    if rotation is not None:
        T[:3, :3] = rotation
    return T


def awkward_names():
    """Link names that are reserved (world, __model__), equal to generated joint and frame
    names, or equal up to case; a joint named like a function of OpenRAVE's equations."""
    turn = Rotation.from_euler("xyz", [0.3, -0.4, 0.5]).as_matrix()
    frames = {
        "F_1_2_1": pose([0, 0, 100]),
        "F_1_2_2": pose([0, 0, 100]),
        "F_2_3_2": pose([200, 0, 100], turn),
        "F_2_3_3": pose([200, 0, 100], turn),
        "F_3_4_3": pose([300, 50, 100]),
        "F_3_4_4": pose([300, 50, 100]),
        "F_4_5_4": pose([300, 50, 0]),
        "F_4_5_5": pose([300, 50, 0]),
        "F_3_tcp": pose([350, 50, 100], turn),
    }
    spec = {
        "name": "awkward",
        "units": {"length": "mm", "angle": "deg"},
        "links": {1: "world", 2: "J_2_3", 3: "F_3_tcp", 4: "__model__", 5: "World_"},
        "joints": {
            "1-2": {"type": "revolute", "name": "sin", "limits": [-90, 90]},
            "2-3": {"type": "spherical"},
            "3-4": {"type": "prismatic", "limits": [-50, 50]},
            "4-5": {"type": "revolute", "name": "world_"},
        },
    }
    return cad2sim.build(spec, frames)


def test_reserved_and_clashing_names_are_mapped_once_for_every_format():
    names = export_names(awkward_names().model)
    assert names.renamed == {
        "sin": "sin_joint",  # inside OpenRAVE's function names (sin, asin, sinh)
        "world": "world_link",  # MuJoCo's and SDFormat's world body
        "J_2_3": "J_2_3_link",  # the generated name of joint 2-3
        "F_3_tcp": "F_3_tcp_link",  # a frame of interest's name
        "__model__": "__model___link",  # SDFormat reserves __*__
        "World_": "World__link",  # equals joint world_ up to case (OpenRAVE ignores case)
    }
    exported = [*names.link.values(), *names.joint.values()]
    assert len({n.lower() for n in exported}) == len(exported)
    assert "world" not in {n.lower() for n in exported}


@pytest.mark.parametrize("fmt", ENGINE_FORMATS)
def test_awkward_names_load_and_agree_in_each_engine(fmt):
    engine = ENGINES[FORMATS[fmt].engine]
    if not engine.available():
        pytest.skip(engine.install)
    (check,) = verify(awkward_names(), [fmt], n=30, seed=1)
    assert check.passed, check


def test_the_name_map_is_in_the_result_and_said_once(tmp_path):
    result = export(awkward_names(), "all", tmp_path)
    assert result.renamed["world"] == "world_link"
    assert sum("renamed" in w for w in result.warnings) == 1
    root = ET.parse(result.main["mjcf"]).getroot()
    assert root.find(".//body[@name='world_link']") is not None


def near_pitch_singularity(pitch_deg: float):
    """A revolute joint and a tool frame whose rotations sit at ``pitch_deg`` (about y)."""
    R = Rotation.from_euler("ZYX", [37.0, pitch_deg, -21.0], degrees=True).as_matrix()
    R_tool = Rotation.from_euler("ZYX", [-80.0, -pitch_deg, 12.0], degrees=True).as_matrix()
    frames = {
        "F_1_2_1": pose([10, 20, 30], R),
        "F_1_2_2": pose([10, 20, 30], R),
        "F_2_3_2": pose([110, 20, 30], R_tool),
        "F_2_3_3": pose([110, 20, 30], R_tool),
        "F_3_tool": pose([150, 20, 30], R_tool),
    }
    spec = {
        "name": "pitch",
        "units": {"length": "mm", "angle": "deg"},
        "links": {1: "base", 2: "arm", 3: "hand"},
        "joints": {
            "1-2": {"type": "revolute", "limits": [-170, 170]},
            "2-3": {"type": "revolute", "limits": [-170, 170]},
        },
    }
    return cad2sim.build(spec, frames)


# through the singularity, -89.9999956 deg as found in a real assembly
PITCHES = [-90.0, -89.9999956, -89.99999999, -89.9, 89.9999956, 90.0, 45.0]


@pytest.mark.parametrize("pitch", PITCHES)
def test_rotations_at_the_rpy_singularity_are_exact_in_every_engine(pitch):
    mech = near_pitch_singularity(pitch)
    for check in verify(mech, ENGINE_FORMATS, n=20, tolerance=2e-11, seed=2):
        assert check.status in ("pass", "skipped"), check


def test_rpy_round_trips_through_the_singularity():
    from cad2sim.ground.transforms import rpy

    rng = np.random.default_rng(4)
    offsets = np.concatenate([[0.0], np.logspace(-16, -1, 60)])
    for pitch in np.concatenate([np.pi / 2 - offsets, -np.pi / 2 + offsets]):
        for roll, yaw in rng.uniform(-np.pi, np.pi, (4, 2)):
            R = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix()
            r, p, y = rpy(R)
            back = Rotation.from_euler("ZYX", [y, p, r]).as_matrix()
            np.testing.assert_allclose(back, R, rtol=0, atol=2e-15)


def test_placeholder_masses_are_warned_once_per_export_not_per_format(tmp_path):
    result = export(near_pitch_singularity(0.0), "all", tmp_path)
    placeholders = [w for w in result.warnings if "placeholder mass" in w]
    assert len(placeholders) == 3  # one per link, not one per link and format
    assert not any(w.startswith(("urdf:", "mjcf:")) for w in placeholders)


def test_each_mesh_is_written_once_for_all_formats(tmp_path):
    result = export(cad2sim.load(EXAMPLES / "scara"), "urdf,mjcf", tmp_path)
    meshes = [p for p in result.files if p.suffix == ".stl"]
    assert len(meshes) == len(set(meshes)) == 5
    assert set(result.main) == {"urdf", "mjcf"}


def test_verify_gives_every_format_a_row_and_exits_0_when_only_limits_of_formats(monkeypatch):
    class Missing:
        name = "mujoco"
        install = "MuJoCo is not installed: pip install mujoco"

        @staticmethod
        def available():
            return False

    monkeypatch.setitem(ENGINES, "mujoco", Missing())
    result = CliRunner().invoke(
        app,
        [
            "verify",
            str(EXAMPLES / "platform_3rrr"),
            "--to",
            "urdf,mjcf",
            "--to",
            "openrave",
            "--n",
            "5",
        ],
    )
    assert result.exit_code == 0, result.output
    rows = {line.split()[0]: line for line in result.output.splitlines() if line.strip()}
    assert "pass" in rows["urdf"]
    assert "skipped" in rows["mjcf"] and "pip install mujoco" in result.output
    assert "not expressible" in rows["openrave"] and "3 inputs" in result.output


def test_verify_reports_an_engine_error_as_a_row_and_runs_the_others(monkeypatch):
    class Broken:
        name = "mujoco"
        install = ""

        @staticmethod
        def available():
            return True

        @staticmethod
        def poses(path, structure, full, variables):
            raise ValueError("XML Error: repeated name 'world' in body\nElement 'body', line 7")

    monkeypatch.setitem(ENGINES, "mujoco", Broken())
    result = CliRunner().invoke(
        app, ["verify", str(EXAMPLES / "scara"), "--to", "mjcf,urdf", "--n", "5"]
    )
    assert result.exit_code == 1
    assert "repeated name 'world' in body" in result.output and "scara.xml" in result.output
    assert "internal error" not in result.output
    assert any(
        line.split()[:1] == ["urdf"] and "pass" in line for line in result.output.splitlines()
    )


def test_all_formats_into_one_folder_transform_each_mesh_once(tmp_path, monkeypatch):
    from cad2sim.export import assets

    calls: list[int] = []
    original = assets.mesh_in_body

    def counted(model, link, T):
        calls.append(link)
        return original(model, link, T)

    monkeypatch.setattr(assets, "mesh_in_body", counted)
    mech = cad2sim.load(EXAMPLES / "palletizer")
    export(mech, "all", tmp_path / "out")
    assert sorted(calls) == sorted(mech.model.meshes)  # once per link, not once per format
    calls.clear()
    checks = verify(mech, "all", n=5)
    assert all(c.passed for c in checks if c.status != "skipped")
    assert sorted(calls) == sorted(mech.model.meshes)  # verify shares one plan too


def test_a_milligram_link_keeps_its_inertia_in_every_format(tmp_path):
    """Round-off dust is judged against the quantity's own scale: a 1 mg link's 1e-13 kg m²
    (which check accepts) is written, and MuJoCo loads it as given."""
    mujoco = pytest.importorskip("mujoco")
    urdf = tmp_path / "tiny.urdf"
    urdf.write_text(
        "<robot name='tiny'><link name='base'/><link name='pin'><inertial><mass value='1e-6'/>"
        "<inertia ixx='1e-13' iyy='2e-13' izz='3e-13' ixy='1e-14' ixz='0' iyz='0'/></inertial>"
        "</link><joint name='j' type='revolute'><parent link='base'/><child link='pin'/>"
        "<axis xyz='0 0 1'/><limit lower='-1' upper='1' effort='1' velocity='1'/></joint></robot>"
    )
    mech = cad2sim.import_urdf(urdf).mechanism
    written = export(mech, ["urdf", "mjcf", "sdf", "openrave"], tmp_path / "out").main
    for fmt in ("urdf", "sdf", "openrave"):
        assert "1e-14" in written[fmt].read_text(), fmt
    model = mujoco.MjModel.from_xml_path(str(written["mjcf"]))
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "pin")
    principal = np.sort(model.body_inertia[body])
    expected = np.sort(np.linalg.eigvalsh([[1e-13, 1e-14, 0], [1e-14, 2e-13, 0], [0, 0, 3e-13]]))
    np.testing.assert_allclose(principal, expected, rtol=1e-6)
