"""STEP: an assembly written here with OpenCASCADE, read back exactly."""

from __future__ import annotations

import re

import numpy as np
import pytest

import cad2sim
from cad2sim.io.freecad.shapes import ocp_available
from cad2sim.verify import verify

pytestmark = pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")

PLATE = (100.0, 60.0, 10.0)  # mm, at the origin
BLOCK = (20.0, 30.0, 40.0)  # mm, turned 30 deg about z and moved to (50, 10, 10)
MOUNT = ((10.0, 20.0, 50.0), (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))  # a named coordinate system


def write_fixture(path):
    """A two-part assembly, named, with the component placements above; then a named
    AXIS2_PLACEMENT_3D added to its data section (CAD tools write those for datum frames)."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Ax1, gp_Dir, gp_Pnt, gp_Trsf, gp_Vec
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    document = TDocStd_Document(TCollection_ExtendedString("fixture"))
    tool = XCAFDoc_DocumentTool.ShapeTool_s(document.Main())
    assembly = tool.NewShape()
    TDataStd_Name.Set_s(assembly, TCollection_ExtendedString("fixture"))
    for name, size, offset, angle in (
        ("plate", PLATE, (0, 0, 0), 0.0),
        ("block", BLOCK, (50, 10, 10), 30.0),
    ):
        part = tool.AddShape(BRepPrimAPI_MakeBox(*size).Shape(), False)
        TDataStd_Name.Set_s(part, TCollection_ExtendedString(name))
        turn, move = gp_Trsf(), gp_Trsf()
        turn.SetRotation(gp_Ax1(gp_Pnt(0, 0, 0), gp_Dir(0, 0, 1)), np.radians(angle))
        move.SetTranslation(gp_Vec(*offset))
        component = tool.AddComponent(assembly, part, TopLoc_Location(move.Multiplied(turn)))
        TDataStd_Name.Set_s(component, TCollection_ExtendedString(name))
    tool.UpdateAssemblies()
    writer = STEPCAFControl_Writer()
    writer.SetNameMode(True)
    writer.Transfer(document, STEPControl_AsIs)
    writer.Write(str(path))
    text = path.read_text()
    last = max(int(n) for n in re.findall(r"^#(\d+)\s*=", text, re.M))
    (p, z, x) = MOUNT
    extra = (
        f"#{last + 1}=CARTESIAN_POINT('',({p[0]:.1f},{p[1]:.1f},{p[2]:.1f}));\n"
        f"#{last + 2}=DIRECTION('',({z[0]:.1f},{z[1]:.1f},{z[2]:.1f}));\n"
        f"#{last + 3}=DIRECTION('',({x[0]:.1f},{x[1]:.1f},{x[2]:.1f}));\n"
        f"#{last + 4}=AXIS2_PLACEMENT_3D('mount',#{last + 1},#{last + 2},#{last + 3});\n"
    )
    head, tail = text.rsplit("ENDSEC;", 1)  # the data section is the last one
    path.write_text(head + extra + "ENDSEC;" + tail)


@pytest.fixture
def fixture_step(tmp_path):
    path = tmp_path / "fixture.step"
    write_fixture(path)
    return path


def test_parts_names_and_placements_read_back_exactly(fixture_step):
    from cad2sim.io.cad.step import named_placements, read_step

    parts = {p.name: p for p in read_step(fixture_step)}
    assert set(parts) == {"plate", "block"}
    np.testing.assert_allclose(parts["plate"].pose, np.eye(4), atol=1e-12)
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    expected = np.array([[c, -s, 0, 50], [s, c, 0, 10], [0, 0, 1, 10], [0, 0, 0, 1]])
    np.testing.assert_allclose(parts["block"].pose, expected, atol=1e-12)
    mount = named_placements(fixture_step)["mount"]
    np.testing.assert_allclose(mount[:3, 3], MOUNT[0])
    np.testing.assert_allclose(mount[:3, 2], MOUNT[1])
    np.testing.assert_allclose(mount[:3, 0], MOUNT[2])


def test_mass_properties_of_the_boxes_are_analytic(fixture_step):
    from cad2sim.io.cad.occ import mass_properties
    from cad2sim.io.cad.step import read_step

    parts = {p.name: p for p in read_step(fixture_step)}
    a, b, h = PLATE
    mass, com, inertia = mass_properties(parts["plate"].shape, 2700.0)
    m = a * b * h * 2.7e-6
    assert mass == pytest.approx(m, rel=1e-12)
    np.testing.assert_allclose(com, [a / 2, b / 2, h / 2], atol=1e-9)
    np.testing.assert_allclose(
        inertia,
        np.diag([b * b + h * h, a * a + h * h, a * a + b * b]) * m / 12,
        rtol=1e-9,
        atol=1e-9,
    )
    # the turned block: its principal moments, and its axes turned by 30 deg
    _, _, inertia = mass_properties(parts["block"].shape, 1000.0)
    w, d, t = BLOCK
    m = w * d * t * 1e-6
    local = np.diag([d * d + t * t, w * w + t * t, w * w + d * d]) * m / 12
    c, s = np.cos(np.radians(30)), np.sin(np.radians(30))
    R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    np.testing.assert_allclose(inertia, R @ local @ R.T, rtol=1e-9, atol=1e-9)


def test_a_step_model_loads_with_frames_meshes_and_exact_mass(fixture_step):
    folder = fixture_step.parent
    (folder / "mechanism.yaml").write_text("""
name: fixture
units: {length: mm, angle: deg, mass: kg}
links: {1: plate, 2: block}
joints:
  1-2: {type: prismatic, limits: [-20, 20]}
cad:
  file: fixture.step
  parts: {plate: [plate], block: [block]}
frames:
  F_2_mount: "fixture.step#mount"
""")
    (folder / "frames.csv").write_text(
        "frame,x,y,z,qw,qx,qy,qz\n"
        "F_1_2_1,50,10,10,0.5,0.5,0.5,0.5\n"
        "F_1_2_2,50,10,10,0.5,0.5,0.5,0.5\n"
    )
    (folder / "dynamics.yaml").write_text("plate: {density: 2700}\nblock: {density: 1000}\n")
    mech = cad2sim.load(folder)
    assert mech.model.inertials[1].mass == pytest.approx(0.1 * 0.06 * 0.01 * 2700, rel=1e-12)
    np.testing.assert_allclose(mech.model.frame["F_2_mount"].pose[:3, 3], [0.01, 0.02, 0.05])
    assert len(mech.model.meshes) == 2
    assert all(check.passed for check in verify(mech, ["urdf", "mjcf"], n=10))
    with pytest.raises(cad2sim.ModelError, match="has no named coordinate system 'tool'"):
        (folder / "mechanism.yaml").write_text(
            (folder / "mechanism.yaml").read_text().replace("#mount", "#tool")
        )
        cad2sim.load(folder)


def test_broken_named_placements_are_located_problems(tmp_path):
    from cad2sim.io.cad.step import named_placements

    path = tmp_path / "bad.step"
    path.write_text(
        "ISO-10303-21;\nDATA;\n#1=CARTESIAN_POINT('',(0.,0.,0.));\n#2=DIRECTION('',(0.,0.,0.));\n"
        "#3=DIRECTION('',(1.,0.,0.));\n#4=AXIS2_PLACEMENT_3D('zero',#1,#2,#3);\n"
        "#5=AXIS2_PLACEMENT_3D('missing',#1,#99,#3);\n#6=CARTESIAN_POINT('',(1.,2.));\n"
        "#7=AXIS2_PLACEMENT_3D('flat',#6,#3,#2);\nENDSEC;\nEND-ISO-10303-21;\n"
    )
    with pytest.raises(cad2sim.ModelError) as error:
        named_placements(path)
    messages = [str(p) for p in error.value.problems]
    assert messages == [
        "bad.step: #4 (zero): its axis is zero or its ref_direction is zero or along it",
        "bad.step: #5 (missing): its axis '#99' is no entity of the file",
        "bad.step: #7 (flat): its location '#6' is not three finite numbers: \"'',(1.,2.)\"",
    ]


def write_boxes(path, components, unit="MM", extra_entities=()):
    """A STEP assembly of boxes: components = [(instance name, size mm, offset mm)], written
    in ``unit`` (OpenCASCADE's write.step.unit), plus extra entity lines in the file's unit."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Trsf, gp_Vec
    from OCP.Interface import Interface_Static
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    document = TDocStd_Document(TCollection_ExtendedString("boxes"))
    tool = XCAFDoc_DocumentTool.ShapeTool_s(document.Main())
    assembly = tool.NewShape()
    TDataStd_Name.Set_s(assembly, TCollection_ExtendedString("boxes"))
    shapes = {}
    for name, size, offset in components:
        if size not in shapes:
            shapes[size] = tool.AddShape(BRepPrimAPI_MakeBox(*size).Shape(), False)
        move = gp_Trsf()
        move.SetTranslation(gp_Vec(*offset))
        component = tool.AddComponent(assembly, shapes[size], TopLoc_Location(move))
        TDataStd_Name.Set_s(component, TCollection_ExtendedString(name))
    tool.UpdateAssemblies()
    Interface_Static.SetCVal_s("write.step.unit", unit)
    try:
        writer = STEPCAFControl_Writer()
        writer.SetNameMode(True)
        writer.Transfer(document, STEPControl_AsIs)
        writer.Write(str(path))
    finally:
        Interface_Static.SetCVal_s("write.step.unit", "MM")
    text = path.read_text()
    last = max(int(n) for n in re.findall(r"^#(\d+)\s*=", text, re.M))
    assert last < 900000  # the extra entities' numbers are free
    head, tail = text.rsplit("ENDSEC;", 1)
    path.write_text(head + "".join(line + "\n" for line in extra_entities) + "ENDSEC;" + tail)


def placement_lines(first: int, name: str, point) -> list[str]:
    x, y, z = point
    return [
        f"#{first}=CARTESIAN_POINT('',({x!r},{y!r},{z!r}));",
        f"#{first + 1}=DIRECTION('',(0.,0.,1.));",
        f"#{first + 2}=DIRECTION('',(1.,0.,0.));",
        f"#{first + 3}=AXIS2_PLACEMENT_3D('{name}',#{first},#{first + 1},#{first + 2});",
    ]


def test_a_metre_file_gives_named_placements_and_shapes_in_mm(tmp_path):
    from cad2sim.io.cad.step import length_unit_mm, named_placements, read_step

    path = tmp_path / "metre.step"
    write_boxes(
        path,
        [("plate", (100.0, 60.0, 10.0), (5.0, 0.0, 0.0))],
        unit="M",
        extra_entities=placement_lines(900001, "mount", (0.01, 0.02, 0.05)),
    )
    assert length_unit_mm(path.read_text()) == 1000.0
    np.testing.assert_allclose(named_placements(path)["mount"][:3, 3], [10.0, 20.0, 50.0])
    (plate,) = read_step(path)
    np.testing.assert_allclose(plate.pose[:3, 3], [5.0, 0.0, 0.0], atol=1e-9)


def test_instances_with_one_name_all_count_and_placeholder_names_are_no_frames(tmp_path):
    from cad2sim.io.cad.occ import mass_properties
    from cad2sim.io.cad.source import open_cad

    path = tmp_path / "balls.step"
    cubes = [("Ball", (2.0, 2.0, 2.0), (10.0 * k, 0.0, 0.0)) for k in range(14)]
    extra = [
        line
        for k in range(3)
        for line in placement_lines(900001 + 4 * k, "NONE", (float(k), 0.0, 0.0))
    ]
    write_boxes(path, cubes, extra_entities=extra + placement_lines(900101, "tip", (1.0, 2.0, 3.0)))
    with pytest.warns(cad2sim.Cad2SimWarning, match="3 coordinate systems named NONE"):
        cad = open_cad(path)
        np.testing.assert_allclose(cad.frame("balls.step#tip")[0][:3, 3], [1.0, 2.0, 3.0])
    solids = cad.parts["Ball"].solids()
    assert len(solids) == 14
    (third,) = cad.parts["Ball[3]"].solids()  # one instance alone, numbered in file order
    assert mass_properties(third, 1e9)[1] == pytest.approx([21.0, 1.0, 1.0])
    mass = sum(mass_properties(s, 1e9)[0] for s in solids)  # 1 kg per mm^3
    assert mass == pytest.approx(14 * 8.0)


def test_import_step_drafts_a_model_that_checks(fixture_step, tmp_path):
    from typer.testing import CliRunner

    from cad2sim.cli import app

    result = CliRunner().invoke(app, ["import-step", str(fixture_step), "-o", str(tmp_path / "m")])
    assert result.exit_code == 0, result.output
    assert "2 components drafted as fixed links and 1 named" in result.output
    mech = cad2sim.load(tmp_path / "m")
    assert [link.name for link in mech.model.links] == ["fixture", "plate", "block"]
    assert sorted(mech.model.meshes) == [2, 3]
    np.testing.assert_allclose(mech.model.frame["F_1_mount"].pose[:3, 3], [0.01, 0.02, 0.05])
    # the block's frame pair sits at its saved placement: (50, 10, 10) mm, turned 30 deg
    block = mech.model.frame["F_1_3_3"].pose
    np.testing.assert_allclose(block[:3, 3], [0.05, 0.01, 0.01], atol=1e-12)
    assert np.degrees(np.arctan2(block[1, 0], block[0, 0])) == pytest.approx(30.0)


TWO_FILES = """\
name: two_files
units: {length: mm, angle: deg}
links: {1: base, 2: arm}
joints: {1-2: {type: revolute}}
tree: [1-2]
cad:
  files:
    - base.step
    - {file: arm.step, placement: {xyz: [20, 20, 100], rpy: [0, 0, 90]}}
  parts: {base: [base], arm: ["arm#link"]}
frames:
  F_1_2_1: "base#J1"
  F_1_2_2: "arm#J1"
  F_2_tip: "arm#tip"
"""


def test_a_robot_published_as_one_step_file_per_link(tmp_path):
    """Two files, each link in its own coordinates: the base in mm, the arm in metres, placed
    by the spec at the base's pin (20, 20, 100) mm and turned 90 deg about z; frames, shapes
    and mass come out where that placement puts them."""
    folder = tmp_path / "two_files"
    folder.mkdir()
    write_boxes(
        folder / "base.step",
        [("plinth", (40.0, 40.0, 100.0), (0.0, 0.0, 0.0))],
        extra_entities=placement_lines(900001, "J1", (20.0, 20.0, 100.0)),
    )
    write_boxes(  # the arm stands on its own origin: 20 x 20 x 200 mm, its pin at (10, 10, 0)
        folder / "arm.step",
        [("link", (20.0, 20.0, 200.0), (0.0, 0.0, 0.0))],
        unit="M",
        extra_entities=placement_lines(900001, "J1", (0.0, 0.0, 0.0))
        + placement_lines(900011, "tip", (0.01, 0.0, 0.2)),
    )
    (folder / "mechanism.yaml").write_text(TWO_FILES)
    (folder / "dynamics.yaml").write_text("arm: {density: 1000}\n")
    mech = cad2sim.load(folder)
    frame = mech.model.frame
    # the arm's origin (its pin J1) sits on the base's J1 at (20, 20, 100) mm
    np.testing.assert_allclose(frame["F_1_2_2"].pose[:3, 3], [0.02, 0.02, 0.1], atol=1e-12)
    np.testing.assert_allclose(frame["F_1_2_1"].pose[:3, 3], [0.02, 0.02, 0.1], atol=1e-12)
    # its tip (10, 0, 200) mm in its own axes, turned 90 deg about z: (20, 30, 300) mm
    np.testing.assert_allclose(frame["F_2_tip"].pose[:3, 3], [0.02, 0.03, 0.3], atol=1e-12)
    arm = mech.model.inertials[2]
    assert arm.mass == pytest.approx(20 * 20 * 200 * 1e-9 * 1000, rel=1e-9)
    # the box's centre (10, 10, 100) mm in its own axes -> (10, 30, 200) mm in the model
    np.testing.assert_allclose(arm.com, [0.01, 0.03, 0.2], atol=1e-9)
    # turning the arm 90 deg about z through the pin takes the tip from (20, 30) to (10, 20)
    tip = mech.fk([np.pi / 2], frames=["F_2_tip"])["F_2_tip"][:3, 3]
    np.testing.assert_allclose(tip, [0.01, 0.02, 0.3], atol=1e-12)
    assert sorted(mech.model.meshes) == [1, 2]
    assert sorted(p.name for p in mech.model.sources if p.suffix == ".step") == [
        "arm.step",
        "base.step",
    ]


def test_several_step_files_are_checked_all_at_once(tmp_path):
    folder = tmp_path / "bad"
    folder.mkdir()
    write_boxes(folder / "base.step", [("plinth", (1.0, 1.0, 1.0), (0.0, 0.0, 0.0))])
    spec = TWO_FILES.replace(
        "    - base.step\n", "    - base.step\n    - {file: base.step}\n    - ../up.step\n"
    ).replace('"arm#J1"', '"wrist#J1"')
    (folder / "mechanism.yaml").write_text(spec)
    with pytest.raises(cad2sim.ModelError) as error:
        cad2sim.load(folder)
    text = str(error.value)
    assert "cad.files[1]: name 'base' is used by another file: give each a name" in text
    assert "cad.files[2]: must be a path inside the model folder" in text


def test_import_step_drafts_several_files_in_one_coordinate_system(tmp_path):
    from typer.testing import CliRunner

    from cad2sim.cli import app

    write_boxes(tmp_path / "base.step", [("plinth", (40.0, 40.0, 100.0), (0.0, 0.0, 0.0))])
    write_boxes(
        tmp_path / "arm.step",
        [("link", (20.0, 20.0, 200.0), (10.0, 10.0, 100.0))],
        extra_entities=placement_lines(900001, "J1", (20.0, 20.0, 100.0)),
    )
    files = [str(tmp_path / "base.step"), str(tmp_path / "arm.step")]
    result = CliRunner().invoke(app, ["import-step", *files, "-o", str(tmp_path / "m")])
    assert result.exit_code == 0, result.output
    assert "the 2 files are taken in one coordinate system (GUESSED)" in result.output
    mech = cad2sim.load(tmp_path / "m")
    assert [link.name for link in mech.model.links] == ["base", "base_plinth", "arm_link"]
    np.testing.assert_allclose(mech.model.frame["F_1_arm_J1"].pose[:3, 3], [0.02, 0.02, 0.1])
    np.testing.assert_allclose(mech.model.frame["F_1_3_3"].pose[:3, 3], [0.01, 0.01, 0.1])
    assert [where for where, _ in mech.model.draft] == ["joints.1-2", "joints.1-3"]
    missing = CliRunner().invoke(app, ["import-step", files[0], "nope.step", "-o", "x"])
    assert missing.exit_code == 2 and "nope.step: not found" in missing.output


def write_document(document, tool, path) -> None:
    """An XCAF document written as STEP with its names, OpenCASCADE's messages silenced."""
    from OCP.STEPCAFControl import STEPCAFControl_Writer
    from OCP.STEPControl import STEPControl_AsIs

    from cad2sim.io.cad.occ import silenced

    tool.UpdateAssemblies()
    writer = STEPCAFControl_Writer()
    writer.SetNameMode(True)
    with silenced():
        writer.Transfer(document, STEPControl_AsIs)
        writer.Write(str(path))


def write_instances(path, n: int) -> None:
    """A STEP assembly of ``n`` instances of one box, 2 mm apart."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Trsf, gp_Vec
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    document = TDocStd_Document(TCollection_ExtendedString("boxes"))
    tool = XCAFDoc_DocumentTool.ShapeTool_s(document.Main())
    assembly = tool.NewShape()
    part = tool.AddShape(BRepPrimAPI_MakeBox(1, 1, 1).Shape(), False)
    TDataStd_Name.Set_s(part, TCollection_ExtendedString("box"))
    for k in range(n):
        move = gp_Trsf()
        move.SetTranslation(gp_Vec(2.0 * k, 0, 0))
        tool.AddComponent(assembly, part, TopLoc_Location(move))
    write_document(document, tool, path)


def test_a_huge_step_file_stops_at_once_on_sigterm_and_a_larger_one_is_refused(
    tmp_path, monkeypatch
):
    """OpenCASCADE reads a big file inside one C call, where Python's SIGTERM handler cannot
    run: the read must end when asked, not minutes later; past the bound the file is refused."""
    import signal
    import subprocess
    import sys
    import time

    from cad2sim.io.cad import step

    path = tmp_path / "boxes.step"
    write_instances(path, 19_000)
    command = [sys.executable, "-m", "cad2sim", "import-step", str(path), "-o", str(tmp_path / "d")]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    time.sleep(4)  # importing, then reading for about 20 s
    if process.poll() is not None:
        pytest.fail("the import of 19 000 instances finished within 4 s")
    process.send_signal(signal.SIGTERM)
    process.wait(timeout=30)  # without the default action restored: minutes more
    assert process.returncode in (143, -signal.SIGTERM)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["boxes.step"]
    text = path.read_text()
    count = text.count("NEXT_ASSEMBLY_USAGE_OCCURRENCE")
    assert count == 19_000
    monkeypatch.setattr(step, "MAX_INSTANCES", 1000)
    with pytest.raises(cad2sim.ModelError, match="has 19000 part instances, more than the 1000"):
        step.read_step(path)


def write_servo_arm(path) -> None:
    """A base part and two instances of a sub-assembly 'servo' (case + horn), the instances
    left unnamed as CAD exporters leave them (SolidWorks NAUO1, XCAF =>[0:1:1:2])."""
    from OCP.BRepPrimAPI import BRepPrimAPI_MakeBox
    from OCP.gp import gp_Trsf, gp_Vec
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDataStd import TDataStd_Name
    from OCP.TDocStd import TDocStd_Document
    from OCP.TopLoc import TopLoc_Location
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    def moved(x):
        move = gp_Trsf()
        move.SetTranslation(gp_Vec(x, 0, 0))
        return TopLoc_Location(move)

    def named(label, name):
        TDataStd_Name.Set_s(label, TCollection_ExtendedString(name))
        return label

    document = TDocStd_Document(TCollection_ExtendedString("arm"))
    tool = XCAFDoc_DocumentTool.ShapeTool_s(document.Main())
    arm = named(tool.NewShape(), "arm")
    servo = named(tool.NewShape(), "servo")
    case = named(tool.AddShape(BRepPrimAPI_MakeBox(10, 10, 10).Shape(), False), "case")
    horn = named(tool.AddShape(BRepPrimAPI_MakeBox(2, 2, 2).Shape(), False), "horn")
    tool.AddComponent(servo, case, moved(0))
    tool.AddComponent(servo, horn, moved(10))
    base = named(tool.AddShape(BRepPrimAPI_MakeBox(50, 50, 5).Shape(), False), "base")
    tool.AddComponent(arm, base, moved(0))
    tool.AddComponent(arm, servo, moved(0))
    tool.AddComponent(arm, servo, moved(30))
    write_document(document, tool, path)


def test_import_step_makes_a_link_of_each_top_level_component_named_by_its_product(tmp_path):
    """Each instance of a sub-assembly is one moving unit (its case and horn together), the
    two servos are two links, not one spanning the arm, and generated instance names give
    way to the product's."""
    import yaml

    from cad2sim.imports import import_step

    path = tmp_path / "arm.step"
    write_servo_arm(path)
    text = path.read_text()
    assert "NEXT_ASSEMBLY_USAGE_OCCURRENCE" in text and "servo" in text
    import_step(path, tmp_path / "draft")
    spec = yaml.safe_load((tmp_path / "draft" / "mechanism.yaml").read_text())
    assert list(spec["links"].values()) == ["arm", "base", "servo", "servo_1"]
    mech = cad2sim.load(tmp_path / "draft")
    import trimesh

    servo = trimesh.load(mech.model.meshes[3])
    assert servo.volume == pytest.approx(10**3 + 2**3, rel=1e-9)  # case and horn together
    second = trimesh.load(mech.model.meshes[4])
    np.testing.assert_allclose(second.bounds[0] - servo.bounds[0], [30, 0, 0], atol=1e-9)


def test_overlapping_part_selections_are_refused(fixture_step, tmp_path):
    """Choosing a part twice, or a part and all its instances, would count its mass twice."""
    model = tmp_path / "model"
    model.mkdir()
    (model / "fixture.step").write_bytes(fixture_step.read_bytes())
    (model / "frames.csv").write_text(
        "frame,x,y,z,qw,qx,qy,qz\nF_1_2_1,0,0,0,1,0,0,0\nF_1_2_2,0,0,0,1,0,0,0\n"
    )
    (model / "mechanism.yaml").write_text(
        "name: m\nlinks: {1: plate, 2: block}\njoints: {1-2: {type: fixed}}\n"
        "cad: {file: fixture.step, parts: {plate: [plate, plate], block: [block, plate]}}\n"
    )
    with pytest.raises(cad2sim.ModelError) as error:
        cad2sim.load(model)
    text = str(error.value)
    assert "'plate' is chosen twice (also for link plate)" in text
    assert "cad.parts.block: 'plate' is chosen twice" in text


@pytest.mark.parametrize(
    ("unit", "mm"),
    [(".NANO.", 1e-6), (".MICRO.", 1e-3), (".CENTI.", 10.0), ("$", 1000.0), (".KILO.", 1e6)],
)
def test_every_si_prefix_of_a_metre_is_converted_exactly(unit, mm):
    from cad2sim.io.cad.step import length_unit_mm

    text = f"#7=( LENGTH_UNIT() NAMED_UNIT(*) SI_UNIT({unit},.METRE.) );\n"
    assert length_unit_mm(text) == mm


def test_an_unknown_length_unit_is_refused_not_read_as_mm():
    from cad2sim.io.cad.step import length_unit_mm

    for body in ("SI_UNIT(.QUECTO.,.METRE.)", "CONVERSION_BASED_UNIT('FURLONG',#9)"):
        with pytest.raises(cad2sim.ModelError, match="cannot convert exactly"):
            length_unit_mm(f"#7=( LENGTH_UNIT() NAMED_UNIT(*) {body} );\n", "x.step")
