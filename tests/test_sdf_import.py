"""import-sdf: the SDFormat export of every tree example read back by Drake into a model folder,
every body where Drake's kinematics puts it at random configurations."""

from __future__ import annotations

import numpy as np
import pytest
from typer.testing import CliRunner

pytest.importorskip("pydrake")

import cad2sim
from cad2sim.cli import app
from cad2sim.export import export
from cad2sim.ground.errors import ModelError
from cad2sim.imports import import_sdf
from cad2sim.imports.robot import plan_robot
from cad2sim.io.robots.sdf import parsed, sdf_record
from conftest import EXAMPLES

TREES = ["planar_2r", "scara", "arm_6r", "arm_7dof", "screw_jack", "gear_rack", "camera_rig"]


@pytest.mark.parametrize("example", TREES)
def test_every_body_agrees_with_drake(example, tmp_path):
    from pydrake.multibody.tree import BodyIndex

    original = cad2sim.load(EXAMPLES / example, kernel="numpy")
    sdf = export(original, "sdf", tmp_path / "x").main["sdf"]
    import_sdf(sdf, tmp_path / "m")
    mech = cad2sim.load(tmp_path / "m", kernel="numpy")
    draft = plan_robot(sdf_record(sdf))
    plant, context = parsed(sdf)
    lower = np.where(np.isfinite(mech.limits[:, 0]), mech.limits[:, 0], -np.pi)
    upper = np.where(np.isfinite(mech.limits[:, 1]), mech.limits[:, 1], np.pi)
    Q = np.random.default_rng(0).uniform(lower, upper, size=(30, mech.dof))
    full = mech.solve(Q)
    poses = mech.fk(Q)
    column = {
        f"{j.key[0]}-{j.key[1]}": mech.variables.index(v.name)
        for j in mech.model.joints
        for v in j.variables
    }
    by_name = {}
    for b in range(1, plant.num_bodies()):
        body = plant.get_body(BodyIndex(b))
        by_name[body.name()] = body
    for n, row in enumerate(full):
        q = plant.GetPositions(context).copy()
        for name, key in draft.joint_keys.items():
            joint = plant.GetJointByName(name)
            q[joint.position_start()] = row[column[key]]
        plant.SetPositions(context, q)
        for body_name, frame in draft.link_frames.items():
            if frame == "F_world":
                continue
            expected = plant.EvalBodyPoseInWorld(context, by_name[body_name]).GetAsMatrix4()
            np.testing.assert_allclose(poses[frame][n], expected, rtol=0, atol=1e-9)
    # SDFormat holds no couplings and splits a screw into two joints: more coordinates, each
    # one of Drake's
    assert mech.dof == len(draft.joint_keys) >= original.dof


def test_the_command_and_a_file_drake_cannot_read(tmp_path):
    bad = tmp_path / "bad.sdf"
    bad.write_text(
        "<sdf version='1.9'><model name='m'><link name='a'><pose>x</pose></link></model></sdf>"
    )
    result = CliRunner().invoke(app, ["import-sdf", str(bad), "-o", str(tmp_path / "m")])
    assert result.exit_code == 2 and "Drake cannot read it" in result.output, result.output
    assert not (tmp_path / "m").exists()
    bad.write_text("<sdf version='1.9'><model name='m'><link name='a'>")  # cut short
    result = CliRunner().invoke(app, ["import-sdf", str(bad), "-o", str(tmp_path / "m")])
    assert result.exit_code == 2 and "bad.sdf: malformed XML" in result.output, result.output


def test_every_file_the_sdf_names_passes_the_gate_before_drake_opens_it(tmp_path):
    """Includes and meshes: outside the folder, a FIFO, an include cycle, the network — each
    refused by element before Drake sees the file; an included model folder is read."""
    import os

    (tmp_path / "pipe.stl").parent.mkdir(exist_ok=True)
    os.mkfifo(tmp_path / "pipe.stl")
    (tmp_path / "arm").mkdir()
    (tmp_path / "arm" / "model.config").write_text("<model><sdf>arm.sdf</sdf></model>")
    (tmp_path / "arm" / "arm.sdf").write_text(
        "<sdf version='1.9'><model name='arm'><link name='a'><inertial><mass>1</mass>"
        "</inertial></link></model></sdf>"
    )
    top = tmp_path / "world.sdf"
    top.write_text(
        "<sdf version='1.9'><model name='w'><include><uri>arm</uri></include>"
        "<include><uri>world.sdf</uri></include>"
        "<link name='b'><visual name='v'><geometry><mesh><uri>pipe.stl</uri></mesh></geometry>"
        "</visual><collision name='c'><geometry><mesh><uri>../secret.stl</uri></mesh>"
        "</geometry></collision><visual name='w'><geometry><mesh>"
        "<uri>https://example.com/x.stl</uri></mesh></geometry></visual></link></model></sdf>"
    )
    (tmp_path.parent / "secret.stl").write_text("solid s\nendsolid s\n")
    with pytest.raises(ModelError) as raised:
        sdf_record(top)
    said = "\n".join(map(str, raised.value.problems))
    for expected in ("an include cycle", "is a FIFO", "leaves the model's folder", "the network"):
        assert expected in said, said
    assert "arm" not in said  # the included model folder passed
