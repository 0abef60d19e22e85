"""Joint frames named by CAD geometry (circular edges, cylindrical faces, sketch vertices) on the
shared Assembly4 tutorial (tests/data/freecad-assembly4, CC0): the frames land where the CAD's
own coordinate systems say the pins are, and a model built from them moves as a pin does."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

import cad2sim
from cad2sim.io.freecad.elements import element_frame
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import ocp_available, read_brep

pytestmark = pytest.mark.skipif(not ocp_available(), reason="OpenCASCADE (cad2sim[cad]) missing")

TUTORIAL = Path(__file__).parent / "data" / "freecad-assembly4" / "Asm4_Tutorial2"
ASSEMBLY = TUTORIAL / "asm_tuto2.FCStd"


@pytest.fixture(scope="module")
def assembly() -> FcAssembly:
    return FcAssembly(ASSEMBLY)


def test_a_circular_edge_is_the_pin_the_lcs_marks(assembly):
    """The arm's pivot hole (Edge16 of its Body) is centred on the arm's LCS_pivot, which the
    designer placed on the pivot axis; the disk's bore on the assembly's LCS_disk axis."""
    pivot = assembly.resolve("arm001#LCS_pivot")
    pose, along = element_frame(assembly, "arm001#Edge16")
    assert not along
    np.testing.assert_allclose(pose[:3, 3], pivot[:3, 3], atol=1e-9)
    np.testing.assert_allclose(pose[:3, 2], pivot[:3, 2], atol=1e-12)
    disk_axis = assembly.resolve("Parent Assembly#LCS_disk")
    bore, _ = element_frame(assembly, "disk001#Body001#Edge2")
    assert np.linalg.norm(np.cross(bore[:3, 3] - disk_axis[:3, 3], disk_axis[:3, 2])) < 1e-9
    np.testing.assert_allclose(np.abs(bore[:3, 2] @ disk_axis[:3, 2]), 1.0, atol=1e-12)


def test_the_edge_frame_is_at_the_centre_of_points_on_the_circle(assembly):
    """An independent centre: the circumcentre of three points sampled on the edge."""
    from OCP.BRepAdaptor import BRepAdaptor_Curve
    from OCP.TopoDS import TopoDS

    from cad2sim.io.cad.occ import sub_shape

    document, _ = assembly.linked(next(o for o in assembly.links if o.name == "arm001"))
    body = document.objects["Body002"]
    edge, _ = sub_shape(read_brep(document, body.shape), "Edge", 14)
    curve = BRepAdaptor_Curve(TopoDS.Edge(edge))
    a, b = curve.FirstParameter(), curve.LastParameter()
    points = []
    for t in (a, (2 * a + b) / 3, (a + 2 * b) / 3):
        p = curve.Value(t)
        points.append([p.X(), p.Y(), p.Z()])
    p1, p2, p3 = np.array(points)
    u, v = p2 - p1, p3 - p1
    w = np.cross(u, v)
    centre = p1 + (np.cross(w, u) * (v @ v) + np.cross(v, w) * (u @ u)) / (2 * w @ w)
    # the Body's shape is in the arm part's frame: place it with the link's stored placement
    T = assembly.stored(next(o for o in assembly.links if o.name == "arm001"))
    expected = T[:3, :3] @ centre + T[:3, 3]
    pose, _ = element_frame(assembly, "arm001#Body002#Edge14")
    np.testing.assert_allclose(pose[:3, 3], expected, atol=1e-9)
    np.testing.assert_allclose(abs(pose[:3, 2] @ w / np.linalg.norm(w)), 1.0, atol=1e-12)


def test_a_master_sketch_vertex_is_a_pin_about_the_sketch_normal(assembly):
    """Sketch_master's end vertex is where LCS_arm puts the arm's pivot; the frame has the
    sketch's axes, so its z is the sketch normal (the assembly's z here)."""
    pose, along = element_frame(assembly, "Parent Assembly#Sketch_master#Vertex3")
    arm = assembly.resolve("Parent Assembly#LCS_arm")
    np.testing.assert_allclose(pose[:3, 3], arm[:3, 3], atol=1e-9)
    np.testing.assert_allclose(pose[:3, 2], [0, 0, 1], atol=1e-12)
    assert not along


def test_wrong_elements_are_refused_naming_what_was_found(assembly):
    cases = {
        "arm001#Edge1": "Edge1 of 'Body002' is a line edge",
        "arm001#Edge999": "'Body002' has 39 edges, no Edge999",
        "arm001#Face1": "is a plane face",
        "arm001#Nothing#Edge1": "no object 'Nothing'",
        "arm001#LCS_pivot#Vertex1": "'LCS_pivot' has 0 vertices, no Vertex1",
        "arm001#Sketch005#Vertex1#Edge2": "expected '<part>#<object>#<element>'",
        "nobody#Edge1": "is not a link of the assembly",
    }
    for path, message in cases.items():
        with pytest.raises(cad2sim.ModelError, match=message):
            element_frame(assembly, path)


PINNED = """\
name: tuto2_pins
units: {length: mm, angle: deg}
links: {1: base, 2: disk, 3: arm}
joints: {1-2: {type: revolute}, 1-3: {type: revolute}}
tree: [1-2, 1-3]
cad: {file: asm_tuto2.FCStd, parts: {base: [base001], disk: [disk001], arm: [arm001]}}
frames:
  F_1_2_1: "base001#Edge18"                 # the base's bore for the disk
  F_1_2_2: "disk001#Body001#Edge3"          # the disk's bore
  F_1_3_1: {cad: "base001#Face11", z: -z}   # the pivot pin's cylinder (its axis points down)
  F_1_3_3: "arm001#Edge16"                  # the arm's pivot hole
  F_2_nipple: "disk001#Body001#Edge9"       # the top of the disk's nipple
"""


def test_a_model_pinned_by_edges_and_faces_turns_about_them(tmp_path):
    folder = tmp_path / "tuto2"
    folder.mkdir()
    shutil.copy(ASSEMBLY, folder)
    (folder / "mechanism.yaml").write_text(PINNED)
    mech = cad2sim.load(folder)
    frame = mech.model.frame
    # the face's frame slid along its axis onto the arm's hole: the pair coincides
    np.testing.assert_allclose(frame["F_1_3_1"].pose[:3, 3], [0.2, 0, 0.01], atol=1e-12)
    nipple = frame["F_2_nipple"].pose[:3, 3]
    centre = frame["F_1_2_1"].pose[:3, 3]
    for degrees in (0.0, 40.0, -125.0):
        angle = np.radians(degrees)
        pose = mech.fk([angle, 0.3], frames=["F_2_nipple"])["F_2_nipple"]
        c, s = np.cos(angle), np.sin(angle)
        expected = centre + np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ (nipple - centre)
        np.testing.assert_allclose(pose[:3, 3], expected, atol=1e-12)
