"""FreeCAD 1.0 built-in Assemblies: real samples and synthetic documents drafted with no edits."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml
from typer.testing import CliRunner

import cad2sim
from cad2sim.imports import import_freecad
from cad2sim.verify import verify
from conftest import DATA
from fcstd import links, pl, write_fcstd

SAMPLES = DATA / "freecad-assembly"
CRANK = SAMPLES / "crank-and-slider" / "crank_and_slider_assembly.FCStd"
UNIVERSAL = SAMPLES / "universal-joint" / "universal_joint_assembly.FCStd"
EXCAVATOR = SAMPLES / "freecad-excavator" / "AssemblyExample.FCStd"


# --- an independent reading of Document.xml (freecad-assembly-format.md §2, §10) -------------
def placement(node: ET.Element) -> np.ndarray:
    p = node.find("PropertyPlacement")
    x, y, z, w = (float(p.get(k)) for k in ("Q0", "Q1", "Q2", "Q3"))
    R = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, [float(p.get(k)) for k in ("Px", "Py", "Pz")]
    return T


def joint_frames(path: Path) -> dict[str, list[tuple[str, np.ndarray]]]:
    """Joint label -> [(part, world JCS)] for assemblies whose parts sit in the assembly."""
    root = ET.fromstring(zipfile.ZipFile(path).read("Document.xml"))
    props = {
        o.get("name"): {p.get("name"): p for p in o.iter("Property")}
        for o in root.find("ObjectData")
    }
    out = {}
    for p in props.values():
        if "Reference1" not in p or "JointType" not in p:
            continue
        label = p["Label"].find("String").get("value")
        sides = []
        for k in ("1", "2"):
            xlink = p[f"Reference{k}"].find("XLink")
            part = next(xlink.iter("Sub")).get("value").split(".")[0]
            world = placement(props[xlink.get("name")]["Placement"])
            world = world @ placement(props[part]["Placement"])
            sides.append((part, world @ placement(p[f"Placement{k}"])))
        out[label] = sides
    return out


def drafted(path: Path, folder: Path) -> tuple[cad2sim.Mechanism, dict]:
    notes = import_freecad(path, folder).notes
    assert not [n for n in notes if "does not" in n]
    return cad2sim.load(folder), yaml.safe_load((folder / "mechanism.yaml").read_text())


@pytest.mark.parametrize("path", [CRANK, UNIVERSAL, EXCAVATOR], ids=lambda p: p.parent.name)
def test_every_joint_frame_is_the_cads_joint_coordinate_system(path, tmp_path):
    mech, spec = drafted(path, tmp_path / "model")
    cad = joint_frames(path)
    names = {v["name"]: k for k, v in spec["joints"].items()}
    assert set(names) == set(cad)  # every joint of these samples is a lower pair
    mm = 1e-3
    for label, sides in cad.items():
        i, j = (int(n) for n in names[label].split("-"))
        F_i = mech.model.frame[f"F_{i}_{j}_{i}"].pose
        F_j = mech.model.frame[f"F_{i}_{j}_{j}"].pose
        # which JCS is on link i: the one equal to F_i_j_i, exactly
        gaps = [
            np.abs(F_i[:3, 3] - T[:3, 3] * mm).max() + np.abs(F_i[:3, :3] - T[:3, :3]).max()
            for _, T in sides
        ]
        on_i, on_j = sides[int(np.argmin(gaps))][1], sides[1 - int(np.argmin(gaps))][1]
        np.testing.assert_allclose(F_i[:3, 3], on_i[:3, 3] * mm, atol=1e-12)
        np.testing.assert_allclose(F_i[:3, :3], on_i[:3, :3], atol=1e-9)
        # F_i_j_j: the other JCS, its z turned to agree, slid along its own axis at most
        sign = np.sign(on_j[:3, 2] @ F_j[:3, 2])
        np.testing.assert_allclose(F_j[:3, 2], sign * on_j[:3, 2], atol=1e-9)
        np.testing.assert_allclose(F_j[:3, 0], on_j[:3, 0], atol=1e-9)
        offset = F_j[:3, 3] - on_j[:3, 3] * mm
        assert np.linalg.norm(np.cross(offset, on_j[:3, 2])) < 1e-9


@pytest.mark.parametrize("path", [CRANK, UNIVERSAL, EXCAVATOR], ids=lambda p: p.parent.name)
def test_drafts_pass_check_and_verify_with_no_edits(path, tmp_path):
    mech, _ = drafted(path, tmp_path / "model")
    assert all(
        (tmp_path / "model" / "meshes" / f"{link.name}.stl").is_file() for link in mech.model.links
    )
    checks = {c.format: c for c in verify(mech, "urdf,mjcf,sdf,openrave", n=30)}
    for fmt in ("urdf", "mjcf", "sdf"):
        assert checks[fmt].status in ("pass", "skipped"), (fmt, checks[fmt].reason)
    if path != EXCAVATOR:  # its six-bar bucket linkage is fitted for OpenRAVE, not exact
        assert checks["openrave"].status == "pass"


def rotation_about(axis: np.ndarray, point: np.ndarray, angle: float) -> np.ndarray:
    """The rigid motion turning by ``angle`` about the line through ``point`` along ``axis``."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    R = np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, point - R @ point
    return T


def test_the_universal_joint_moves_as_turns_about_the_cads_axes(tmp_path, rng):
    """Product of exponentials: each joint turns everything after it about its CAD axis (the
    z axis of its JCS on the parent part, at the saved pose), in the order of the chain."""
    mech, spec = drafted(UNIVERSAL, tmp_path / "model")
    cad = joint_frames(UNIVERSAL)
    names = {v["name"]: k for k, v in spec["joints"].items()}
    chain = sorted(cad, key=lambda label: names[label])  # 1-2, 2-3, 3-4
    tip = mech.model.frame["F_3_4_4"].pose
    for q in rng.uniform(-math.pi, math.pi, size=(20, 3)):
        T = np.eye(4)
        for label, angle in zip(chain, q, strict=True):
            i = int(names[label].split("-")[0])
            parent = mech.model.frame[f"F_{names[label].replace('-', '_')}_{i}"].pose
            T = T @ rotation_about(parent[:3, 2], parent[:3, 3], angle)
        np.testing.assert_allclose(mech.fk(q)["F_3_4_4"], T @ tip, atol=1e-12)


def test_the_crank_and_slider_turns_fully_with_the_stroke_of_its_geometry(tmp_path):
    mech, spec = drafted(CRANK, tmp_path / "model")
    names = {v["name"]: k.replace("-", "_") for k, v in spec["joints"].items()}
    assert spec["substructures"][0]["inputs"] == [f"q_{names['Revolute']}"]  # the crank
    frame = mech.model.frame
    slide = frame[f"F_{names['Slider']}_1"].pose
    centre = frame[f"F_{names['Revolute']}_1"].pose[:3, 3]
    crank_pin = frame[f"F_{names['Revolute001']}_{names['Revolute001'].split('_')[0]}"].pose
    pin = f"F_{names['Revolute002']}_{names['Revolute002'].split('_')[0]}"
    C = frame[pin].pose[:3, 3]
    axis = frame[f"F_{names['Revolute']}_1"].pose[:3, 2]

    def planar(v: np.ndarray) -> float:  # length in the crank's plane
        return float(np.linalg.norm(v - (v @ axis) * axis))

    r, rod = planar(crank_pin[:3, 3] - centre), planar(C - crank_pin[:3, 3])
    away = (centre - slide[:3, 3]) - ((centre - slide[:3, 3]) @ slide[:3, 2]) * slide[:3, 2]
    e = np.linalg.norm(
        away - (C - slide[:3, 3]) + ((C - slide[:3, 3]) @ slide[:3, 2]) * slide[:3, 2]
    )
    stroke = math.sqrt((rod + r) ** 2 - e**2) - math.sqrt((rod - r) ** 2 - e**2)  # offset crank
    angles = np.radians(np.arange(0.0, 360.0, 1.0))
    poses = mech.fk(angles[:, None], frames=[pin])[pin]  # raises if a pose cannot be assembled
    offset = poses[:, :3, 3] - slide[:3, 3]
    travel = offset @ slide[:3, 2]
    # the CAD saved its crank axis 1.2 deg off the slide's plane, so the loop closes within the
    # draft's widened tolerance: within the crank radius times that angle
    slack = r * math.sin(mech.model.tolerances.angle)
    assert travel.max() - travel.min() == pytest.approx(stroke, abs=slack)
    off_line = offset - np.outer(travel, slide[:3, 2])
    assert np.ptp(off_line, axis=0).max() < 2 * slack  # the tilted crank circle, top to bottom


# --- synthetic documents -------------------------------------------------------------------
def reference(sub: str) -> str:
    xlink = '<XLink file="" stamp="" name="Assembly" count="2">'
    return f'{xlink}<Sub value="{sub}"/><Sub value="{sub}"/></XLink>'


def joint(kind: int, label: str, ref1: str, p1: str, ref2: str, p2: str, **extra: str) -> dict:
    props = {
        "Label": f'<String value="{label}"/>',
        "JointType": f'<Integer value="{kind}" CustomEnum="true"/>',
        "Reference1": reference(ref1),
        "Reference2": reference(ref2),
        "Placement1": p1,
        "Placement2": p2,
    }
    props.update(extra)
    return props


ON = '<Bool value="true"/>'


def arm(tmp_path: Path) -> Path:
    """Ground G, arm A turning about z at the origin (limits -30..60 deg, its JCS drawn with z
    reversed), slider S moving along A's x at 100 mm (20..80 mm), plus joints that are no
    lower pair, a coupling and a deactivated one."""
    half = math.sqrt(0.5)
    part = lambda x=0.0: ("Part::Feature", {"Label": '<String value="p"/>', "Placement": pl(x)})  # noqa: E731
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {
                "Placement": pl(),
                "Group": links("Joints", "G", "A", "S", "B"),
            },
        ),
        "Joints": (
            "Assembly::JointGroup",
            {"Group": links("Ground", "J1", "J2", "J3", "J4", "J5")},
        ),
        "G": part(),
        "A": part(),
        "S": part(150.0),
        "B": part(),
        "Ground": (
            "App::FeaturePython",
            {"ObjectToGround": '<Link value="G"/>', "Placement": pl()},
        ),
        # Reference1 on the arm (its JCS with z reversed: 180 deg about x), Reference2 on ground
        "J1": (
            "App::FeaturePython",
            joint(
                1,
                "Shoulder",
                "A.Edge1",
                pl(q=(1.0, 0.0, 0.0, 0.0)),
                "G.Edge2",
                pl(),
                EnableAngleMin=ON,
                EnableAngleMax=ON,
                AngleMin='<Float value="-30"/>',
                AngleMax='<Float value="60"/>',
            ),
        ),
        # the slide along x: JCS z along x (90 deg about y), on A at 100 mm and on S at its origin
        "J2": (
            "App::FeaturePython",
            joint(
                3,
                "Rail",
                "A.Face1",
                pl(100.0, q=(0.0, half, 0.0, half)),
                "S.Face2",
                pl(q=(0.0, half, 0.0, half)),
                EnableLengthMin=ON,
                EnableLengthMax=ON,
                LengthMin='<Float value="20"/>',
                LengthMax='<Float value="80"/>',
            ),
        ),
        "J3": ("App::FeaturePython", joint(5, "Gap", "A.Face1", pl(), "S.Face2", pl())),
        "J4": ("App::FeaturePython", joint(11, "Gearing", "A.Edge1", pl(), "B.Edge1", pl())),
        "J5": (
            "App::FeaturePython",
            joint(1, "Spare", "B.Edge1", pl(), "G.Edge2", pl(), Activated='<Bool value="false"/>'),
        ),
    }
    path = tmp_path / "arm.FCStd"
    write_fcstd(path, objects)
    return path


def test_synthetic_joints_types_limits_and_what_is_not_imported(tmp_path):
    path = arm(tmp_path)
    notes = import_freecad(path, tmp_path / "model").notes
    text = (tmp_path / "model" / "mechanism.yaml").read_text()
    spec = yaml.safe_load(text)
    key = {body["name"]: k for k, body in spec["joints"].items()}
    assert key["Shoulder"] == "1-2" and spec["joints"]["1-2"]["type"] == "revolute"
    rail = spec["joints"][key["Rail"]]
    assert rail["type"] == "prismatic"
    assert "# not imported: FreeCAD Distance Gap (no lower pair)" in text
    assert "# not imported: FreeCAD Gears Gearing (a coupling of joints cad2sim could" in text
    assert any("Gears Gearing not imported: gears and belts tie two pins" in n for n in notes)
    # the deactivated joint (FreeCAD users deactivate joints to drag parts) is kept, and said
    assert spec["joints"][key["Spare"]] == {"type": "revolute", "name": "Spare"}
    assert spec["draft"][f"joints.{key['Spare']}"] == "deactivated in FreeCAD: kept as revolute"
    assert any("1 joint deactivated in FreeCAD (to drag parts?) kept" in n for n in notes)
    mech = cad2sim.load(tmp_path / "model")
    # FreeCAD's slide length is J's origin along z of I: 150 mm at the saved pose... relative
    # to I at 100 mm: 50 mm; its limits 20..80 mm become q in -30..30 mm
    np.testing.assert_allclose(rail["limits"], [-30.0, 30.0])
    # FreeCAD's angle is J's x relative to I's about I's z, I on the arm drawn upside down: the
    # arm turning by +q about the ground's z turns the ground by +q about the arm's reversed z,
    # so -30..60 deg stays -30..60
    np.testing.assert_allclose(spec["joints"]["1-2"]["limits"], [-30.0, 60.0])
    for q in (-30.0, 60.0):
        T = mech.fk(np.radians([q] + [0.0] * (mech.dof - 1)))["F_1_2_2"]
        x_arm = T[:3, 0]
        assert math.degrees(math.atan2(x_arm[1], x_arm[0])) == pytest.approx(q, abs=1e-9)


def test_a_document_without_a_grounded_part_is_refused(tmp_path):
    path = arm(tmp_path)
    with zipfile.ZipFile(path) as archive:
        xml = (
            archive.read("Document.xml")
            .decode()
            .replace(
                'name="ObjectToGround" type="x"><Link value="G"/>',
                'name="ObjectToGround" type="x"><Link value="X"/>',
            )
        )
    write = tmp_path / "loose.FCStd"
    with zipfile.ZipFile(write, "w") as archive:
        archive.writestr("Document.xml", xml)
    with pytest.raises(cad2sim.ModelError, match="no grounded part"):
        import_freecad(write, tmp_path / "model")
    assert not (tmp_path / "model").exists()


def gearbox(tmp_path: Path) -> Path:
    """Ground G; pinion A turning about z at the origin; gear B about z at x = 70 mm, its pin
    drawn with the ground's JCS upside down; rack R sliding along x below the pinion; FreeCAD
    Gears A-B (radii 20 and 50 mm) and RackPinion R-A (pitch radius 20 mm)."""
    half = math.sqrt(0.5)
    part = ("Part::Feature", {"Label": '<String value="p"/>', "Placement": pl()})
    down = (1.0, 0.0, 0.0, 0.0)  # 180 deg about x
    along_x = (0.0, half, 0.0, half)
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {"Placement": pl(), "Group": links("Joints", "G", "A", "B", "R")},
        ),
        "Joints": (
            "Assembly::JointGroup",
            {"Group": links("Ground", "J1", "J2", "J3", "J4", "J5")},
        ),
        "G": part,
        "A": part,
        "B": part,
        "R": part,
        "Ground": (
            "App::FeaturePython",
            {"ObjectToGround": '<Link value="G"/>', "Placement": pl()},
        ),
        "J1": ("App::FeaturePython", joint(1, "PinA", "G.Edge1", pl(), "A.Edge1", pl())),
        "J2": (
            "App::FeaturePython",
            joint(1, "PinB", "G.Edge2", pl(70.0, q=down), "B.Edge1", pl(70.0, q=down)),
        ),
        "J3": (
            "App::FeaturePython",
            joint(
                3,
                "Rail",
                "G.Face1",
                pl(0.0, -20.0, q=along_x),
                "R.Face1",
                pl(0.0, -20.0, q=along_x),
            ),
        ),
        "J4": (
            "App::FeaturePython",
            joint(
                11,
                "Mesh",
                "A.Edge2",
                pl(),
                "B.Edge2",
                pl(70.0),
                Distance='<Float value="20"/>',
                Distance2='<Float value="50"/>',
            ),
        ),
        "J5": (
            "App::FeaturePython",
            joint(
                9,
                "Teeth",
                "R.Face2",
                pl(0.0, -20.0, q=along_x),
                "A.Edge3",
                pl(),
                Distance='<Float value="20"/>',
            ),
        ),
    }
    path = tmp_path / "gearbox.FCStd"
    write_fcstd(path, objects)
    return path


def test_freecad_gears_and_racks_become_couplings(tmp_path):
    path = gearbox(tmp_path)
    import_freecad(path, tmp_path / "model")
    text = (tmp_path / "model" / "mechanism.yaml").read_text()
    spec = yaml.safe_load(text)
    names = {v["name"]: k.replace("-", "_") for k, v in spec["joints"].items()}
    pin_a, pin_b, rail = (f"q_{names[n]}" for n in ("PinA", "PinB", "Rail"))
    couplings = {c["follower"]: c for c in spec["couplings"]}
    assert couplings[pin_b]["leader"] == pin_a and couplings[rail]["leader"] == pin_a
    assert "sign is PROPOSED" in text  # the rack's
    mech = cad2sim.load(tmp_path / "model")
    assert mech.coordinates == [pin_a]
    for angle in (0.4, -1.1):
        poses = mech.fk([angle])
        i, j = names["PinB"].split("_")
        B = poses[f"F_{i}_{j}_{j}"]
        i, j = names["PinA"].split("_")
        A = poses[f"F_{i}_{j}_{j}"]
        # FreeCAD's gear relation about the JCS z axes (both up): 20 turn_A = -50 turn_B
        turn_a = math.atan2(A[1, 0], A[0, 0])
        turn_b = math.atan2(B[1, 0], B[0, 0])  # about world z (B's frame is upside down)
        assert turn_a == pytest.approx(angle, abs=1e-12)
        assert 20 * turn_a == pytest.approx(-50 * turn_b, abs=1e-9)
        # the rack travels by the pinion's pitch radius times its turn, along x
        i, j = names["Rail"].split("_")
        travel = poses[f"F_{i}_{j}_{j}"][0, 3]
        assert abs(travel) == pytest.approx(0.020 * abs(angle), abs=1e-12)


def live_folder(tmp_path: Path, cad: Path, spec: str) -> Path:
    folder = tmp_path / "live"
    folder.mkdir()
    (folder / "assembly.FCStd").write_bytes(cad.read_bytes())
    (folder / "mechanism.yaml").write_text(spec)
    return folder


def test_joints_from_cad_at_every_load_match_the_draft(tmp_path, rng):
    draft, _ = drafted(CRANK, tmp_path / "draft")
    folder = live_folder(
        tmp_path,
        CRANK,
        "name: crank\ncad: {file: assembly.FCStd, joints: from-cad}\n"
        "joints:\n  1-3: {velocity: 360, limits: [-170, 170]}   # the spec's fields win\n",
    )
    live = cad2sim.load(folder)
    assert live.coordinates == draft.coordinates and live.frames == draft.frames
    q = rng.uniform(-2.9, 2.9, size=(50, 1))
    for name, T in live.fk(q).items():  # the draft's frames.csv has 12 decimals
        np.testing.assert_allclose(T, draft.fk(q)[name], atol=1e-10)
    crank = live.model.joint[(1, 3)]
    assert crank.velocity[0] == pytest.approx(math.radians(360))
    assert crank.limits[0] == pytest.approx((math.radians(-170), math.radians(170)))
    assert crank.name == "Revolute"  # the CAD's label where the spec gives no name
    assert sorted(live.model.meshes) == [1, 2, 3, 4]  # every part's solids, from the CAD


def test_joints_from_cad_in_other_units(tmp_path):
    draft, _ = drafted(EXCAVATOR, tmp_path / "draft")
    folder = live_folder(
        tmp_path,
        EXCAVATOR,
        "name: digger\nunits: {length: m, angle: rad}\n"
        "cad: {file: assembly.FCStd, joints: from-cad}\n",
    )
    live = cad2sim.load(folder)
    for key, joint in draft.model.joint.items():
        assert live.model.joint[key].type == joint.type
        for ours, theirs in zip(live.model.joint[key].limits, joint.limits, strict=True):
            assert (ours is None) == (theirs is None)
            if ours is not None:
                np.testing.assert_allclose(ours, theirs, atol=1e-12)
    assert any(j.limits[0] for j in live.model.joints if j.limits)  # the excavator has some


def test_joints_from_cad_refuses_other_values_and_names_a_missing_file(tmp_path):
    folder = live_folder(tmp_path, CRANK, "name: crank\ncad: {file: assembly.FCStd, joints: yes}\n")
    with pytest.raises(cad2sim.ModelError, match="expected from-cad"):
        cad2sim.load(folder)
    (folder / "mechanism.yaml").write_text("name: c\ncad: {file: gone.FCStd, joints: from-cad}\n")
    with pytest.raises(cad2sim.ModelError, match=r"gone\.FCStd"):
        cad2sim.load(folder)


def test_broken_joints_are_all_reported_at_once_and_nothing_is_written(tmp_path):
    path = arm(tmp_path)
    with zipfile.ZipFile(path) as archive:
        xml = archive.read("Document.xml").decode()
    xml = xml.replace(
        '<Integer value="3" CustomEnum="true"/>', '<Integer value="99" CustomEnum="true"/>'
    )
    xml = xml.replace(
        '<Sub value="A.Edge1"/><Sub value="A.Edge1"/>',
        '<Sub value="Nope.Edge1"/><Sub value="Nope.Edge1"/>',
    )
    broken = tmp_path / "broken.FCStd"
    with zipfile.ZipFile(broken, "w") as archive:
        archive.writestr("Document.xml", xml)
    with pytest.raises(cad2sim.ModelError) as error:
        import_freecad(broken, tmp_path / "model")
    text = str(error.value)
    assert "JointType 99 is not one of FreeCAD's 13" in text and "names 'Nope'" in text
    assert not (tmp_path / "model").exists()


@pytest.mark.parametrize(
    ("extra", "workbench"),
    [
        ({"sourceFile": '<String value="bracket.FCStd"/>'}, "A2plus constraints"),
        ({"Proxy": '<Python module="freecad.asm3.assembly" class="AsmPart"/>'}, "Assembly3"),
        ({"Proxy": '<Python module="Asm4_objects" class="VariantLink"/>'}, "variant links"),
    ],
)
def test_parts_of_other_workbenches_are_drafted_fixed_with_their_workbench_named(
    tmp_path, extra, workbench
):
    objects = {
        name: (
            "Part::FeaturePython",
            {"Label": f'<String value="{name}"/>', "Placement": pl(x), **extra},
        )
        for name, x in (("base", 0.0), ("arm", 120.0))
    }
    path = tmp_path / "parts.FCStd"
    write_fcstd(path, objects)
    notes = import_freecad(path, tmp_path / "model").notes
    assert any(workbench in n and "give each moving part its joint" in n for n in notes)
    text = (tmp_path / "model" / "mechanism.yaml").read_text()
    assert workbench in text.replace("\n# ", " ")
    mech = cad2sim.load(tmp_path / "model")
    np.testing.assert_allclose(mech.fk([])["F_1_3_3"][:3, 3], [0.12, 0, 0])


def test_references_through_links_into_other_files_and_a_second_assembly(tmp_path):
    """A component that is an App::Link into another document (a Body there, whose own
    placement the link replaces), and a second assembly in the document, named in a note."""
    write_fcstd(
        tmp_path / "arm_part.FCStd",
        {"Body": ("PartDesign::Body", {"Label": '<String value="Body"/>', "Placement": pl(999.0)})},
    )
    link = '<XLink file="arm_part.FCStd" stamp="" name="Body"/>'
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {
                "Placement": pl(),
                "Label": '<String value="Main"/>',
                "Group": links("Joints", "G", "ArmLink"),
            },
        ),
        "Assembly001": (
            "Assembly::AssemblyObject",
            {"Placement": pl(), "Label": '<String value="Spare"/>', "Group": links()},
        ),
        "Joints": ("Assembly::JointGroup", {"Group": links("Ground", "J1")}),
        "G": ("Part::Feature", {"Label": '<String value="ground"/>', "Placement": pl()}),
        "ArmLink": (
            "App::Link",
            {"Label": '<String value="arm"/>', "Placement": pl(50.0, 10.0), "LinkedObject": link},
        ),
        "Ground": (
            "App::FeaturePython",
            {"ObjectToGround": '<Link value="G"/>', "Placement": pl()},
        ),
        "J1": (
            "App::FeaturePython",
            joint(1, "Pin", "G.Edge1", pl(50.0, 10.0), "ArmLink.Edge1", pl()),
        ),
    }
    path = tmp_path / "two.FCStd"
    write_fcstd(path, objects)
    notes = import_freecad(path, tmp_path / "model").notes
    assert any("more assemblies" in n and "Spare" in n for n in notes)
    mech = cad2sim.load(tmp_path / "model")
    # the arm's JCS: the link's placement (50, 10) mm times Placement2 (identity), not the Body's
    np.testing.assert_allclose(mech.model.frame["F_1_2_2"].pose[:3, 3], [0.05, 0.01, 0], atol=1e-12)
    np.testing.assert_allclose(mech.model.frame["F_1_2_1"].pose[:3, 3], [0.05, 0.01, 0], atol=1e-12)


def sub_assembly(tmp_path: Path, rigid: bool) -> Path:
    """Ground G and a sub-assembly Sub (an AssemblyLink) of two links: L1 pinned to G at the
    origin, L2 pinned to L1 at x = 100 mm by the sub-assembly's own joint (FreeCAD copies it
    into the AssemblyLink's joint group when Sub is flexible)."""
    part = ("Part::Feature", {"Placement": pl()})
    flag = "true" if rigid else "false"
    inner = ["Inner", "L1", "L2"] if not rigid else ["L1", "L2"]
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {"Placement": pl(), "Group": links("Joints", "G", "Sub")},
        ),
        "Joints": ("Assembly::JointGroup", {"Group": links("Ground", "J1")}),
        "G": part,
        "P1": part,
        "P2": part,
        "Sub": (
            "Assembly::AssemblyLink",
            {"Placement": pl(), "Rigid": f'<Bool value="{flag}"/>', "Group": links(*inner)},
        ),
        "L1": ("App::Link", {"LinkedObject": '<Link value="P1"/>', "Placement": pl()}),
        "L2": ("App::Link", {"LinkedObject": '<Link value="P2"/>', "Placement": pl(100.0)}),
        "Ground": ("App::FeaturePython", {"ObjectToGround": '<Link value="G"/>'}),
        "J1": ("App::FeaturePython", joint(1, "Hip", "G.Edge1", pl(), "Sub.L1.Edge1", pl())),
    }
    if not rigid:
        objects["Inner"] = ("Assembly::JointGroup", {"Group": links("J2")})
        objects["J2"] = (
            "App::FeaturePython",
            joint(1, "Knee", "Sub.L1.Edge1", pl(100.0), "Sub.L2.Edge1", pl()),
        )
    path = tmp_path / "leg.FCStd"
    write_fcstd(path, objects)
    return path


def test_a_flexible_sub_assembly_brings_its_parts_and_joints(tmp_path):
    import_freecad(sub_assembly(tmp_path, rigid=False), tmp_path / "model")
    spec = yaml.safe_load((tmp_path / "model" / "mechanism.yaml").read_text())
    assert list(spec["links"].values()) == ["G", "L1", "L2"]
    assert {k: v["name"] for k, v in spec["joints"].items()} == {"1-2": "Hip", "2-3": "Knee"}
    mech = cad2sim.load(tmp_path / "model")
    knee = mech.fk(np.radians([90.0, 0.0]))["F_2_3_3"]
    np.testing.assert_allclose(knee[:3, 3], [0.0, 0.1, 0.0], atol=1e-12)


def test_a_rigid_sub_assembly_is_one_link(tmp_path):
    import_freecad(sub_assembly(tmp_path, rigid=True), tmp_path / "model")
    spec = yaml.safe_load((tmp_path / "model" / "mechanism.yaml").read_text())
    assert list(spec["links"].values()) == ["G", "Sub"]
    assert list(spec["joints"]) == ["1-2"]


CNC = DATA / "freecad-assembly" / "wooden-cnc-external-links" / "Wooden CNC.FCStd"


def test_a_real_assembly_with_a_missing_file_and_no_joints_is_drafted(tmp_path):
    """The wooden CNC (FreeCAD 1.0, parts in other documents, only a GroundedJoint) with its
    router's document missing: every part a link fixed where it was saved, the router without
    a mesh and the missing file said; the carriage (Part-workbench fusions) meshed from its one
    visible fusion, not from every feature it consumed."""
    pytest.importorskip("OCP", reason="OpenCASCADE (cad2sim[cad]) missing")
    notes = import_freecad(CNC, tmp_path / "cnc").notes
    assert any("links to 'Wooden CNC Router.FCStd', which is missing" in n for n in notes)
    mech = cad2sim.load(tmp_path / "cnc")
    names = [link.name for link in mech.model.links]
    assert names == ["Base", "Gantry", "Carriage", "SpindleAndRouter001"]
    assert {j.type for j in mech.model.joints} == {"fixed"} and len(mech.model.draft) == 3
    meshes = {names[k - 1] for k in mech.model.meshes}
    assert meshes == {"Base", "Gantry", "Carriage"}
    # the carriage's mesh is its visible fusion: its volume is that solid's, exactly
    from cad2sim.io.cad.occ import mass_properties
    from cad2sim.io.freecad.document import read_document
    from cad2sim.io.freecad.links import FcAssembly
    from cad2sim.io.freecad.shapes import read_brep

    carriage_doc = read_document(CNC.parent / "Wooden CNC Carriage.FCStd")
    (visible,) = [
        o for o in carriage_doc.objects.values() if o.solid and o.visible and o.type != "App::Part"
    ]
    volume = mass_properties(read_brep(carriage_doc, visible.shape), 1e9)[0]  # 1 kg per mm^3
    mesh = trimesh.load(mech.model.meshes[names.index("Carriage") + 1])
    assert mesh.volume == pytest.approx(volume, rel=1e-3)  # mm^3: the draft is in mm
    assert FcAssembly(CNC).missing  # and the reader says so without raising


def legacy_pin(label: str, part1: str, element1: str, p1: str, part2: str, element2: str, p2: str):
    """A Revolute joint as Ondsel ES 2024 saved it: Part/Object/Element strings, no
    Reference, no Activated."""
    return (
        "App::FeaturePython",
        {
            "Label": f'<String value="{label}"/>',
            "JointType": '<Integer value="1" CustomEnum="true"/>',
            "Part1": f'<Link value="{part1}"/>',
            "Object1": f'<String value="{part1}"/>',
            "Element1": f'<String value="{element1}"/>',
            "Part2": f'<Link value="{part2}"/>',
            "Object2": f'<String value="{part2}"/>',
            "Element2": f'<String value="{element2}"/>',
            "Placement1": p1,
            "Placement2": p2,
        },
    )


def five_bar(tmp_path: Path, legacy: bool) -> Path:
    """A planar five-bar (two degrees of freedom): cranks A and B pinned to the ground G at
    x = 0 and 100 mm, links C and D pinned to them at y = 50 and to each other at (50, 80)."""
    pins = [  # label, first part, second part, where (mm)
        ("GA", "A", "G", (0.0, 0.0)),
        ("GB", "B", "G", (100.0, 0.0)),
        ("AC", "C", "A", (0.0, 50.0)),
        ("BD", "D", "B", (100.0, 50.0)),
        ("CD", "D", "C", (50.0, 80.0)),
    ]
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {"Placement": pl(), "Group": links("Joints", "G", "A", "B", "C", "D")},
        ),
        "Joints": ("Assembly::JointGroup", {"Group": links("Ground", *(p[0] for p in pins))}),
        "Ground": ("App::FeaturePython", {"ObjectToGround": '<Link value="G"/>'}),
        **{
            p: ("Part::Feature", {"Label": f'<String value="{p}"/>', "Placement": pl()})
            for p in "GABCD"
        },
    }
    for label, first, second, (x, y) in pins:
        if legacy:
            objects[label] = legacy_pin(label, first, "Edge1", pl(x, y), second, "Edge2", pl(x, y))
        else:
            objects[label] = (
                "App::FeaturePython",
                joint(1, label, f"{first}.Edge1", pl(x, y), f"{second}.Edge2", pl(x, y)),
            )
    path = tmp_path / "five_bar.FCStd"
    write_fcstd(path, objects)
    return path


@pytest.mark.parametrize("legacy", [False, True], ids=["1.0 joints", "Ondsel ES joints"])
def test_a_loop_of_two_degrees_of_freedom_gets_two_inputs_and_moves(tmp_path, legacy, rng):
    """Both joint formats are read alike; the loop's mobility (two) gives two proposed inputs,
    the ground pins, and the draft moves as a five-bar: the pin C-D stays where both sides put
    it, at the distances the CAD fixes."""
    from cad2sim.cli import app

    result = CliRunner().invoke(
        app, ["import-freecad", str(five_bar(tmp_path, legacy)), "-o", str(tmp_path / "d")]
    )
    assert result.exit_code == 0, result.output
    assert "2 degrees of freedom, inputs q_1_2, q_1_3 proposed" in result.output
    mech = cad2sim.load(tmp_path / "d")
    assert mech.coordinates == ["q_1_2", "q_1_3"]
    Q = mech.sample(20, rng)
    poses = mech.fk(Q)
    for name, centre, length in (("F_2_4_2", (0, 0), 50.0), ("F_3_5_3", (100, 0), 50.0)):
        offsets = poses[name][:, :2, 3] * 1000 - centre  # the crank pins stay on their circles
        np.testing.assert_allclose(np.linalg.norm(offsets, axis=1), length, atol=1e-6)
    coupler = {k: poses[k][:, :3, 3] for k in poses if k.startswith("F_4_5")}
    a, b = coupler.values()
    np.testing.assert_allclose(a, b, atol=1e-9)  # the loop closes at every sample


def steering(tmp_path: Path) -> Path:
    """A rack R sliding along x on the ground G drives two pinions P1, P2 (pitch radius 20 mm),
    each fixed to a shaft S1, S2 that turns on G about z at x = 0 and 100 mm: the gears hang
    from their shafts through Fixed joints, and the rack is the first part of one RackPinion
    and the second of the other."""
    half = math.sqrt(0.5)
    along_x = (0.0, half, 0.0, half)
    part = lambda x=0.0: ("Part::Feature", {"Label": '<String value="p"/>', "Placement": pl(x)})  # noqa: E731
    teeth = {"Distance": '<Float value="20"/>'}
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {"Placement": pl(), "Group": links("Joints", "G", "R", "S1", "S2", "P1", "P2")},
        ),
        "Joints": (
            "Assembly::JointGroup",
            {"Group": links("Ground", *(f"J{k}" for k in range(1, 8)))},
        ),
        **{name: part() for name in ("G", "R", "S1", "P1")},
        **{name: part(100.0) for name in ("S2", "P2")},
        "Ground": ("App::FeaturePython", {"ObjectToGround": '<Link value="G"/>'}),
        "J1": (
            "App::FeaturePython",
            joint(3, "Rail", "G.Face1", pl(0, -20, q=along_x), "R.Face1", pl(0, -20, q=along_x)),
        ),
        "J2": ("App::FeaturePython", joint(1, "Shaft1", "S1.Edge1", pl(), "G.Edge1", pl())),
        "J3": ("App::FeaturePython", joint(1, "Shaft2", "S2.Edge1", pl(), "G.Edge2", pl(100.0))),
        "J4": ("App::FeaturePython", joint(0, "Key1", "P1.Face1", pl(), "S1.Face2", pl())),
        "J5": ("App::FeaturePython", joint(0, "Key2", "P2.Face1", pl(), "S2.Face2", pl())),
        "J6": (
            "App::FeaturePython",
            joint(9, "Teeth1", "R.Face2", pl(0, -20, q=along_x), "P1.Edge3", pl(), **teeth),
        ),
        "J7": (
            "App::FeaturePython",
            joint(9, "Teeth2", "P2.Edge3", pl(), "R.Face2", pl(100, -20, q=along_x), **teeth),
        ),
    }
    path = tmp_path / "steering.FCStd"
    write_fcstd(path, objects)
    return path


def test_one_rack_drives_pinions_carried_through_fixed_joints(tmp_path):
    """Gears fixed to their shafts turn with the shafts' pins; the rack leads both pinions
    directly (no follower follows another), and moving it turns each shaft by travel / r."""
    import_freecad(steering(tmp_path), tmp_path / "model")
    spec = yaml.safe_load((tmp_path / "model" / "mechanism.yaml").read_text())
    names = {v["name"]: "q_" + k.replace("-", "_") for k, v in spec["joints"].items()}
    rail, shaft1, shaft2 = names["Rail"], names["Shaft1"], names["Shaft2"]
    followers = {c["follower"]: c["leader"] for c in spec["couplings"]}
    assert followers == {shaft1: rail, shaft2: rail}
    mech = cad2sim.load(tmp_path / "model")
    assert mech.coordinates == [rail]
    full = mech.solve([0.030])  # the rack 30 mm along
    for shaft in (shaft1, shaft2):
        assert abs(full[mech.variables.index(shaft)]) == pytest.approx(0.030 / 0.020, rel=1e-12)


def test_joints_on_parts_in_a_missing_file_are_said_and_the_rest_imports(tmp_path):
    """L1 and L2 link into a file that is missing.  A joint whose reference goes inside the
    missing file (L1.Body.Edge1) cannot be placed: it is left out, said, and L1 stays where
    the assembly put it; one that stops at the link itself (L2.Edge1) is placed exactly, as
    its JCS is relative to the link."""
    link = lambda x: (  # noqa: E731
        "App::Link",
        {
            "Label": '<String value="l"/>',
            "Placement": pl(x),
            "LinkedObject": '<XLink file="gone.FCStd" name="Body"/>',
        },
    )
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {"Placement": pl(), "Group": links("Joints", "G", "L1", "L2")},
        ),
        "Joints": ("Assembly::JointGroup", {"Group": links("Ground", "J1", "J2")}),
        "Ground": ("App::FeaturePython", {"ObjectToGround": '<Link value="G"/>'}),
        "G": ("Part::Feature", {"Label": '<String value="g"/>', "Placement": pl()}),
        "L1": link(0.0),
        "L2": link(50.0),
        "J1": ("App::FeaturePython", joint(1, "Deep", "L1.Body.Edge1", pl(), "G.Edge1", pl())),
        "J2": ("App::FeaturePython", joint(1, "Shallow", "L2.Edge1", pl(), "G.Edge2", pl(50.0))),
    }
    path = tmp_path / "missing.FCStd"
    write_fcstd(path, objects)
    notes = import_freecad(path, tmp_path / "model").notes
    assert any("joint Deep is on a part inside a missing file" in n for n in notes), notes
    assert any("gone.FCStd" in n for n in notes)
    spec = yaml.safe_load((tmp_path / "model" / "mechanism.yaml").read_text())
    kinds = {body["name"]: body["type"] for body in spec["joints"].values()}
    assert kinds == {"Shallow": "revolute", "unjoined_l": "fixed"}
    mech = cad2sim.load(tmp_path / "model")
    (shallow,) = (
        f"F_{k.replace('-', '_')}" for k, b in spec["joints"].items() if b["name"] == "Shallow"
    )
    np.testing.assert_allclose(mech.fk([0.3])[shallow + "_1"][:3, 3], [0.050, 0, 0], atol=1e-12)


def test_a_reference_through_a_link_to_a_link_in_a_third_file(tmp_path):
    """The component L links to M in mid.FCStd, itself a link to the Body in leaf.FCStd (as a
    sub-assembly keeps a copy of a link to a part): the reference L.Pad.Edge1 is resolved as
    FreeCAD shows it, through both links, the JCS relative to L."""
    write_fcstd(
        tmp_path / "leaf.FCStd",
        {
            "Body": ("PartDesign::Body", {"Placement": pl(), "Group": links("Pad")}),
            "Pad": ("Part::Feature", {"Placement": pl()}),
        },
    )
    write_fcstd(
        tmp_path / "mid.FCStd",
        {"M": ("App::Link", {"LinkedObject": '<XLink file="leaf.FCStd" name="Body"/>'})},
    )
    objects = {
        "Assembly": (
            "Assembly::AssemblyObject",
            {"Placement": pl(), "Group": links("Joints", "G", "L")},
        ),
        "Joints": ("Assembly::JointGroup", {"Group": links("Ground", "J1")}),
        "Ground": ("App::FeaturePython", {"ObjectToGround": '<Link value="G"/>'}),
        "G": ("Part::Feature", {"Label": '<String value="g"/>', "Placement": pl()}),
        "L": (
            "App::Link",
            {
                "Label": '<String value="l"/>',
                "Placement": pl(10.0),
                "LinkedObject": '<XLink file="mid.FCStd" name="M"/>',
            },
        ),
        "J1": ("App::FeaturePython", joint(1, "Pin", "L.Pad.Edge1", pl(), "G.Edge1", pl(10.0))),
    }
    write_fcstd(tmp_path / "top.FCStd", objects)
    import_freecad(tmp_path / "top.FCStd", tmp_path / "model")
    mech = cad2sim.load(tmp_path / "model")
    assert mech.coordinates == ["q_1_2"]
    np.testing.assert_allclose(mech.fk([0.5])["F_1_2_2"][:3, 3], [0.010, 0, 0], atol=1e-12)
