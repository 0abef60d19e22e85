"""Read FreeCAD documents (.FCStd) without FreeCAD: objects, their placements and properties.

An .FCStd is a zip holding ``Document.xml``.  Objects carry a ``Placement`` (mm, quaternion
Q0..Q3 = x, y, z, w) relative to the container whose ``Group`` lists them (Part, Body), and the
properties the readers use: an App::Link's target, Assembly4's attachment (also from the
``constr_<link>`` objects of Assembly4 before 0.7), expressions, attachment supports,
visibility.  Poses here are 4x4 in mm, in the document's frame; links across documents are
:mod:`cad2sim.io.freecad.links`.
"""

from __future__ import annotations

import contextlib
import math
import xml.etree.ElementTree as ET
import zipfile
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import shown, shown_name
from cad2sim.ground.transforms import Array, from_rt, quat_to_matrix

PARENT_ASSEMBLY = "Parent Assembly"
LCS_TYPE = "PartDesign::CoordinateSystem"
LINK_TYPE = "App::Link"


@dataclass
class FcObject:
    name: str
    type: str
    label: str
    placement: Array | None  # relative to its container, mm
    group: list[str] = field(default_factory=list)
    linked: tuple[str, str] | None = None  # (file, object) of an App::Link
    attached_to: str | None = None
    attached_by: str | None = None
    offset: Array | None = None  # AttachmentOffset
    offset_axis: Array | None = None  # its rotation axis as saved (kept when the angle is 0)
    shape: str | None = None  # the BRep file in the zip
    visible: bool | None = None  # as saved (FreeCAD 1.0 stores it); None when not stored
    expressions: dict[str, str] = field(default_factory=dict)  # property path -> expression
    rigid: bool | None = None  # an AssemblyLink's Rigid (a flexible one moves its parts)
    support: list[tuple[str, str]] = field(default_factory=list)  # attached to (object, element)

    @property
    def solid(self) -> bool:
        """Whether it is a solid: a Body or a Part workbench feature (Box, Extrusion, Fuse, ...)
        with a stored shape."""
        kind = self.type == "PartDesign::Body" or self.type.startswith("Part::")
        return kind and self.shape is not None


@dataclass
class FcDocument:
    path: Path
    objects: dict[str, FcObject]
    container: dict[str, str]  # object -> the container listing it in its Group
    # each object's property elements by name (the fields FcObject does not keep: joints')
    properties: dict[str, dict[str, ET.Element]] = field(default_factory=dict)

    def local(self, name: str, root: str | None = None) -> Array:
        """Pose of object ``name`` relative to container ``root`` (the document when None)."""
        T = np.eye(4)
        while name != root:
            obj = self._object(name)
            if obj.placement is not None:
                T = obj.placement @ T
            if name not in self.container:
                if root is not None:
                    raise self.error(name, f"is not inside {root}")
                break
            name = self.container[name]
        return T

    def lcs(self, root: str | None = None) -> list[str]:
        """The coordinate systems inside ``root`` (all of the document's when None)."""
        out = []
        for obj in self.objects.values():
            if obj.type != LCS_TYPE:
                continue
            container = self.container.get(obj.name)
            while container is not None and container != root:
                container = self.container.get(container)
            if root is None or container == root:
                out.append(obj.name)
        return out

    def _object(self, name: str) -> FcObject:
        if name not in self.objects:
            raise self.error(name, "no such object in the document")
        return self.objects[name]

    def error(self, name: str, message: str) -> ModelError:
        return ModelError([Problem(self.path.name, f"object {name}", message)])


MAX_MM = 1e9  # of a placement's offset: farther is a broken file (products would overflow)
MAX_DOCUMENT = 64 << 20  # bytes of Document.xml (the largest real ones are a few MB)
MAX_SHAPE = 512 << 20  # bytes of one stored BRep shape
MAX_RATIO = 200  # inflated / compressed size: XML and BRep text compress 5-20x, bombs 1000x


def read_member(archive: zipfile.ZipFile, name: str, label: str, limit: int) -> bytes:
    """A member of an .FCStd zip, refused (ModelError naming it) when it would inflate beyond
    ``limit`` bytes or by more than ``MAX_RATIO`` (a zip bomb).  zipfile never yields more than
    the size the member's header declares, so checking that size bounds the work."""
    info = archive.getinfo(name)
    ratio = info.file_size / max(info.compress_size, 1)
    if info.file_size > limit or (info.file_size > 1 << 20 and ratio > MAX_RATIO):
        raise ModelError(
            [
                Problem(
                    label,
                    name,
                    f"inflates to {info.file_size} bytes from {info.compress_size} (limit "
                    f"{limit} bytes, ratio {MAX_RATIO}): refused as a zip bomb",
                )
            ]
        )
    return archive.read(info)


@contextlib.contextmanager
def open_archive(path: Path) -> Iterator[zipfile.ZipFile]:
    """An .FCStd opened as a zip: a regular file only (never a FIFO or a device), whose members
    are named once each (a second ``Document.xml`` would be read by one tool and not another).

    Raises:
        ModelError: the file is missing, not a regular file, not a zip, or has duplicate members.
    """
    label = path.name
    try:
        handle = files.open_regular(path)
    except files.UnreadableFileError as error:
        raise ModelError([Problem(label, "", str(error))]) from None
    with handle:
        try:
            archive = zipfile.ZipFile(handle)
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError) as error:
            raise ModelError(
                [
                    Problem(
                        label,
                        "",
                        f"is not a zip archive ({shown(str(error))}): not a FreeCAD file",
                    )
                ]
            ) from None
        with archive:
            names = archive.namelist()
            twice = (
                sorted({n for n in names if names.count(n) > 1})
                if len(set(names)) < len(names)
                else []
            )
            if twice:
                raise ModelError(
                    [
                        Problem(
                            label,
                            "",
                            f"holds {', '.join(shown_name(n) for n in twice[:5])} more than once:"
                            " refused, as tools would disagree on which one is the document",
                        )
                    ]
                )
            yield archive


def document_root(archive: zipfile.ZipFile, label: str) -> ET.Element:
    """The parsed ``Document.xml`` of an opened .FCStd."""
    if "Document.xml" not in archive.namelist():
        raise ModelError([Problem(label, "", "holds no Document.xml: not a FreeCAD file")])
    try:
        return ET.fromstring(read_member(archive, "Document.xml", label, MAX_DOCUMENT))
    except (zipfile.BadZipFile, zlib.error, EOFError) as error:
        raise ModelError(
            [Problem(label, "", f"is not a zip archive ({shown(str(error))}): not a FreeCAD file")]
        ) from None
    except ET.ParseError as error:
        raise ModelError([Problem(label, "Document.xml", f"malformed XML: {error}")]) from None


def read_document(path: Path) -> FcDocument:
    """Parse an .FCStd file's Document.xml."""
    label = path.name
    with open_archive(path) as archive:
        root = document_root(archive, label)
    types = {o.get("name"): o.get("type") for o in root.iter("Object") if o.get("type")}
    objects: dict[str, FcObject] = {}
    container: dict[str, str] = {}
    constraints: list[tuple[str, FcObject]] = []  # old Assembly4: (link name, its constr_ object)
    data = root.find("ObjectData")
    raw: dict[str, dict[str, ET.Element]] = {}
    for node in data if data is not None else []:
        name = node.get("name", "")
        properties = {p.get("name", ""): p for p in node.iter("Property")}
        raw[name] = properties
        obj = FcObject(
            name,
            types.get(name) or "",
            _string(properties.get("Label")) or name,
            read_placement(properties.get("Placement"), label, name),
        )
        group = properties.get("Group")
        if group is not None:
            obj.group = [link.get("value", "") for link in group.iter("Link")]
        linked = properties.get("LinkedObject")
        if linked is not None:
            xlink = linked.find("XLink")
            if xlink is not None:
                obj.linked = (xlink.get("file", ""), xlink.get("name", ""))
            else:
                link = linked.find("Link")
                if link is not None:
                    obj.linked = ("", link.get("value", ""))
        obj.attached_to = _string(properties.get("AttachedTo"))
        obj.attached_by = _string(properties.get("AttachedBy"))
        if _string(properties.get("ConstraintType")) == "AttachmentByLCS":
            # Assembly4 before 0.7: the attachment sits on a constr_<link> object
            lcs = _string(properties.get("AttachedToLCS")) or ""
            obj.attached_to = f"{obj.attached_to or PARENT_ASSEMBLY}#{lcs.lstrip('#')}"
            obj.attached_by = _string(properties.get("AttachedByLCS"))
            constraints.append((_string(properties.get("LinkName")) or "", obj))
        obj.offset = read_placement(properties.get("AttachmentOffset"), label, name)
        obj.offset_axis = _rotation_axis(properties.get("AttachmentOffset"))
        engine = properties.get("ExpressionEngine")
        for expression in engine.iter("Expression") if engine is not None else []:
            obj.expressions[expression.get("path", "").lstrip(".")] = expression.get(
                "expression", ""
            )
        support = properties.get("AttachmentSupport") or properties.get("Support")
        for item in support.iter("Link") if support is not None else []:
            obj.support.append((item.get("obj", ""), item.get("sub", "")))
        obj.rigid = boolean(properties.get("Rigid"), None)
        obj.visible = boolean(properties.get("Visibility"), None)
        shape = properties.get("Shape")
        part = shape.find("Part") if shape is not None else None
        if part is not None:
            obj.shape = part.get("file")
        objects[name] = obj
    for link, constraint in constraints:
        target = objects.get(link)
        if target is not None and target.type == LINK_TYPE and not target.attached_to:
            target.attached_to, target.attached_by = constraint.attached_to, constraint.attached_by
            target.offset, target.offset_axis = constraint.offset, constraint.offset_axis
            target.expressions.update(
                {k: v for k, v in constraint.expressions.items() if k.startswith("Attachment")}
            )
    for obj in objects.values():
        for child in obj.group:
            container.setdefault(child, obj.name)
    _check_containers(label, container)
    return FcDocument(path, objects, container, raw)


def _check_containers(label: str, container: dict[str, str]) -> None:
    """Groups must nest: a group that contains itself, directly or through others, is refused
    (every walk up the containers would never end)."""
    done: set[str] = set()
    for start in container:
        chain: list[str] = []
        name: str | None = start
        while name is not None and name not in done:
            if name in chain:
                loop = " -> ".join(chain[chain.index(name) :] + [name])
                raise ModelError(
                    [Problem(label, f"object {name}", f"groups contain each other: {shown(loop)}")]
                )
            chain.append(name)
            name = container.get(name)
        done.update(chain)


def boolean(node: ET.Element | None, default: bool | None) -> bool | None:
    """A PropertyBool's value, or ``default`` where it is not stored."""
    value = node.find("Bool") if node is not None else None
    return default if value is None else value.get("value") == "true"


def _string(node: ET.Element | None) -> str | None:
    if node is None:
        return None
    string = node.find("String")
    return None if string is None else string.get("value")


PLACEMENT_FIELDS = ("Px", "Py", "Pz", "Q0", "Q1", "Q2", "Q3")


def _rotation_axis(node: ET.Element | None) -> Array | None:
    """The rotation axis FreeCAD saves beside a placement's quaternion (Ox, Oy, Oz), which
    says the axis even at angle 0; None when absent or not a direction."""
    p = node.find("PropertyPlacement") if node is not None else None
    if p is None:
        return None
    try:
        axis = np.array([float(p.get(key, "nan")) for key in ("Ox", "Oy", "Oz")])
    except ValueError:
        return None
    norm = float(np.linalg.norm(axis))
    return axis / norm if math.isfinite(norm) and norm > 0 else None


def read_placement(node: ET.Element | None, label: str, name: str) -> Array | None:
    """A PropertyPlacement as a pose (mm); a missing, non-numeric or non-finite field, or a zero
    quaternion, is a ModelError naming the object and the field."""
    if node is None:
        return None
    p = node.find("PropertyPlacement")
    if p is None:
        return None
    values, bad = [], []
    for key in PLACEMENT_FIELDS:
        text = p.get(key)
        try:
            value = float(text) if text is not None else math.nan
        except ValueError:
            value = math.nan
        if not math.isfinite(value):
            bad.append(f"{key}={shown(text)}" if text is not None else f"{key} missing")
        values.append(value)
    x, y, z, w = values[3:]
    where = f"object {shown_name(name)} Placement"
    if not bad and not any(values[3:]):
        bad.append("Q0..Q3 are all 0 (no rotation)")
    if bad:
        raise ModelError([Problem(label, where, f"expected finite numbers: {', '.join(bad)}")])
    far = [f"P{k}={v:g}" for k, v in zip("xyz", values[:3], strict=True) if abs(v) > MAX_MM]
    if far:
        raise ModelError(
            [
                Problem(
                    label,
                    where,
                    f"{', '.join(far)} mm is farther than the {MAX_MM:g} mm (1000 km) a "
                    f"mechanism spans",
                )
            ]
        )
    return from_rt(quat_to_matrix([w, x, y, z]), values[:3])
