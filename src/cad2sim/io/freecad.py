"""Read FreeCAD documents (.FCStd) without FreeCAD: objects, placements, Assembly4 links.

An .FCStd is a zip holding ``Document.xml``.  Objects carry a ``Placement`` (mm, quaternion
Q0..Q3 = x, y, z, w) relative to the container whose ``Group`` lists them (Part, Body).  An
Assembly4 ``App::Link`` places another document's root object (``LinkedObject``, a file path
relative to this one); it is attached by an LCS of its own (``AttachedBy``) to an LCS of its parent
(``AttachedTo``: ``Parent Assembly#LCS_x`` or ``<link>#LCS_y``), and FreeCAD stores the solved
placement ``parent LCS · AttachmentOffset · (child LCS)^-1``.  Poses here are 4x4 in mm, in the
assembly's frame.
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cad2sim.errors import ModelError, Problem
from cad2sim.text import shown, shown_name
from cad2sim.transforms import Array, from_rt, invert, quat_to_matrix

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


def read_document(path: Path) -> FcDocument:
    """Parse an .FCStd file's Document.xml."""
    label = path.name
    if not path.is_file():
        raise ModelError([Problem(label, "", "not found")])
    try:
        with zipfile.ZipFile(path) as archive:
            if "Document.xml" not in archive.namelist():
                raise ModelError([Problem(label, "", "holds no Document.xml: not a FreeCAD file")])
            root = ET.fromstring(read_member(archive, "Document.xml", label, MAX_DOCUMENT))
    except (zipfile.BadZipFile, zlib.error, EOFError) as error:
        raise ModelError(
            [Problem(label, "", f"is not a zip archive ({shown(str(error))}): not a FreeCAD file")]
        ) from None
    except ET.ParseError as error:
        raise ModelError([Problem(label, "Document.xml", f"malformed XML: {error}")]) from None
    types = {o.get("name"): o.get("type") for o in root.iter("Object") if o.get("type")}
    objects: dict[str, FcObject] = {}
    container: dict[str, str] = {}
    constraints: list[tuple[str, FcObject]] = []  # old Assembly4: (link name, its constr_ object)
    data = root.find("ObjectData")
    for node in data if data is not None else []:
        name = node.get("name", "")
        properties = {p.get("name"): p for p in node.iter("Property")}
        obj = FcObject(
            name,
            types.get(name) or "",
            _string(properties.get("Label")) or name,
            _placement(properties.get("Placement"), label, name),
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
        obj.offset = _placement(properties.get("AttachmentOffset"), label, name)
        obj.offset_axis = _rotation_axis(properties.get("AttachmentOffset"))
        engine = properties.get("ExpressionEngine")
        for expression in engine.iter("Expression") if engine is not None else []:
            obj.expressions[expression.get("path", "").lstrip(".")] = expression.get(
                "expression", ""
            )
        support = properties.get("AttachmentSupport") or properties.get("Support")
        for item in support.iter("Link") if support is not None else []:
            obj.support.append((item.get("obj", ""), item.get("sub", "")))
        rigid = properties.get("Rigid")
        flag = rigid.find("Bool") if rigid is not None else None
        if flag is not None:
            obj.rigid = flag.get("value") != "false"
        visibility = properties.get("Visibility")
        flag = visibility.find("Bool") if visibility is not None else None
        if flag is not None:
            obj.visible = flag.get("value") == "true"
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
    return FcDocument(path, objects, container)


class FcAssembly:
    """An Assembly4 assembly: its document, the documents its links bring in, and poses."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.document = read_document(self.path)
        self._documents: dict[Path, FcDocument] = {self.path.resolve(): self.document}
        self.warnings: list[str] = []  # linked files found under another case, or missing
        self.missing: dict[tuple[Path, str], Problem] = {}  # (document, file) -> what is wrong
        self._files_of = {self.path.resolve(): self._linked_files(self.document)}
        # the assembly's scope: the whole document here; a sub-assembly's root and pose in sub()
        self.root: str | None = None
        self.pose = np.eye(4)

    def sub(self, link: FcObject) -> FcAssembly:
        """The Assembly4 assembly a link places, as an assembly of its own, placed where the
        link is (it shares this one's documents, warnings and missing files)."""
        document, root = self.linked(link)
        scope = copy.copy(self)
        scope.document, scope.path, scope.root = document, document.path, root
        scope.pose = self.stored(link)
        return scope

    def is_assembly(self, link: FcObject) -> bool:
        """Whether a link places an Assembly4 assembly (parts attached by links)."""
        if self.missing_file(self.document, link) is not None:
            return False
        sub = self.sub(link)
        return any(o.attached_to for o in sub.links)

    def _linked_files(self, document: FcDocument) -> dict[str, Path]:
        """Every file the document's links name -> the file on disk: the exact name, else the
        one name in that folder that differs only in case (with a warning).  Missing files are
        kept in ``missing`` and warned about, all at once: frames do not need them (a link's
        own LCS is where its attachment puts it), so only what does need them fails, naming
        the file."""
        out: dict[str, Path] = {}
        files = {o.linked[0] for o in document.objects.values() if o.linked and o.linked[0]}
        for file in sorted(files):
            target = document.path.parent / file
            if target.is_file():
                out[file] = target
                continue
            folder = target.parent
            others = (
                [p for p in folder.iterdir() if p.name.lower() == target.name.lower()]
                if folder.is_dir()
                else []
            )
            if len(others) == 1 and others[0].is_file():
                out[file] = others[0]
                self.warnings.append(
                    f"{document.path.name} links to {file}, found as {others[0].name} (the "
                    f"case differs)"
                )
                continue
            users = [o.name for o in document.objects.values() if o.linked and o.linked[0] == file]
            problem = Problem(
                document.path.name,
                f"object {', '.join(users)}",
                f"links to {shown(file)}, which is missing (not beside {document.path.name})",
            )
            self.missing[(document.path.resolve(), file)] = problem
            self.warnings.append(f"{problem}: going on without its shapes and coordinate systems")
        return out

    def missing_file(self, document: FcDocument, link: FcObject) -> Problem | None:
        """Why the document a link inside ``document`` places cannot be read, if it cannot."""
        if link.linked is None or not link.linked[0]:
            return None
        key = document.path.resolve()
        if key not in self._files_of:
            self._files_of[key] = self._linked_files(document)
        return self.missing.get((key, link.linked[0]))

    @property
    def links(self) -> list[FcObject]:
        """The App::Links of the assembly (inside its root for a sub-assembly)."""
        return [
            o
            for o in self.document.objects.values()
            if o.type == LINK_TYPE and (self.root is None or self._inside(o.name, self.root))
        ]

    def _inside(self, name: str, root: str) -> bool:
        while name in self.document.container:
            name = self.document.container[name]
            if name == root:
                return True
        return False

    def linked(self, link: FcObject) -> tuple[FcDocument, str]:
        """The document and root object a link of the assembly places."""
        return self.linked_from(self.document, link)

    def linked_from(self, document: FcDocument, link: FcObject) -> tuple[FcDocument, str]:
        """The document and root object a link inside ``document`` places (paths are relative
        to the document holding the link)."""
        if link.linked is None:
            raise document.error(link.name, "is an App::Link without LinkedObject")
        file, name = link.linked
        if not file:
            return document, name
        problem = self.missing_file(document, link)
        if problem is not None:
            raise ModelError([problem])
        target = self._files_of[document.path.resolve()][file].resolve()
        if target not in self._documents:
            self._documents[target] = read_document(target)
        return self._documents[target], name

    def stored(self, link: FcObject) -> Array:
        """The link's placement as FreeCAD solved and stored it (in the assembly's frame)."""
        if link.placement is None:
            raise self.document.error(link.name, "has no Placement")
        return self.pose @ self.document.local(link.name, self.root)

    def recomputed(self, link: FcObject) -> Array:
        """The link's placement from its attachment: parent LCS · offset · (own LCS)^-1."""
        if not link.attached_to or not link.attached_by:
            raise self.document.error(link.name, "is not attached (AttachedTo / AttachedBy)")
        parent = self.resolve(link.attached_to)
        document, root = self.linked(link)
        own = link.attached_by.split("#", 1)[-1]
        offset = link.offset if link.offset is not None else np.eye(4)
        return parent @ offset @ invert(document.local(own, root))

    def resolve(self, path: str) -> Array:
        """Pose of ``Parent Assembly#LCS_x`` or ``<link>#LCS_y`` in the assembly's frame, using the
        placements FreeCAD stored; ``<link>/<link inside>#LCS`` reaches into sub-assemblies."""
        owner, _, name = path.partition("#")
        if "/" in owner:
            outer, _, rest = owner.partition("/")
            return self.sub(self._link(outer, path)).resolve(f"{rest}#{name}")
        link = next((o for o in self.links if o.name == owner), None)
        if (
            link is not None
            and link.attached_by
            and link.attached_to
            and name == link.attached_by.split("#")[-1]
            and self.missing_file(self.document, link) is not None
        ):
            # the link's own LCS is where its attachment puts it: no need for its file
            offset = link.offset if link.offset is not None else np.eye(4)
            return self.resolve(link.attached_to) @ offset
        document, root, T_root = self.owner(owner, path)
        if name not in document.objects:
            raise ModelError(
                [
                    Problem(
                        document.path.name,
                        f"object {name}",
                        f"no such LCS (named by {shown(path)} in {self.path.name})",
                    )
                ]
            )
        return T_root @ document.local(name, root)

    def owner(self, owner: str, path: str) -> tuple[FcDocument, str | None, Array]:
        """What ``owner`` in a frame path names: ``Parent Assembly`` (or empty) -> the assembly's
        document; a link -> the document and root object it places, and where (mm)."""
        if owner == PARENT_ASSEMBLY or owner == "":
            return self.document, self.root, self.pose
        if "/" in owner:  # a link inside a sub-assembly
            outer, _, rest = owner.partition("/")
            return self.sub(self._link(outer, path)).owner(rest, path)
        link = self._link(owner, path)
        document, root = self.linked(link)
        return document, root, self.stored(link)

    def _link(self, name: str, path: str) -> FcObject:
        link = next((o for o in self.links if o.name == name), None)
        if link is None:
            raise self.document.error(name, f"is not a link of the assembly (in {shown(path)})")
        return link

    def nested_links(self, depth: int = 8) -> list[tuple[str, FcAssembly, FcObject]]:
        """Every link inside the sub-assemblies this assembly's links place, as
        (``outer/inner`` path, the sub-assembly, the link), ``depth`` levels down at most (so
        documents that place each other end)."""
        out: list[tuple[str, FcAssembly, FcObject]] = []
        if depth <= 0:
            return out
        for link in self.links:
            if not self.is_assembly(link):
                continue
            sub = self.sub(link)
            for inner in sub.links:
                out.append((f"{link.name}/{inner.name}", sub, inner))
            out += [(f"{link.name}/{p}", s, o) for p, s, o in sub.nested_links(depth - 1)]
        return out

    def frames(self) -> dict[str, Array]:
        """Every LCS of the assembly and of its links: ``owner#LCS`` -> pose (mm)."""
        out = {
            f"{PARENT_ASSEMBLY}#{name}": self.pose @ self.document.local(name, self.root)
            for name in self.document.lcs(self.root)
        }
        for link in self.links:
            if self.missing_file(self.document, link) is not None:
                continue  # its coordinate systems are in the missing file
            document, root = self.linked(link)
            for name in document.lcs(root):
                out[f"{link.name}#{name}"] = self.stored(link) @ document.local(name, root)
        return out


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


def _placement(node: ET.Element | None, label: str, name: str) -> Array | None:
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
    if not bad and x * x + y * y + z * z + w * w == 0:
        bad.append("Q0..Q3 are all 0 (no rotation)")
    if bad:
        where = f"object {shown_name(name)} Placement"
        raise ModelError([Problem(label, where, f"expected finite numbers: {', '.join(bad)}")])
    return from_rt(quat_to_matrix([w, x, y, z]), values[:3])
