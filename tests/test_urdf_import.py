"""import-urdf on robots nobody here wrote (example-robot-data, BSD): every link's pose agrees with
pinocchio on the original URDF, and again after the round trip through cad2sim's URDF export.

The default run samples the collection (arms, a quadruped, a humanoid, a hand, mimic joints);
``CAD2SIM_URDF=all`` imports every robot, as ``benchmarks/urdf_import.py`` does for the README.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("pinocchio")

import cad2sim
from cad2sim.cli import app
from cad2sim.ground.errors import ModelError
from cad2sim.imports import import_urdf
from cad2sim.io.robots.urdf import read_urdf
from conftest import DATA
from robot_collection import NO_MECHANISM, collection, configurations, round_trip

SAMPLE = {
    "ur5_robot.urdf",
    "panda.urdf",
    "solo12.urdf",
    "talos_reduced.urdf",
    "allegro_right_hand.urdf",
    "double_pendulum_continuous.urdf",
    "quadrotor_base.urdf",
}
ROBOTS = [p for p in collection() if os.environ.get("CAD2SIM_URDF") == "all" or p.name in SAMPLE]


@pytest.mark.parametrize("urdf", ROBOTS, ids=[p.name for p in ROBOTS])
def test_every_link_agrees_with_pinocchio_before_and_after_the_round_trip(urdf, tmp_path):
    folder = tmp_path / "model"
    if urdf.name in NO_MECHANISM:
        with pytest.raises(ModelError, match=NO_MECHANISM[urdf.name]):
            import_urdf(urdf, folder, meshes=False)
        return
    import_urdf(urdf, folder, meshes=False)
    direct, through_export = round_trip(urdf, folder)
    assert direct < 1e-10 and through_export < 1e-10


def test_the_sample_is_in_the_collection():
    assert {p.name for p in collection()} >= SAMPLE


def test_mimic_joints_become_couplings_and_inertials_move_to_the_model_axes(tmp_path):
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        """<robot name="r">
  <link name="base"/>
  <link name="a"><inertial><origin xyz="0.1 0 0" rpy="0 0 1.5707963267948966"/>
    <mass value="2"/><inertia ixx="1" iyy="2" izz="3" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <link name="b"/>
  <link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="0 0 0.5" rpy="1.5707963267948966 0 0"/><axis xyz="0 0 -1"/>
    <limit lower="-1" upper="2" effort="3" velocity="4"/></joint>
  <joint name="j2" type="prismatic"><parent link="a"/><child link="b"/>
    <axis xyz="1 1 0"/><limit lower="0" upper="0.2" effort="3" velocity="4"/>
    <mimic joint="j1" multiplier="0.5" offset="0.01"/></joint>
  <joint name="t" type="fixed"><parent link="b"/><child link="tool"/>
    <origin xyz="0 0 0.1"/></joint>
  <transmission name="tr"/>
</robot>"""
    )
    result = CliRunner().invoke(app, ["import-urdf", str(urdf), "-o", str(tmp_path / "m")])
    assert result.exit_code == 0, result.output
    mech = cad2sim.load(tmp_path / "m", kernel="numpy")
    assert mech.coordinates == ["q_1_2"] and "F_3_tool" in mech.frames
    (coupling,) = mech.model.couplings
    assert (coupling.follower, coupling.leader, coupling.ratio, coupling.offset) == (
        "q_2_3",
        "q_1_2",
        0.5,
        0.01,
    )
    # the axis -z about the joint frame turned by roll 90°: world +y, so q turns about -y
    q = 0.3
    T = mech.fk([q], frames=["F_1_2_2"])["F_1_2_2"]
    np.testing.assert_allclose(T[:3, 2], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(mech.limits, [[-1, 2]])
    inertial = mech.model.inertials[2]
    assert inertial.mass == 2
    np.testing.assert_allclose(inertial.com, [0.1, 0, 0.5], atol=1e-12)
    # the inertia frame: yaw 90° in the link frame, whose axes are the world's turned by roll 90°
    R = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], dtype=float)
    np.testing.assert_allclose(inertial.inertia, R @ np.diag([1, 2, 3]) @ R.T, atol=1e-12)
    assert "transmission" in (tmp_path / "m" / "mechanism.yaml").read_text()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('<!DOCTYPE r [<!ENTITY a "aaaa">]><robot name="r"><link name="&a;"/></robot>', "entities"),
        ("<robot name='r'><link name='a'/><link name='b'/></robot>", "one root link"),
        ("<robot name='r'><link name='a'/><joint name='j' type='weird'/></robot>", "weird"),
        (
            "<robot name='r'><link name='a'/><link name='b'/><joint name='j' type='floating'>"
            "<parent link='a'/><child link='b'/></joint></robot>",
            "floating joint",
        ),
        ("<robot name='r'><link", "malformed XML"),
        ("<robot name='r'><link name='a'/></robot>", "no joint"),
    ],
)
def test_bad_urdfs_are_refused_with_the_place_and_nothing_is_written(tmp_path, text, message):
    urdf = tmp_path / "bad.urdf"
    urdf.write_text(text)
    result = CliRunner().invoke(app, ["import-urdf", str(urdf), "-o", str(tmp_path / "m")])
    assert result.exit_code == 2 and message in result.output, result.output
    assert not (tmp_path / "m").exists()


def test_xacro_is_named_with_the_command_that_expands_it(tmp_path):
    source = tmp_path / "robot.urdf.xacro"
    source.write_text("<robot/>")
    with pytest.raises(ModelError, match=r"xacro robot.urdf.xacro > robot.urdf"):
        read_urdf(source)


def test_a_mesh_outside_the_urdf_folder_is_refused_by_name_and_nothing_written(tmp_path):
    secret = tmp_path / "secret.stl"
    secret.write_text("solid x\nendsolid x\n")
    robot = tmp_path / "robot"
    robot.mkdir()
    urdf = robot / "r.urdf"
    urdf.write_text(
        "<robot name='r'><link name='base'/><link name='a'><visual><geometry>"
        "<mesh filename='../secret.stl'/></geometry></visual></link><joint name='j' "
        "type='fixed'><parent link='base'/><child link='a'/></joint></robot>"
    )
    with pytest.raises(ModelError, match=r"link a mesh \.\./secret\.stl: outside"):
        import_urdf(urdf, tmp_path / "m")
    assert not (tmp_path / "m").exists()


def test_the_python_api_imports_in_memory_or_into_a_folder(tmp_path):
    urdf = next(p for p in collection() if p.name == "panda.urdf")
    in_memory = cad2sim.import_urdf(urdf).mechanism
    written = cad2sim.import_urdf(urdf, tmp_path / "panda", meshes=False).mechanism
    assert in_memory.coordinates == written.coordinates and written.model.inertials
    assert in_memory.model.inertials.keys() == written.model.inertials.keys()  # kept in memory
    q = configurations(written, 5, np.random.default_rng(1))
    for name, T in written.fk(q).items():
        np.testing.assert_allclose(in_memory.fk(q)[name], T, rtol=0, atol=1e-12)


def test_a_device_and_a_fifo_as_meshes_are_refused_at_once_and_deep_nesting_is_read(tmp_path):
    robot = tmp_path / "robot"
    robot.mkdir()
    (robot / "zero.stl").symlink_to("/dev/zero")
    os.mkfifo(robot / "pipe.stl")
    deep = "<extra>" * 10_000 + "</extra>" * 10_000
    urdf = robot / "r.urdf"
    meshes = "".join(
        f"<visual><geometry><mesh filename='{name}'/></geometry></visual>"
        for name in ("zero.stl", "pipe.stl")
    )
    urdf.write_text(
        f"<robot name='r'>{deep}<link name='base'/><link name='a'>{meshes}</link>"
        "<joint name='j' type='fixed'><parent link='base'/><child link='a'/></joint></robot>"
    )
    result = CliRunner().invoke(app, ["import-urdf", str(urdf), "-o", str(tmp_path / "m")])
    assert result.exit_code == 2, result.output
    assert "zero.stl: outside" in result.output and "pipe.stl: is a FIFO" in result.output
    assert not (tmp_path / "m").exists()
    box = "<visual><geometry><box size='0.1 0.1 0.1'/></geometry></visual>"
    urdf.write_text(urdf.read_text().replace(meshes, box))  # the nesting alone: read, listed
    import_urdf(urdf, tmp_path / "m")
    assert "extra" in (tmp_path / "m" / "mechanism.yaml").read_text()


def test_a_mesh_in_no_named_package_is_beside_the_file_and_never_outside(tmp_path):
    """``package:///arm.stl`` (no package name, as onshape-to-robot writes it) is the URDF's
    own folder; ``package:///etc/hostname`` does not reach the root."""
    import trimesh

    robot = tmp_path / "robot"
    robot.mkdir()
    trimesh.creation.box(extents=(0.1, 0.1, 0.1)).export(robot / "arm.stl")
    urdf = robot / "r.urdf"
    for reference, found in (("package:///arm.stl", True), ("package:///etc/hostname", False)):
        urdf.write_text(
            "<robot name='r'><link name='base'/><link name='a'><visual><geometry>"
            f"<mesh filename='{reference}'/></geometry></visual></link><joint name='j' "
            "type='fixed'><parent link='base'/><child link='a'/></joint></robot>"
        )
        result = cad2sim.import_urdf(urdf, tmp_path / "m", force=True)
        assert bool(result.mechanism.model.meshes) == found, result.notes


def test_an_onshape_export_imports_with_its_meshes_without_edits(tmp_path):
    """Gepetto's 5-bar linkage (onshape-to-robot, BSD-3, tests/data): its package:///x.stl
    meshes are found beside the URDF and every link with a visual gets its mesh."""
    urdf = DATA / "example-parallel-robots" / "5bar_linkage" / "robot.urdf"
    result = cad2sim.import_urdf(urdf, tmp_path / "m")
    assert not [n for n in result.notes if "not imported" in n], result.notes
    with_visuals = {link for link, shapes in result.draft.meshes.items() if shapes}
    assert with_visuals and set((tmp_path / "m" / "meshes").iterdir()) == {
        tmp_path / "m" / "meshes" / f"{link}.stl" for link in with_visuals
    }
