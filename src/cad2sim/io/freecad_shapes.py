"""Shapes of FreeCAD parts: the BRep files stored in an .FCStd, tessellated with OpenCASCADE.

OpenCASCADE comes from the ``cad2sim[cad]`` extra (cadquery-ocp, large); without it the rest of
the FreeCAD reader works and only meshes are skipped.
"""

from __future__ import annotations

import importlib.util
import tempfile
import zipfile
from pathlib import Path

import numpy as np
import trimesh

from cad2sim.io.freecad import FcAssembly, FcDocument, FcObject
from cad2sim.transforms import Array

DEFLECTION = 0.05  # mm: tessellation's largest distance from the true surface
SOLID_TYPES = ("PartDesign::Body", "Part::Feature")


def ocp_available() -> bool:
    return importlib.util.find_spec("OCP") is not None


def link_mesh(assembly: FcAssembly, link: FcObject) -> trimesh.Trimesh | None:
    """The shapes a link places, as one mesh in the assembly's frame (mm)."""
    document, root = assembly.linked(link)
    placed = assembly.stored(link)
    meshes = []
    for obj, T_root_shape in _solids(document, root):
        triangles = _tessellate(document, obj.shape)
        if triangles is not None:
            mesh = trimesh.Trimesh(*triangles, process=True)
            mesh.apply_transform(placed @ T_root_shape)
            meshes.append(mesh)
    return trimesh.util.concatenate(meshes) if meshes else None


def _solids(document: FcDocument, root: str) -> list[tuple[FcObject, Array]]:
    """The objects whose shapes make up ``root``, and how each stored shape sits in it: a Body's
    shape carries the Body's placement, a feature's is relative to its container."""
    obj = document.objects[root]
    if obj.type == "PartDesign::Body" and obj.shape:
        return [(obj, np.linalg.inv(obj.placement) if obj.placement is not None else np.eye(4))]
    out = []
    for name in obj.group:
        child = document.objects.get(name)
        if child is None or child.type not in SOLID_TYPES or not child.shape:
            continue
        out.append((child, np.eye(4)))  # stored relative to the part, which the link places
    return out


def _tessellate(document: FcDocument, shape_file: str) -> tuple[Array, Array] | None:
    from OCP.BRep import BRep_Builder, BRep_Tool
    from OCP.BRepMesh import BRepMesh_IncrementalMesh
    from OCP.BRepTools import BRepTools
    from OCP.TopAbs import TopAbs_FACE, TopAbs_REVERSED
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopLoc import TopLoc_Location
    from OCP.TopoDS import TopoDS, TopoDS_Shape

    with zipfile.ZipFile(document.path) as archive, tempfile.TemporaryDirectory() as tmp:
        if shape_file not in archive.namelist():
            return None
        path = Path(tmp) / "shape.brp"
        path.write_bytes(archive.read(shape_file))
        shape = TopoDS_Shape()
        BRepTools.Read_s(shape, str(path), BRep_Builder())
    if shape.IsNull():
        return None
    BRepMesh_IncrementalMesh(shape, DEFLECTION, False, 0.5, True)
    vertices, faces = [], []
    explorer = TopExp_Explorer(shape, TopAbs_FACE)
    while explorer.More():
        face = TopoDS.Face(explorer.Current())
        location = TopLoc_Location()
        triangulation = BRep_Tool.Triangulation_s(face, location)
        if triangulation is not None:
            transform = location.Transformation()
            offset = len(vertices)
            for k in range(1, triangulation.NbNodes() + 1):
                point = triangulation.Node(k).Transformed(transform)
                vertices.append((point.X(), point.Y(), point.Z()))
            reversed_face = face.Orientation() == TopAbs_REVERSED
            for k in range(1, triangulation.NbTriangles() + 1):
                a, b, c = triangulation.Triangle(k).Get()
                faces.append(
                    (offset + a - 1, offset + c - 1, offset + b - 1)
                    if reversed_face
                    else (offset + a - 1, offset + b - 1, offset + c - 1)
                )
        explorer.Next()
    if not faces:
        return None
    return np.array(vertices), np.array(faces)
