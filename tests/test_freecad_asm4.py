"""Assembly4 structure the shared samples do not show, in documents written by the tests:
sub-assemblies inside assemblies, and joints read from the expressions that drive them."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

import cad2sim
from cad2sim.imports import import_freecad
from fcstd import asm4_link, group, lcs, pl, write_fcstd

WRIST = {".AttachmentOffset.Rotation.Angle": "Variables.wrist"}
LIFT = {".AttachmentOffset.Base.x": "Variables.lift * 2"}


def arm(folder: Path, wrist: dict[str, str] | None = WRIST) -> Path:
    """A base on the assembly's origin, an upper arm 100 mm up that is a sub-assembly (a
    forearm and, 40 mm along it, a hand that ``wrist`` turns about the offset's y axis)."""
    folder.mkdir()
    part = {"Model": group("LCS_0", "LCS_tip"), "LCS_0": lcs(), "LCS_tip": lcs(z=40)}
    write_fcstd(folder / "part.FCStd", part)
    base = {"Model": group("LCS_0", "LCS_top"), "LCS_0": lcs(), "LCS_top": lcs(z=100)}
    write_fcstd(folder / "base.FCStd", base)
    upper = {
        "Model": group("LCS_0", "Forearm", "Hand"),
        "LCS_0": lcs(),
        "Forearm": asm4_link("part.FCStd", "Parent Assembly#LCS_0", "LCS_0", pl()),
        "Hand": asm4_link(
            "part.FCStd", "Forearm#LCS_tip", "LCS_0", pl(z=40), pl(axis=(0, 1, 0)), wrist
        ),
    }
    write_fcstd(folder / "upper.FCStd", upper)
    top = {
        "Model": group("LCS_0", "Base", "Upper"),
        "LCS_0": lcs(),
        "Base": asm4_link("base.FCStd", "Parent Assembly#LCS_0", "LCS_0", pl()),
        "Upper": asm4_link("upper.FCStd", "Base#LCS_top", "LCS_0", pl(z=100)),
    }
    write_fcstd(folder / "arm.FCStd", top)
    return folder / "arm.FCStd"


def test_a_moving_sub_assembly_is_its_parts_and_the_driven_joint_is_read(tmp_path):
    import_freecad(arm(tmp_path / "cad"), tmp_path / "model")
    text = (tmp_path / "model" / "mechanism.yaml").read_text()
    spec = yaml.safe_load(text)
    assert spec["links"] == {1: "arm", 2: "Base", 3: "Upper", 4: "Upper_Forearm", 5: "Upper_Hand"}
    assert spec["tree"] == ["1-2", "2-3", "3-4", "4-5"]
    assert "read: AttachmentOffset.Rotation.Angle = Variables.wrist" in text
    assert set(spec["draft"]) == {"joints.1-2", "joints.2-3", "joints.3-4"}  # not the read one
    mech = cad2sim.load(tmp_path / "model")
    frame = mech.model.frame
    # the hand turns about the offset's y axis (the world's y) through the forearm's tip
    np.testing.assert_allclose(frame["F_4_5_4"].pose[:3, 2], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(frame["F_4_5_4"].pose[:3, 3], [0, 0, 0.14], atol=1e-12)
    tip = "F_5_LCS_tip"
    np.testing.assert_allclose(frame[tip].pose[:3, 3], [0, 0, 0.18], atol=1e-12)
    q = np.zeros(mech.dof)
    q[mech.coordinates.index("q_4_5")] = np.pi / 2
    moved = mech.fk(q, frames=[tip])[tip][:3, 3]
    np.testing.assert_allclose(moved, [0.04, 0, 0.14], atol=1e-12)  # +90 deg about y: z -> x


def test_a_sub_assembly_nothing_drives_is_one_rigid_link(tmp_path):
    import_freecad(arm(tmp_path / "cad", wrist=None), tmp_path / "model")
    spec = yaml.safe_load((tmp_path / "model" / "mechanism.yaml").read_text())
    assert spec["links"] == {1: "arm", 2: "Base", 3: "Upper"}
    assert set(spec["draft"]) == {"joints.1-2", "joints.2-3"}
    # the base on the assembly's LCS is fixed, and so is the upper arm: nothing drives it and
    # no pin shows (a moving joint needs evidence), which the draft says
    assert cad2sim.load(tmp_path / "model").dof == 0
    text = (tmp_path / "model" / "mechanism.yaml").read_text()
    assert "if it turns, make it revolute about the LCS z axis" in text


def test_a_slide_is_read_from_a_driven_offset_base(tmp_path):
    import_freecad(arm(tmp_path / "cad", wrist=LIFT), tmp_path / "model")
    text = (tmp_path / "model" / "mechanism.yaml").read_text()
    assert yaml.safe_load(text)["joints"]["4-5"] == {"type": "prismatic"}
    assert "read: AttachmentOffset.Base.x = Variables.lift * 2" in text
    mech = cad2sim.load(tmp_path / "model")
    np.testing.assert_allclose(mech.model.frame["F_4_5_4"].pose[:3, 2], [1, 0, 0], atol=1e-12)


def test_sub_assemblies_that_place_each_other_in_a_circle_are_refused(tmp_path):
    import pytest

    path = arm(tmp_path / "cad")
    upper = {
        "Model": group("LCS_0", "Forearm", "Hand"),
        "LCS_0": lcs(),
        "Forearm": asm4_link("part.FCStd", "Parent Assembly#LCS_0", "LCS_0", pl()),
        "Hand": asm4_link("upper.FCStd", "Forearm#LCS_tip", "LCS_0", pl(z=40), expressions=WRIST),
    }
    write_fcstd(path.parent / "upper.FCStd", upper)  # the hand is the upper arm again
    with pytest.raises(cad2sim.ModelError, match="sub-assemblies place each other in a circle"):
        import_freecad(path, tmp_path / "model")
    assert not (tmp_path / "model").exists()


def test_a_live_model_reaches_into_sub_assemblies(tmp_path):
    """Frames and parts paths `<link>/<link inside>#...` name what a sub-assembly holds."""
    path = arm(tmp_path / "cad")
    (path.parent / "mechanism.yaml").write_text(
        "name: wrist\nunits: {length: mm, angle: deg}\nlinks: {1: forearm, 2: hand}\n"
        "joints: {1-2: {type: revolute}}\ntree: [1-2]\n"
        "cad: {file: arm.FCStd, parts: {forearm: [Upper/Forearm], hand: [Upper/Hand]}}\n"
        "frames:\n"
        "  F_1_2_1: {cad: 'Upper/Forearm#LCS_tip', z: y}\n"
        "  F_1_2_2: {cad: 'Upper/Hand#LCS_0', z: y}\n"
    )
    mech = cad2sim.load(path.parent)
    for name in ("F_1_2_1", "F_1_2_2"):
        pose = mech.model.frame[name].pose
        np.testing.assert_allclose(pose[:3, 3], [0, 0, 0.14], atol=1e-12)
        np.testing.assert_allclose(pose[:3, 2], [0, 1, 0], atol=1e-12)
    assert "holds no solids" in mech.model.no_mesh[2]


def test_an_offset_driven_on_several_fields_is_read_as_the_joint_they_make(tmp_path):
    """A turn about the offset's y axis and a slide along y: cylindrical about y; slides along
    x and z: planar in the xz plane; a turn about y and a slide along x make no one joint: the
    turn is read, the slide said, and the joint left to decide."""
    cases = {
        "cylindrical": {
            ".AttachmentOffset.Rotation.Angle": "Variables.a",
            ".AttachmentOffset.Base.y": "Variables.b",
        },
        "planar": {
            ".AttachmentOffset.Base.x": "Variables.a",
            ".AttachmentOffset.Base.z": "Variables.b",
        },
        "revolute": {
            ".AttachmentOffset.Rotation.Angle": "Variables.a",
            ".AttachmentOffset.Base.x": "Variables.b",
        },
    }
    for kind, expressions in cases.items():
        import_freecad(arm(tmp_path / kind, wrist=expressions), tmp_path / f"{kind}-model")
        text = (tmp_path / f"{kind}-model" / "mechanism.yaml").read_text()
        spec = yaml.safe_load(text)
        assert spec["joints"]["4-5"]["type"] == kind, text
        mech = cad2sim.load(tmp_path / f"{kind}-model")
        z = mech.model.frame["F_4_5_4"].pose[:3, 2]
        np.testing.assert_allclose(abs(z), [0, 1, 0], atol=1e-12)  # the axis or plane normal
        if kind == "revolute":
            assert "Base.x also driven: no one joint moves so" in text
            assert "joints.4-5" in spec["draft"]
        else:
            assert "joints.4-5" not in spec["draft"]  # read, nothing to decide


def test_lcs_of_a_part_kept_in_the_assembly_document_are_where_the_link_puts_them(tmp_path):
    """A part drawn in the assembly's own document (not a file of its own) and placed by a
    link: its LCSs are frames of interest on the link's link, where the link puts them, not at
    the source part's position."""
    folder = tmp_path / "cad"
    folder.mkdir()
    write_fcstd(folder / "base.FCStd", {"Model": group("LCS_0"), "LCS_0": lcs()})
    link = asm4_link("", "Parent Assembly#LCS_0", "LCS_0001", pl(x=100), pl(x=100))
    link[1]["LinkedObject"] = '<XLink file="" stamp="" name="Source"/>'
    top = {
        "Model": group("LCS_0", "Base", "Placed"),
        "LCS_0": lcs(),
        "Base": asm4_link("base.FCStd", "Parent Assembly#LCS_0", "LCS_0", pl()),
        "Placed": link,
        "Source": group("LCS_0001", "LCS_tool"),
        "LCS_0001": lcs(),
        "LCS_tool": lcs(x=6.5, y=-0.75, z=3),
    }
    write_fcstd(folder / "asm.FCStd", top)
    import_freecad(folder / "asm.FCStd", tmp_path / "model")
    mech = cad2sim.load(tmp_path / "model")
    tools = [f for f in mech.model.frames if f.name.endswith("LCS_tool")]
    assert len(tools) == 1, [f.name for f in mech.model.frames]
    np.testing.assert_allclose(tools[0].pose[:3, 3], [0.1065, -0.00075, 0.003], atol=1e-12)


def test_a_file_missing_two_documents_down_is_named(tmp_path):
    """The rigid upper arm's parts are in part.FCStd, which is missing: the import says so
    (naming the file and the document that links to it) instead of a mesh losing its parts
    without a word, and the link whose mesh is incomplete still drafts."""
    path = arm(tmp_path / "cad", wrist=None)
    (tmp_path / "cad" / "part.FCStd").unlink()
    notes = import_freecad(path, tmp_path / "model").notes
    assert any(
        "links to 'part.FCStd', which is missing (not beside upper.FCStd)" in n for n in notes
    )
    cad2sim.load(tmp_path / "model")
