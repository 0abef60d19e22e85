"""OpenCASCADE helpers shared by the CAD readers: tessellation, exact mass properties, moving
shapes.  OpenCASCADE (cadquery-ocp) is the ``cad2sim[cad]`` extra; these import it when called."""

from __future__ import annotations

import contextlib
import importlib.util
import os
import signal
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from cad2sim.ground.transforms import Array

DEFLECTION = 0.05  # mm: tessellation's largest distance from the true surface


@contextlib.contextmanager
def silenced() -> Iterator[None]:
    """OpenCASCADE's messages (coloured, with escape codes) written at the C level to stdout and
    stderr are swallowed while the block runs: what a file says must not reach the terminal."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with open(os.devnull, "wb") as null:
        os.dup2(null.fileno(), 1)
        os.dup2(null.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            for fd in saved:
                os.close(fd)


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """A long OpenCASCADE call (reading a STEP file of 100 000 parts takes minutes inside one C
    function, where no Python signal handler can run) ends at once on SIGTERM: the default
    action is restored for the block, in the main thread, while cad2sim has no staging folder
    to clean up (else the handler waits for the call and cleans up)."""
    from cad2sim.ground import staging

    if threading.current_thread() is not threading.main_thread() or staging.busy():
        yield
        return
    previous = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def ocp_available() -> bool:
    return importlib.util.find_spec("OCP") is not None


def mass_properties(shape: object, density: float) -> tuple[float, Array, Array]:
    """Mass (kg), COM (mm) and inertia about the COM (kg mm^2) of a shape's solids, density in
    kg/m^3: exact integrals over the B-rep, not over a tessellation."""
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(shape, props)
    rho = density * 1e-9  # kg/mm^3
    centre = props.CentreOfMass()
    matrix = props.MatrixOfInertia()
    inertia = np.array([[matrix.Value(i, j) for j in (1, 2, 3)] for i in (1, 2, 3)])
    return props.Mass() * rho, np.array([centre.X(), centre.Y(), centre.Z()]), inertia * rho


def tessellate(shape: object) -> tuple[Array, Array] | None:
    """Vertices (mm) and triangles of a shape."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS

    BRepMesh_IncrementalMesh(shape, DEFLECTION, False, 0.5, True)
    vertices: list[tuple[float, float, float]] = []
    faces: list[tuple[int, int, int]] = []
    explorer = TopExp_Explorer(shape, TopAbs_FACE)
    while explorer.More():
        face = TopoDS.Face(explorer.Current())
        location = TopLoc_Location()
        triangulation = BRep_Tool.Triangulation_s(face, location)
        if triangulation is not None:
            transform = location.Transformation()
            offset = len(vertices)
            for k in range(1, triangulation.NbNodes() + 1):
                p = triangulation.Node(k).Transformed(transform)
                vertices.append((p.X(), p.Y(), p.Z()))
            flip = face.Orientation() == TopAbs_REVERSED
            for k in range(1, triangulation.NbTriangles() + 1):
                a, b, c = triangulation.Triangle(k).Get()
                faces.append(
                    (offset + a - 1, offset + c - 1, offset + b - 1)
                    if flip
                    else (offset + a - 1, offset + b - 1, offset + c - 1)
                )
        explorer.Next()
    return (np.array(vertices), np.array(faces)) if faces else None


def moved(shape: object, T: Array) -> object:
    from OCP.gp import gp_Trsf
    from OCP.TopLoc import TopLoc_Location

    transform = gp_Trsf()
    transform.SetValues(*T[:3].ravel())
    return shape.Moved(TopLoc_Location(transform))  # type: ignore[attr-defined]


SUB_SHAPE_KINDS = ("Vertex", "Edge", "Face")


def sub_shape(shape: object, kind: str, index: int) -> tuple[object | None, int]:
    """The ``index``-th (1-based) vertex, edge or face of a shape as FreeCAD numbers them
    (``Edge12``: the order of OpenCASCADE's TopExp::MapShapes), and how many there are."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE, TopAbs_VERTEX
    from OCP.TopExp import TopExp

    try:  # OCP 7.8+
        from OCP.collections import IndexedMap_TopoDS_Shape_TopTools_ShapeMapHasher as ShapeMap
    except ImportError:  # OCP 7.7
        from OCP.TopTools import TopTools_IndexedMapOfShape as ShapeMap

    kinds = dict(zip(SUB_SHAPE_KINDS, (TopAbs_VERTEX, TopAbs_EDGE, TopAbs_FACE), strict=True))
    found = ShapeMap()
    TopExp.MapShapes_s(shape, kinds[kind], found)
    count = found.Extent()
    return (found.FindKey(index) if 1 <= index <= count else None), count


@dataclass(frozen=True)
class Element:
    """The geometry of a vertex, circular edge or cylindrical face (mm): a point, and for
    circles and cylinders their axis (``z``), reference direction (``x``) and, for a cylinder,
    the extent along the axis.  ``kind`` names what it is when it is none of these."""

    kind: str  # "vertex", "circle", "cylinder", or e.g. "line edge"
    point: Array | None = None
    z: Array | None = None
    x: Array | None = None
    extent: tuple[float, float] = (0.0, 0.0)


def element_geometry(sub: object) -> Element:
    """What a sub-shape from :func:`sub_shape` is, with its position where it has one."""
    from OCP.BRep import BRep_Tool
    from OCP.BRepAdaptor import BRepAdaptor_Curve, BRepAdaptor_Surface
    from OCP.BRepTools import BRepTools
    from OCP.GeomAbs import GeomAbs_Circle, GeomAbs_Cylinder
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_VERTEX
    from OCP.TopoDS import TopoDS

    def vector(v: object) -> Array:
        return np.array([v.X(), v.Y(), v.Z()])  # type: ignore[attr-defined]

    kind = sub.ShapeType()  # type: ignore[attr-defined]
    if kind == TopAbs_VERTEX:
        return Element("vertex", vector(BRep_Tool.Pnt_s(TopoDS.Vertex(sub))))
    if kind == TopAbs_EDGE:
        curve = BRepAdaptor_Curve(TopoDS.Edge(sub))
        if curve.GetType() != GeomAbs_Circle:
            return Element(f"{_type_name(curve.GetType())} edge")
        position = curve.Circle().Position()
        return Element(
            "circle",
            vector(position.Location()),
            vector(position.Direction()),
            vector(position.XDirection()),
        )
    face = TopoDS.Face(sub)
    surface = BRepAdaptor_Surface(face)
    if surface.GetType() != GeomAbs_Cylinder:
        return Element(f"{_type_name(surface.GetType())} face")
    position = surface.Cylinder().Position()
    _, _, v_min, v_max = BRepTools.UVBounds_s(face)  # v runs along the axis, in mm
    return Element(
        "cylinder",
        vector(position.Location()),
        vector(position.Direction()),
        vector(position.XDirection()),
        (v_min, v_max),
    )


def _type_name(value: object) -> str:
    """``GeomAbs_BSplineCurve`` -> ``bspline``."""
    name = str(getattr(value, "name", value))
    for part in ("GeomAbs_", "Curve", "Surface"):
        name = name.replace(part, "")
    return name.lower()


def axes_through(shapes: list[object], point: Array, tolerance: float = 1e-4) -> list[Array]:
    """Directions (unit, sign made canonical) of the circular edges and cylindrical faces of
    the shapes whose axis passes within ``tolerance`` mm of ``point``: the pins and holes
    there.  Each direction once."""
    from OCP.TopAbs import TopAbs_EDGE, TopAbs_FACE
    from OCP.TopExp import TopExp_Explorer

    out: list[Array] = []
    for shape in shapes:
        for kind in (TopAbs_EDGE, TopAbs_FACE):
            explorer = TopExp_Explorer(shape, kind)
            while explorer.More():
                geometry = element_geometry(explorer.Current())
                explorer.Next()
                if geometry.z is None or geometry.point is None:
                    continue
                offset = point - geometry.point
                if np.linalg.norm(np.cross(offset, geometry.z)) > tolerance:
                    continue
                z = geometry.z / np.linalg.norm(geometry.z)
                z = -z if z[np.argmax(np.abs(z) > 1e-12)] < 0 else z
                if not any(abs(z @ known) > 1 - 1e-9 for known in out):
                    out.append(z)
    return out
