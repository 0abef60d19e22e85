"""Shapes of FreeCAD parts: the BRep files stored in an .FCStd, read with OpenCASCADE.

OpenCASCADE comes from the ``cad2sim[cad]`` extra (cadquery-ocp, large); without it the rest of
the FreeCAD reader works and only shapes are skipped.
"""

from __future__ import annotations

import tempfile
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.transforms import Array
from cad2sim.io.cad.occ import moved, ocp_available, silenced, tessellate
from cad2sim.io.cad.shape_cache import file_digest
from cad2sim.io.freecad.document import (
    LINK_TYPE,
    MAX_SHAPE,
    FcDocument,
    FcObject,
    open_archive,
    read_member,
)
from cad2sim.io.freecad.links import FcAssembly

if TYPE_CHECKING:
    import trimesh

__all__ = [
    "component_contents",
    "component_mesh",
    "link_contents",
    "link_fingerprint",
    "link_mesh",
    "link_shapes",
    "ocp_available",
    "shapes_mesh",
]


def link_fingerprint(assembly: FcAssembly, link: FcObject) -> list[object]:
    """What a link's solids depend on: each stored shape's document digest, its name in the
    document, and where it sits (read from Document.xml alone, no OpenCASCADE)."""
    missing = assembly.missing_file(assembly.document, link)
    if missing is not None:
        return ["missing", missing.message]
    document, root = assembly.linked(link)
    return [
        [file_digest(doc.path), file, np.round(T, 12).tolist()]
        for (doc, file), T in _stored(assembly, document, root, assembly.stored(link))
    ]


def link_contents(assembly: FcAssembly, link: FcObject) -> str:
    """What the part a link places holds, when it holds no solids: "holds no solids, only 8
    sketches, 5 coordinate systems", or that its file is missing."""
    missing = assembly.missing_file(assembly.document, link)
    if missing is not None:
        return missing.message
    document, root = assembly.linked(link)
    kinds = Counter(
        document.objects[n].type for n in document.objects[root].group if n in document.objects
    )
    listed = ", ".join(
        f"{count} {KINDS.get(kind, (kind, kind))[count != 1]}"
        for kind, count in kinds.most_common()
    )
    return f"holds no solids{', only ' + listed if listed else ''}"


KINDS = {  # FreeCAD type -> (one, several)
    "Sketcher::SketchObject": ("sketch", "sketches"),
    "PartDesign::CoordinateSystem": ("coordinate system", "coordinate systems"),
    "PartDesign::Point": ("datum point", "datum points"),
    "PartDesign::Line": ("datum line", "datum lines"),
    "PartDesign::Plane": ("datum plane", "datum planes"),
    "App::DocumentObjectGroup": ("group", "groups"),
    "Spreadsheet::Sheet": ("spreadsheet", "spreadsheets"),
}


def link_mesh(
    assembly: FcAssembly, link: FcObject, through_links: bool = True
) -> trimesh.Trimesh | None:
    """The shapes a link places, as one mesh in the assembly's frame (mm); without those of
    the links inside it when not ``through_links`` (a sub-assembly whose parts are links of
    their own)."""
    return shapes_mesh(link_shapes(assembly, link, through_links))


def shapes_mesh(shapes: list[object]) -> trimesh.Trimesh | None:
    """OpenCASCADE shapes tessellated into one mesh, or None when none has a surface."""
    import trimesh

    meshes = []
    for shape in shapes:
        triangles = tessellate(shape)
        if triangles is not None:
            meshes.append(trimesh.Trimesh(*triangles, process=True))
    return cast(trimesh.Trimesh, trimesh.util.concatenate(meshes)) if meshes else None


def component_shapes(assembly: FcAssembly, name: str) -> list[object]:
    """The solids of a component of a FreeCAD 1.0 Assembly (an App::Link, or a Part::Feature
    or Body placed in the assembly itself), moved into the document's frame (mm)."""
    out = []
    for (doc, file), T in _component_stored(assembly, name):
        shape = read_brep(doc, file)
        if shape is not None:
            out.append(moved(shape, T))
    return out


def component_fingerprint(assembly: FcAssembly, name: str) -> list[object]:
    """What a component's solids depend on (as :func:`link_fingerprint`)."""
    return [
        [file_digest(doc.path), file, np.round(T, 12).tolist()]
        for (doc, file), T in _component_stored(assembly, name)
    ]


def component_contents(assembly: FcAssembly, name: str) -> str:
    """Why a component has no solids: its file is missing, or it holds none."""
    obj = assembly.document.objects[name]
    missing = assembly.missing_file(assembly.document, obj) if obj.type == LINK_TYPE else None
    return missing.message if missing is not None else "holds no solids"


def component_mesh(assembly: FcAssembly, name: str) -> trimesh.Trimesh | None:
    """A component's solids as one mesh in the document's frame (mm)."""
    return shapes_mesh(component_shapes(assembly, name))


def _component_stored(
    assembly: FcAssembly, name: str
) -> list[tuple[tuple[FcDocument, str], Array]]:
    document = assembly.document
    obj = document.objects[name]
    if obj.type == LINK_TYPE:
        if assembly.missing_file(document, obj) is not None:
            return []
        linked, root = assembly.linked_from(document, obj)
        return _stored(assembly, linked, root, document.local(name))
    return _stored(assembly, document, name, document.local(name))


def link_shapes(assembly: FcAssembly, link: FcObject, through_links: bool = True) -> list[object]:
    """The solids a link places, as OpenCASCADE shapes moved into the assembly's frame (mm);
    none when its file is missing."""
    if assembly.missing_file(assembly.document, link) is not None:
        return []
    document, root = assembly.linked(link)
    out = []
    stored = _stored(assembly, document, root, assembly.stored(link), through_links=through_links)
    for (doc, file), T in stored:
        shape = read_brep(doc, file)
        if shape is not None:
            out.append(moved(shape, T))
    return out


def loose_solids(assembly: FcAssembly) -> dict[str, list[object]]:
    """Solids placed in the assembly itself (beside its links, not through one), moved into
    its frame (mm), by the link the solid is attached to (its attachment support names the
    link) or ``""`` for the assembly itself."""
    links = {link.name for link in assembly.links}
    document = assembly.document
    roots = {document.container.get(name) for name in links} - {None}
    out: dict[str, list[object]] = {}
    for root in sorted(r for r in roots if r is not None):
        for name in document.objects[root].group:
            child = document.objects.get(name)
            if child is None or not child.solid or child.visible is False or not child.shape:
                continue
            owner = next((target for target, _ in child.support if target in links), "")
            shape = read_brep(document, child.shape)
            if shape is not None:
                out.setdefault(owner, []).append(moved(shape, document.local(root)))
    return out


def _stored(
    assembly: FcAssembly,
    document: FcDocument,
    root: str,
    T_world_root: Array,
    inside: tuple[tuple[Path, str], ...] = (),
    through_links: bool = True,
) -> list[tuple[tuple[FcDocument, str], Array]]:
    """The stored shapes that make up ``root`` and where each sits, through links into other
    documents (a part may itself be an assembly).  A Body's stored shape carries the Body's
    placement; a feature's is relative to its container; a link places its own root.  Links
    that place each other in a circle are refused."""
    here = (document.path.resolve(), root)
    if here in inside:
        loop = " -> ".join(f"{path.name}#{name}" for path, name in (*inside, here))
        raise ModelError(
            [Problem(document.path.name, f"object {root}", f"links form a cycle: {loop}")]
        )
    inside = (*inside, here)
    obj = document.objects[root]
    if obj.type == "PartDesign::Body" or obj.solid:  # a link shows it, hidden or not
        inverse = np.linalg.inv(obj.placement) if obj.placement is not None else np.eye(4)
        return [((document, obj.shape), T_world_root @ inverse)] if obj.shape else []
    out = []
    for name in obj.group:
        child = document.objects.get(name)
        if child is None:
            continue
        if child.solid and child.shape and child.visible is not False:
            # hidden solids are not shown (those a Fuse or Cut consumed, for one)
            out.append(((document, child.shape), T_world_root))
        elif (
            through_links
            and child.type == LINK_TYPE
            and child.linked is not None
            and assembly.missing_file(document, child) is None  # warned about when opened
        ):
            linked, linked_root = assembly.linked_from(document, child)
            placement = child.placement if child.placement is not None else np.eye(4)
            out += _stored(assembly, linked, linked_root, T_world_root @ placement, inside)
    return out


def read_brep(document: FcDocument, shape_file: str) -> object | None:
    """A BRep file stored in the .FCStd, as an OpenCASCADE shape."""
    from OCP.BRep import BRep_Builder
    from OCP.BRepTools import BRepTools
    from OCP.TopoDS import TopoDS_Shape

    with open_archive(document.path) as archive, tempfile.TemporaryDirectory() as tmp:
        if shape_file not in archive.namelist():
            return None
        path = Path(tmp) / "shape.brp"
        path.write_bytes(read_member(archive, shape_file, document.path.name, MAX_SHAPE))
        shape = TopoDS_Shape()
        with silenced():  # "File was not written with this version of the topology", coloured
            BRepTools.Read_s(shape, str(path), BRep_Builder())
    return None if shape.IsNull() else shape
