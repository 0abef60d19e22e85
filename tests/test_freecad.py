"""Reading FreeCAD Assembly4 files without FreeCAD: the shared samples (CC0, made by others)."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from typer.testing import CliRunner

import cad2sim
from cad2sim.cli import app
from cad2sim.imports import import_freecad
from cad2sim.io.freecad.document import read_document
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import ocp_available
from conftest import DATA, EXAMPLES

# Assembly4 examples (CC0, tests/data/freecad-assembly4/README.md); example 2 is the V4 engine
# example's CAD folder
SAMPLES = DATA / "freecad-assembly4"
V4 = EXAMPLES / "v4_engine" / "cad"
ASSEMBLIES = [
    "Asm4_Example1/asm_tuto1.FCStd",
    V4 / "asm_V4.FCStd",
    V4 / "Bielle" / "asm_Bielle.fcstd",
    "Asm4_Tutorial2/asm_tuto2.FCStd",
]


@pytest.mark.parametrize("path", [*ASSEMBLIES, "Asm4_Example3/asm_Hypnotic.fcstd"])
def test_attachments_recomputed_match_what_freecad_stored(path):
    """Also through the constr_<link> objects of Assembly4 before 0.7 (the Hypnotic toy, the
    V4's crankshaft), whose placement expressions FreeCAD solved."""
    assembly = FcAssembly(SAMPLES / path)
    attached = [link for link in assembly.links if link.attached_to and link.attached_by]
    assert attached
    if "Hypnotic" in str(path):
        assert len(attached) == 3
    for link in attached:
        np.testing.assert_allclose(assembly.recomputed(link), assembly.stored(link), atol=1e-9)


@pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")
def test_a_joint_driven_through_its_lcs_is_read_with_its_axis(tmp_path):
    """The V4's crankshaft hangs on LCS_crankshaft, whose AttachmentOffset angle is
    Variables.Angle_Crankshaft: the draft reads a revolute about the crank axis of the shipped
    model (examples/v4_engine, checked against the slider-crank formula)."""
    import_freecad(V4 / "asm_V4.FCStd", tmp_path / "v4")
    text = (tmp_path / "v4" / "mechanism.yaml").read_text()
    assert "1-2: {type: revolute}   # read: LCS_crankshaft.AttachmentOffset.Rotation.Angle" in text
    drafted = cad2sim.load(tmp_path / "v4").model.frame["F_1_2_1"].pose
    shipped = cad2sim.load(EXAMPLES / "v4_engine").model.frame["F_1_2_1"].pose
    assert abs(drafted[:3, 2] @ shipped[:3, 2]) == pytest.approx(1.0, abs=1e-12)
    off_axis = np.cross(drafted[:3, 3] - shipped[:3, 3], shipped[:3, 2])
    np.testing.assert_allclose(off_axis, 0.0, atol=1e-12)


def test_lcs_world_poses_of_the_first_example():
    frames = FcAssembly(SAMPLES / ASSEMBLIES[0]).frames()
    # axis.FCStd's LCS_1 sits 100 mm along the axis; the axis is placed at the assembly origin
    np.testing.assert_allclose(frames["axis#LCS_1"][:3, 3], [100, 0, 0], atol=1e-9)
    # bearing_1 is attached by its LCS_1 onto axis#LCS_0 (with a half-turn offset): same origin
    np.testing.assert_allclose(
        frames["bearing_1#LCS_1"][:3, 3], frames["axis#LCS_0"][:3, 3], atol=1e-9
    )


@pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) not installed")
def test_import_writes_a_model_that_loads_with_plausible_meshes(tmp_path):
    result = CliRunner().invoke(
        app, ["import-freecad", str(SAMPLES / ASSEMBLIES[0]), "-o", str(tmp_path / "tuto1")]
    )
    assert result.exit_code == 0, result.output
    mech = cad2sim.load(tmp_path / "tuto1")
    assert [link.name for link in mech.model.links] == [
        "asm_tuto1",
        "axis",
        "bearing_1",
        "bearing_3",
        "bearing_2",
    ]
    assert mech.model.tree == ((1, 2), (2, 3), (2, 4), (3, 5))
    bearing = trimesh.load(tmp_path / "tuto1" / "meshes" / "bearing_1.stl")
    extents = sorted(bearing.extents)
    np.testing.assert_allclose(extents, [9, 37, 37], atol=0.2)  # a 20x37x9 bearing, mm
    # two rings and 14 balls: less than the full annulus between the bore and the outer
    # diameter, more than half of it (the balls' tessellation is open at their poles, so this is
    # the divergence-theorem volume of closed rings and nearly closed balls)
    annulus = np.pi * (18.5**2 - 10**2) * 9
    assert 0.5 * annulus < abs(bearing.volume) < annulus
    # the mesh sits where its LCS says: centred on the axis's LCS_0 (the bearing's attachment)
    centre = bearing.bounds.mean(axis=0)
    np.testing.assert_allclose(centre[1:], [0, 0], atol=0.5)
    frames = FcAssembly(SAMPLES / ASSEMBLIES[0]).frames()
    assert np.linalg.norm(centre - frames["bearing_1#LCS_1"][:3, 3]) < 9


def test_every_sample_imports_and_checks(tmp_path):
    for path in [*ASSEMBLIES, "Asm4_Example3/asm_Hypnotic.fcstd"]:
        folder = tmp_path / Path(path).stem
        result = CliRunner().invoke(app, ["import-freecad", str(SAMPLES / path), "-o", str(folder)])
        assert result.exit_code == 0, result.output
        assert CliRunner().invoke(app, ["check", str(folder)]).exit_code == 0, path


def test_broken_inputs_name_the_file_and_object(tmp_path):
    not_zip = tmp_path / "plain.FCStd"
    not_zip.write_text("hello")
    with pytest.raises(cad2sim.ModelError, match=r"plain\.FCStd: is not a zip archive"):
        read_document(not_zip)
    empty = tmp_path / "empty.FCStd"
    with zipfile.ZipFile(empty, "w") as archive:
        archive.writestr("other.txt", "x")
    with pytest.raises(cad2sim.ModelError, match=r"empty\.FCStd: holds no Document\.xml"):
        read_document(empty)
    lonely = tmp_path / "asm.FCStd"
    lonely.write_bytes((SAMPLES / ASSEMBLIES[0]).read_bytes())  # its parts are not beside it
    warnings = FcAssembly(lonely).warnings  # every missing file at once, and going on
    assert warnings == [
        f"asm.FCStd: object {users}: links to '{file}', which is missing (not beside "
        f"asm.FCStd): going on without its shapes and coordinate systems"
        for users, file in (
            ("axis", "axis.FCStd"),
            ("bearing_1, bearing_2, bearing_3", "bearing.FCStd"),
        )
    ]
    with pytest.raises(cad2sim.ModelError, match=r"links to 'bearing\.FCStd', which is missing"):
        FcAssembly(lonely).resolve("bearing_1#LCS_2")  # a coordinate system in that file
    assembly = FcAssembly(SAMPLES / ASSEMBLIES[0])
    with pytest.raises(cad2sim.ModelError, match=r"axis.FCStd: object LCS_9: no such LCS"):
        assembly.resolve("axis#LCS_9")


@pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")
def test_missing_and_miscased_files_leave_a_draft_without_their_shapes(tmp_path):
    """The first example without axis.FCStd and with bearing.FCStd saved as Bearing.fcstd:
    the attachments whose LCS are known (the axis's own, where its attachment puts it) stay
    joints, the one attached to an LCS inside the missing file is fixed and said, and the
    bearings keep their meshes."""
    folder = tmp_path / "cad"
    folder.mkdir()
    shutil.copy(SAMPLES / ASSEMBLIES[0], folder)
    shutil.copy(SAMPLES / "Asm4_Example1" / "bearing.FCStd", folder / "Bearing.fcstd")
    notes = import_freecad(folder / "asm_tuto1.FCStd", tmp_path / "model").notes
    assert any("links to 'axis.FCStd', which is missing" in n for n in notes)
    assert any("found as Bearing.fcstd (the case differs)" in n for n in notes)
    assert any(n.startswith("bearing_3: its attachment axis#LCS_1 cannot be read") for n in notes)
    spec = yaml.safe_load((tmp_path / "model" / "mechanism.yaml").read_text())
    assert spec["joints"] == {
        "1-2": {"type": "fixed"},  # on the assembly's own LCS
        "2-3": {"type": "fixed"},  # no geometry to show a pin without axis.FCStd: no evidence
        "2-4": {"type": "fixed"},
        "3-5": {"type": "revolute"},
    }
    mech = cad2sim.load(tmp_path / "model")
    reference = FcAssembly(SAMPLES / ASSEMBLIES[0])
    # bearing_1's frames came through the missing axis file's attachment LCS: exactly FreeCAD's
    np.testing.assert_allclose(
        mech.model.frame["F_2_3_3"].pose[:3, 3] * 1e3,
        reference.resolve("bearing_1#LCS_1")[:3, 3],
        atol=1e-9,
    )
    meshes = sorted(p.name for p in (tmp_path / "model" / "meshes").iterdir())
    assert meshes == ["bearing_1.stl", "bearing_2.stl", "bearing_3.stl"]


def test_a_linked_file_whose_name_differs_in_case_is_found_and_said(tmp_path):
    folder = tmp_path / "asm"
    shutil.copytree(SAMPLES / "Asm4_Example1", folder)
    (folder / "bearing.FCStd").rename(folder / "BEARING.fcstd")
    assembly = FcAssembly(folder / "asm_tuto1.FCStd")
    assert assembly.warnings == [
        "asm_tuto1.FCStd links to bearing.FCStd, found as BEARING.fcstd (the case differs)"
    ]
    reference = FcAssembly(SAMPLES / "Asm4_Example1" / "asm_tuto1.FCStd").frames()
    for name, T in assembly.frames().items():
        np.testing.assert_allclose(T, reference[name], atol=1e-12)


def _with_document(source: Path, target: Path, edit) -> Path:
    """A copy of an .FCStd whose Document.xml went through ``edit`` (text -> text)."""
    with zipfile.ZipFile(source) as original, zipfile.ZipFile(target, "w") as copy:
        for item in original.infolist():
            data = original.read(item.filename)
            if item.filename == "Document.xml":
                data = edit(data.decode()).encode()
            copy.writestr(item, data)
    return target


def test_a_label_from_cad_cannot_inject_yaml_into_the_draft(tmp_path):
    import shutil

    folder = tmp_path / "cad"
    shutil.copytree(SAMPLES / "Asm4_Example1", folder)
    injected = (
        "axis&#10;substructures: [{name: evil, joints: [1-2], solver: &quot;evil:Evil&quot;}]"
    )
    _with_document(
        SAMPLES / ASSEMBLIES[0],
        folder / "asm_evil.FCStd",
        lambda text: text.replace('<String value="axis"/>', f'<String value="{injected}"/>', 1),
    )
    result = CliRunner().invoke(
        app, ["import-freecad", str(folder / "asm_evil.FCStd"), "-o", str(tmp_path / "draft")]
    )
    assert result.exit_code == 0, result.output
    spec = (tmp_path / "draft" / "mechanism.yaml").read_text()
    assert "\nsubstructures" not in spec and "\\n" in spec  # the newline shown, not obeyed
    assert cad2sim.load(tmp_path / "draft").model.substructures == ()


NO_LINKS = ('type="App::Link"', 'type="App::FeaturePython"')
NO_PARTS = [
    (f'type="{t}"', 'type="Sketcher::SketchObject"')
    for t in ("Part::Feature", "PartDesign::Body", "App::Part")
]


def test_parts_no_workbench_ties_are_drafted_fixed_and_said_so(tmp_path):
    loose = _with_document(
        SAMPLES / "Asm4_Tutorial2" / "asm_tuto2.FCStd",
        tmp_path / "loose.FCStd",
        lambda text: text.replace(*NO_LINKS),
    )
    result = CliRunner().invoke(app, ["import-freecad", str(loose), "-o", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert "its 4 parts are placed by their own placements" in result.output
    mech = cad2sim.load(tmp_path / "out")
    assert mech.dof == 0 and len(mech.model.links) == 5
    assert {j.type for j in mech.model.joints} == {"fixed"}


def test_a_document_without_parts_is_refused_with_what_it_holds(tmp_path):
    def no_parts(text: str) -> str:
        for old, new in [NO_LINKS, *NO_PARTS]:
            text = text.replace(old, new)
        return text

    empty = _with_document(
        SAMPLES / "Asm4_Tutorial2" / "asm_tuto2.FCStd", tmp_path / "sketches.FCStd", no_parts
    )
    result = CliRunner().invoke(app, ["import-freecad", str(empty), "-o", str(tmp_path / "out")])
    assert result.exit_code == 2, result.output
    assert "sketches.FCStd: holds" in result.output
    assert "and no parts: nothing to draft" in result.output
    assert not (tmp_path / "out").exists()


def _turned(source: Path, target: Path, objects: dict[str, tuple[str, np.ndarray]]) -> Path:
    """A copy of an .FCStd whose named objects' placements (property -> right-multiplied by a
    rotation) are changed, as FreeCAD would store them."""
    import xml.etree.ElementTree as ET

    from scipy.spatial.transform import Rotation

    from cad2sim.io.freecad.document import read_placement

    def edit(text: str) -> str:
        root = ET.fromstring(text)
        for node in root.find("ObjectData"):
            if node.get("name") not in objects:
                continue
            prop, R = objects[node.get("name")]
            for p in node.iter("Property"):
                if p.get("name") == prop:
                    T = read_placement(p, "", "")
                    x, y, z, w = Rotation.from_matrix(T[:3, :3] @ R).as_quat()
                    p.find("PropertyPlacement").attrib.update(
                        {
                            "Q0": repr(float(x)),
                            "Q1": repr(float(y)),
                            "Q2": repr(float(z)),
                            "Q3": repr(float(w)),
                        }
                    )
        return ET.tostring(root, encoding="unicode")

    return _with_document(source, target, edit)


@pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")
def test_the_pin_axis_is_proposed_from_the_geometry_when_it_is_not_the_lcs_z(tmp_path):
    """The first example with the bearings' LCS_1 turned 90 deg about x (and the attachment
    offsets with it, so FreeCAD's placements still hold): the bearings' bores and the axis'
    shaft are now about LCS_1's y axis, and the draft says so and puts z there."""
    quarter = np.array([[1.0, 0, 0], [0, 0, -1], [0, 1, 0]])  # 90 deg about x
    folder = tmp_path / "cad"
    shutil.copytree(SAMPLES / "Asm4_Example1", folder)
    _turned(
        SAMPLES / "Asm4_Example1" / "bearing.FCStd",
        folder / "bearing.FCStd",
        {"LCS_1": ("Placement", quarter)},
    )
    bearings = {f"bearing_{k}": ("AttachmentOffset", quarter) for k in (1, 2, 3)}
    _turned(SAMPLES / ASSEMBLIES[0], folder / "asm_tuto1.FCStd", bearings)
    import_freecad(folder / "asm_tuto1.FCStd", tmp_path / "turned")
    text = (tmp_path / "turned" / "mechanism.yaml").read_text()
    assert text.count("# PROPOSED revolute about the LCS y axis: the pins and holes") == 3
    import_freecad(SAMPLES / ASSEMBLIES[0], tmp_path / "plain")
    turned = cad2sim.load(tmp_path / "turned").model.frame
    plain = cad2sim.load(tmp_path / "plain").model.frame
    for name in ("F_2_3_3", "F_2_4_2", "F_3_5_5"):
        # the same pin axis as the sample's own LCS z, which the designer put on the pin
        assert abs(turned[name].pose[:3, 2] @ plain[name].pose[:3, 2]) == pytest.approx(1, abs=1e-9)
        np.testing.assert_allclose(turned[name].pose[:3, 3], plain[name].pose[:3, 3], atol=1e-12)


@pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")
def test_pins_on_a_master_sketch_are_proposed_about_its_normal_at_its_vertices(tmp_path):
    """Tutorial 2 hangs the disk and the arm on LCS attached to Sketch_master's vertices: the
    draft's joint axes pass through those vertices (read from the sketch's own shape)."""
    from cad2sim.io.freecad.elements import element_frame

    assembly = FcAssembly(SAMPLES / "Asm4_Tutorial2" / "asm_tuto2.FCStd")
    import_freecad(assembly.path, tmp_path / "model")
    text = (tmp_path / "model" / "mechanism.yaml").read_text()
    assert "1-3: {type: revolute}   # PROPOSED revolute about the sketch's normal: Parent" in text
    frame = cad2sim.load(tmp_path / "model").model.frame
    for joint, vertex in (("1-3", "Vertex1"), ("1-4", "Vertex3")):
        at, _ = element_frame(assembly, f"Parent Assembly#Sketch_master#{vertex}")
        pose = frame[f"F_{joint.replace('-', '_')}_1"].pose
        np.testing.assert_allclose(pose[:3, 2], at[:3, 2], atol=1e-12)
        off_axis = np.cross(at[:3, 3] - pose[:3, 3] * 1e3, pose[:3, 2])  # the vertex is on it
        np.testing.assert_allclose(off_axis, 0.0, atol=1e-9)


def test_check_on_a_draft_points_at_each_guess_until_the_section_is_gone(tmp_path):
    folder = tmp_path / "draft"
    import_freecad(SAMPLES / "Asm4_Tutorial2" / "asm_tuto2.FCStd", folder)
    result = CliRunner().invoke(app, ["check", str(folder)])
    assert result.exit_code == 0, result.output
    assert "draft: 3 guesses to decide" in result.output
    assert "joints.1-2: GUESSED fixed" in result.output  # the base, on the assembly's LCS_0
    for key in ("1-3", "1-4"):  # the disk and the arm hang on the master sketch's vertices
        assert f"joints.{key}: PROPOSED revolute about the sketch's normal" in result.output
    spec = folder / "mechanism.yaml"
    text = spec.read_text()
    spec.write_text(text[: text.index("\ndraft:") + 1])
    result = CliRunner().invoke(app, ["check", str(folder)])
    assert result.exit_code == 0 and "draft" not in result.output


def _loose_body(attached_to: str | None):
    """Tutorial 2 with the base's Body moved out of its part into the assembly's Model (and
    the base's link deleted): a solid placed in the assembly itself, attached to
    ``attached_to`` when given."""
    import xml.etree.ElementTree as ET

    def edit(text: str) -> str:
        root = ET.fromstring(text)
        objects = {node.get("name"): node for node in root.find("ObjectData")}
        for owner, change in (("Model", "add"), ("base", "remove")):
            group = next(p for p in objects[owner].iter("Property") if p.get("name") == "Group")
            links = group.find("LinkList")
            if change == "add":
                ET.SubElement(links, "Link", value="Body")
            else:
                links.remove(next(k for k in links if k.get("value") == "Body"))
        model = next(p for p in objects["Model"].iter("Property") if p.get("name") == "Group")
        links = model.find("LinkList")
        links.remove(next(k for k in links if k.get("value") == "base001"))
        if attached_to:
            props = objects["Body"].find("Properties")
            prop = ET.SubElement(props, "Property", name="AttachmentSupport", type="x")
            sub = ET.SubElement(prop, "LinkSubList", count="1")
            ET.SubElement(sub, "Link", obj=attached_to, sub="LCS_1001")
        return ET.tostring(root, encoding="unicode")

    return edit


@pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")
def test_solids_placed_in_the_assembly_belong_to_link_1_or_the_link_they_are_attached_to(
    tmp_path,
):
    source = SAMPLES / "Asm4_Tutorial2" / "asm_tuto2.FCStd"
    import_freecad(source, tmp_path / "plain")
    base = trimesh.load(tmp_path / "plain" / "meshes" / "base001.stl").bounds
    loose = _with_document(source, tmp_path / "loose.FCStd", _loose_body(None))
    import_freecad(loose, tmp_path / "loose")
    np.testing.assert_allclose(
        trimesh.load(tmp_path / "loose" / "meshes" / "loose.stl").bounds, base, atol=1e-9
    )
    attached = _with_document(source, tmp_path / "attached.FCStd", _loose_body("disk001"))
    import_freecad(attached, tmp_path / "attached")
    assert not (tmp_path / "attached" / "meshes" / "attached.stl").exists()
    disk = trimesh.load(tmp_path / "attached" / "meshes" / "disk001.stl").bounds
    assert (disk[0] <= base[0] + 1e-9).all() and (disk[1] >= base[1] - 1e-9).all()
