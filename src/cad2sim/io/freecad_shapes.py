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

from cad2sim.io.freecad import LINK_TYPE, FcAssembly, FcDocument, FcObject
from cad2sim.transforms import Array

DEFLECTION = 0.05  # mm: tessellation's largest distance from the true surface
SOLID_TYPES = ("PartDesign::Body", "Part::Feature", "Part::FeaturePython")


def ocp_available() -> bool:
    return importlib.util.find_spec("OCP") is not None


def link_mesh(assembly: FcAssembly, link: FcObject) -> trimesh.Trimesh | None:
    """The shapes a link places, as one mesh in the assembly's frame (mm)."""
    document, root = assembly.linked(link)
    meshes = _meshes(assembly, document, root, assembly.stored(link))
    return trimesh.util.concatenate(meshes) if meshes else None


def _meshes(
    assembly: FcAssembly, document: FcDocument, root: str, T_world_root: Array
) -> list[trimesh.Trimesh]:
    """Meshes of the solids that make up ``root``, through links into other documents (a part
    may itself be an assembly).  A Body's stored shape carries the Body's placement; a feature's
    is relative to its container; a link places its own root."""
    obj = document.objects[root]
    if obj.type == "PartDesign::Body":
        inverse = np.linalg.inv(obj.placement) if obj.placement is not None else np.eye(4)
        return _mesh(document, obj.shape, T_world_root @ inverse)
    out = []
    for name in obj.group:
        child = document.objects.get(name)
        if child is None:
            continue
        if child.type in SOLID_TYPES and child.shape:
            out += _mesh(document, child.shape, T_world_root)
        elif child.type == LINK_TYPE and child.linked is not None:
            linked, linked_root = assembly.linked_from(document, child)
            placement = child.placement if child.placement is not None else np.eye(4)
            out += _meshes(assembly, linked, linked_root, T_world_root @ placement)
    return out


def _mesh(document: FcDocument, shape: str | None, T: Array) -> list[trimesh.Trimesh]:
    triangles = _tessellate(document, shape) if shape else None
    if triangles is None:
        return []
    mesh = trimesh.Trimesh(*triangles, process=True)
    mesh.apply_transform(T)
    return [mesh]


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
