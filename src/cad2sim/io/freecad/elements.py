"""Joint frames from the geometry of FreeCAD shapes, for pins that have no LCS of their own.

A frame path ending in an element names a vertex, edge or face of a stored shape, numbered as
FreeCAD numbers them: ``<link>#<object>#Edge12`` (``<link>#Edge12`` when the part has one solid,
``Parent Assembly#Sketch#Vertex3`` for a master sketch).  A circular edge gives its centre and
axis, the most natural way to name a pin in CAD; a cylindrical face gives its axis only (the
origin slides along it to its partner's, see :func:`cad2sim.io.cad.source.read_cad`); a vertex
(of a sketch, a datum point, a solid) gives a point with the axes of the object holding it, so
a pin in a planar sketch is about the sketch's normal.  Needs OpenCASCADE (``cad2sim[cad]``);
results are kept in the shape cache, so a second load does not read the shapes again.
"""

from __future__ import annotations

import re
from functools import partial

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array, from_rt, invert
from cad2sim.io.cad import shape_cache
from cad2sim.io.cad.occ import element_geometry, ocp_available, sub_shape
from cad2sim.io.freecad.document import FcDocument
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import read_brep

ELEMENT = re.compile(r"(Vertex|Edge|Face)([1-9][0-9]{0,6})")
INSTALL = "pip install 'cad2sim[cad]'"


def is_element(path: str) -> bool:
    """Does the frame path end in a vertex, edge or face rather than a coordinate system?"""
    return ELEMENT.fullmatch(path.rpartition("#")[2]) is not None


def element_frame(assembly: FcAssembly, path: str) -> tuple[Array, bool]:
    """The frame (mm, the assembly's frame) an element path names, and whether only its axis
    is fixed (a cylindrical face: the origin may slide along z)."""
    owner, *objects, element = path.split("#")
    document, root, T_root = assembly.owner(owner, path)
    if len(objects) > 1:
        raise _error(document, path, "expected '<part>#<object>#<element>'")
    name = objects[0] if objects else _only_solid(document, root, path)
    entry = shape_cache.key(
        "element",
        shape_cache.file_digest(assembly.path),
        shape_cache.file_digest(document.path),
        np.round(T_root, 12).tolist(),
        name,
        element,
    )
    value = shape_cache.cached_json(entry, partial(_local_frame, document, root, name, element))
    if isinstance(value, str):
        raise _error(document, path, value)
    assert isinstance(value, dict)
    return T_root @ np.array(value["pose"]), bool(value["along"])


def _local_frame(
    document: FcDocument, root: str | None, name: str, element: str
) -> dict[str, object] | str:
    """The element's frame relative to ``root`` (mm), or what is wrong."""
    obj = document.objects.get(name)
    if obj is None:
        return f"no object {shown(name)} in {document.path.name}"
    if not obj.shape:
        return f"{shown(name)} is a {obj.type}, which stores no shape"
    if not ocp_available():
        return f"reading {element} needs OpenCASCADE: {INSTALL}"
    try:
        T = _shape_frame(document, root, name)
    except ModelError as error:
        return error.problems[0].message
    shape = read_brep(document, obj.shape)
    if shape is None:
        return f"the shape of {shown(name)} is not stored in {document.path.name}"
    match = ELEMENT.fullmatch(element)
    assert match is not None
    kind, index = match.group(1), int(match.group(2))
    sub, count = sub_shape(shape, kind, index)
    if sub is None:
        plural = {"Vertex": "vertices", "Edge": "edges", "Face": "faces"}[kind]
        return f"{shown(name)} has {count} {plural if count != 1 else kind.lower()}, no {element}"
    geometry = element_geometry(sub)
    if geometry.kind == "vertex":
        assert geometry.point is not None
        own = T @ (obj.placement if obj.placement is not None else np.eye(4))
        pose = from_rt(own[:3, :3], T[:3, :3] @ geometry.point + T[:3, 3])
        return {"pose": pose.tolist(), "along": False}
    if geometry.kind not in ("circle", "cylinder"):
        return (
            f"{element} of {shown(name)} is a {geometry.kind}: expected a circular edge, a "
            f"cylindrical face or a vertex"
        )
    assert geometry.z is not None and geometry.x is not None and geometry.point is not None
    origin = geometry.point + geometry.z * (sum(geometry.extent) / 2)
    R = np.column_stack([geometry.x, np.cross(geometry.z, geometry.x), geometry.z])
    pose = T @ from_rt(R, origin)
    return {"pose": pose.tolist(), "along": geometry.kind == "cylinder"}


def _shape_frame(document: FcDocument, root: str | None, name: str) -> Array:
    """The frame a stored shape's coordinates are in, relative to ``root``: a shape carries its
    object's placement, so its coordinates are its container's (the root's parent's when the
    object is the root, e.g. a linked Body)."""
    obj = document.objects[name]
    if name == root:
        return invert(obj.placement) if obj.placement is not None else np.eye(4)
    container = document.container.get(name)
    if container is None:
        if root is not None:
            raise document.error(name, f"is not inside {root}")
        return np.eye(4)
    return np.eye(4) if container == root else document.local(container, root)


def _only_solid(document: FcDocument, root: str | None, path: str) -> str:
    """The one solid of a part, for ``<link>#Edge12`` without an object."""
    if root is not None and document.objects[root].solid:
        return root
    members = document.objects[root].group if root is not None else list(document.objects)
    solids = [n for n in members if n in document.objects and document.objects[n].solid]
    if len(solids) != 1:
        raise _error(
            document,
            path,
            f"name the object holding the element, '<part>#<object>#<element>': the part has "
            f"{len(solids)} solids{' (' + ', '.join(solids) + ')' if solids else ''}",
        )
    return solids[0]


def _error(document: FcDocument, path: str, message: str) -> ModelError:
    return ModelError([Problem(document.path.name, "", f"{shown(path)}: {message}")])
