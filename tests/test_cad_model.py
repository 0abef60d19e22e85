"""A model whose frames and shapes come from its FreeCAD assembly (examples/v4_engine)."""

from __future__ import annotations

import numpy as np
import pytest

import cad2sim
from cad2sim.io.freecad.shapes import ocp_available
from conftest import EXAMPLES

pytestmark = pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")


def test_v4_engine_pistons_follow_the_slider_crank_formula():
    mech = cad2sim.load(EXAMPLES / "v4_engine")
    assert mech.coordinates == ["q_1_2"]
    crank = np.linspace(-2 * np.pi, 2 * np.pi, 721)
    full = mech.solve(crank[:, None])
    r, rod = 40.0, 150.0  # mm: crank throw and rod length, measured off the CAD's LCS
    model = mech.model
    centre = model.frame["F_1_2_1"].pose[:3, 3]
    for piston, bore in ((7, "F_1_7_1"), (8, "F_1_8_1"), (9, "F_1_9_1"), (10, "F_1_10_1")):
        axis = model.frame[bore].pose[:3, 2]
        pin = model.frame[f"F_{piston - 4}_{piston}_{piston}"].pose[:3, 3]
        along = (pin - centre) @ axis / 1e-3  # mm from the crank axis along the bore at zero
        crank_pin = model.frame[f"F_2_{piston - 4}_2"].pose[:3, 3]
        phase = np.arctan2(
            np.cross(axis, (crank_pin - centre) / 1e-3)[1], (crank_pin - centre) @ axis / 1e-3
        )
        angle = phase - crank  # crank angle from the bore axis (the crank turns about +y)
        expected = r * np.cos(angle) + np.sqrt(rod**2 - (r * np.sin(angle)) ** 2) - along
        slide = full[:, mech.variables.index(f"q_1_{piston}")] / 1e-3
        np.testing.assert_allclose(slide, expected, atol=1e-6)


def test_frames_come_from_the_cad_and_the_csv(tmp_path):
    mech = cad2sim.load(EXAMPLES / "v4_engine")
    frame = mech.model.frame
    np.testing.assert_allclose(frame["F_2_3_3"].pose[:3, 3], [0.028284, 0.05, -0.028284], atol=1e-6)
    np.testing.assert_allclose(frame["F_1_2_1"].pose[:3, 2], [0, 1, 0], atol=1e-9)
    assert len(mech.model.meshes) == 9  # the crankshaft part is a skeleton without solids
    assert any(path.name == "asm_V4.FCStd" for path in mech.model.sources)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ('"Bielle_1#LCS_0"', '"Bielle_1#LCS_9"', "frames.F_3_7_3: 'Bielle_1#LCS_9': no such LCS"),
        (
            "rod1: [Bielle_1]",
            "rod1: [Bielle_9]",
            "cad.parts.rod1: no parts Bielle_9 in asm_V4.FCStd",
        ),
        ("file: cad/asm_V4.FCStd", "file: cad/missing.FCStd", "missing.FCStd: not found"),
    ],
)
def test_broken_cad_references(old, new, message, example_copy):
    model = example_copy("v4_engine")
    model.replace("mechanism.yaml", old, new)
    with pytest.raises(cad2sim.ModelError) as caught:
        cad2sim.load(model.folder)
    assert any(message in str(p) for p in caught.value.problems), caught.value.problems


def test_a_frame_given_twice_is_an_error(example_copy):
    model = example_copy("v4_engine")
    model.write("frames.csv", model.text("frames.csv") + "F_7_pin,0,0,0,1,0,0,0\n")
    with pytest.raises(cad2sim.ModelError, match=r"frames\.F_7_pin: is also in frames\.csv"):
        cad2sim.load(model.folder)


def test_mass_from_the_solids_agrees_with_their_tessellation():
    import trimesh

    mech = cad2sim.load(EXAMPLES / "v4_engine")
    piston = mech.model.inertials[7]  # exact, from the B-rep and 2700 kg/m^3
    mesh = trimesh.load(mech.model.meshes[7])
    assert mesh.is_watertight
    assert piston.mass == pytest.approx(abs(mesh.volume) * 1e-9 * 2700, rel=5e-3)
    np.testing.assert_allclose(piston.com, mesh.center_mass * 1e-3, atol=2e-4)
    assert 0.3 < piston.mass < 1.5  # an aluminium piston of about 90 mm bore


def test_a_frame_mapping_can_name_the_joint_axis_of_its_cad_frame(example_copy):
    """``{cad: ..., z: -x}``: the joint's z is the CAD frame's -x (a pin drawn about x)."""
    from cad2sim.io.cad.source import read_cad
    from cad2sim.io.spec.parse import parse_spec
    from cad2sim.io.spec.yaml_file import read_yaml

    model = example_copy("v4_engine")
    reference = cad2sim.load(model.folder).model.frame["F_2_3_2"].pose
    model.replace(
        "mechanism.yaml",
        'F_2_3_2: "Bielle_1#LCS_CrankShaft"',
        'F_2_3_2: {cad: "Bielle_1#LCS_CrankShaft", z: -x}',
    )
    with pytest.raises(cad2sim.ModelError, match="z axes of F_2_3_2 and F_2_3_3 differ by 90"):
        cad2sim.load(model.folder)
    raw, _ = read_yaml(model.folder / "mechanism.yaml", "mechanism.yaml")
    spec, problems = parse_spec(raw, "mechanism.yaml")
    assert not problems
    shapes, problems = read_cad(model.folder, spec, "mechanism.yaml")
    pose = next(row.pose for row in shapes.rows if row.name == "F_2_3_2")
    np.testing.assert_allclose(pose[:3, 2], -reference[:3, 0], atol=1e-12)
    np.testing.assert_allclose(pose[:3, 0], reference[:3, 2], atol=1e-12)  # a right-handed turn
    np.testing.assert_allclose(pose[:3, 3], reference[:3, 3], atol=1e-15)
    # the same turn as a direction in the CAD frame's axes, and as roll-pitch-yaw (deg)
    for turn in ("z: [-2, 0, 0]}", "rpy: [0, -90, 0]}"):
        model.replace("mechanism.yaml", "z: -x}", turn)
        raw, _ = read_yaml(model.folder / "mechanism.yaml", "mechanism.yaml")
        shapes, _ = read_cad(model.folder, parse_spec(raw, "mechanism.yaml")[0], "x")
        turned = next(row.pose for row in shapes.rows if row.name == "F_2_3_2")
        np.testing.assert_allclose(turned, pose, atol=1e-12)
        model.replace("mechanism.yaml", turn, "z: -x}")
    model.replace("mechanism.yaml", "z: -x}", "z: w}")
    with pytest.raises(cad2sim.ModelError, match="z must be one of z, -z, x, -x, y, -y"):
        cad2sim.load(model.folder)
    model.replace("mechanism.yaml", "z: w}", "z: y, rpy: [0, 0, 1]}")
    with pytest.raises(cad2sim.ModelError, match=r"give z .* or rpy .*, not both"):
        cad2sim.load(model.folder)


def test_a_missing_linked_file_costs_only_its_shapes(example_copy):
    """The V4 engine without Cylindre.FCStd: the model still loads and moves (no frame comes
    from that file); the block, made of the four cylinders, has no mesh, and says why."""
    model = example_copy("v4_engine")
    (model.folder / "cad" / "Cylindre.FCStd").unlink()
    model.replace("dynamics.yaml", "block: {density: 7200}", "")
    with pytest.warns(cad2sim.Cad2SimWarning, match="links to 'Cylindre.FCStd', which is missing"):
        mech = cad2sim.load(model.folder)
    block = 1  # mechanism.yaml: links: {1: block, ...}
    assert block not in mech.model.meshes
    assert mech.model.no_mesh[block].count("which is missing") == 1
    reference = cad2sim.load(EXAMPLES / "v4_engine")
    q = np.array([[0.7]])
    np.testing.assert_allclose(mech.solve(q), reference.solve(q), atol=1e-12)
