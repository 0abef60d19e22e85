"""FreeCAD 1.0's built-in Assembly, read from Document.xml: parts, joints and the ground.

An ``Assembly::AssemblyObject`` lists its components (App::Links, Part::Features, Bodies) and a
``JointGroup`` of joint objects.  A sub-assembly is an ``Assembly::AssemblyLink``: rigid, it is
one component; flexible (``Rigid`` false), FreeCAD keeps a link per component of the
sub-assembly and a copy of its joints inside it (references rewritten through it), so its
components and joints are the assembly's own, recursively.  Each joint names its type (an
index into FreeCAD's fixed list), two references — ``[root, [element path, vertex path]]``,
object Names joined by dots — and for each a joint coordinate system ``PlacementN`` in the
frame of the object the reference resolves to.  A joint's world frame is the chain of
placements down that path times ``PlacementN`` (freecad-assembly-format.md §5, §10); the
moving part is the first component on the path.  Poses are 4x4 in mm, in the document's frame.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.ground.errors import ModelError, Problem
from cad2sim.ground.text import shown, shown_name
from cad2sim.ground.transforms import Array
from cad2sim.io.freecad.document import (
    FcDocument,
    FcObject,
    boolean,
    read_placement,
)
from cad2sim.io.freecad.links import FcAssembly, MissingFileError

ASSEMBLY_TYPE = "Assembly::AssemblyObject"
# JointType's enumeration (AssemblyObject.h), by index: FreeCAD casts the stored integer
JOINT_TYPES = (
    "Fixed",
    "Revolute",
    "Cylindrical",
    "Slider",
    "Ball",
    "Distance",
    "Parallel",
    "Perpendicular",
    "Angle",
    "RackPinion",
    "Screw",
    "Gears",
    "Belt",
)
# FreeCAD JointType -> cad2sim joint type; the others are not lower pairs
JOINT_TYPE = {
    "Fixed": "fixed",
    "Revolute": "revolute",
    "Cylindrical": "cylindrical",
    "Slider": "prismatic",
    "Ball": "spherical",
}
COUPLINGS = ("RackPinion", "Screw", "Gears", "Belt")  # tie two joints' motions, no lower pair
ASSEMBLY_LINK = "Assembly::AssemblyLink"
COMPONENT_TYPES = ("App::Link", "PartDesign::Body", "App::Part", ASSEMBLY_LINK)
ELEMENT = re.compile(r"(Edge|Face|Vertex)\d+")
DATUM_TYPES = ("Sketcher::SketchObject", "PartDesign::CoordinateSystem", "PartDesign::Plane")


@dataclass(frozen=True)
class Connector:
    """One side of a joint: the moving part it is fixed to and its JCS in the world (mm)."""

    part: str
    pose: Array
    element: str  # what was picked, as FreeCAD names it ("Crank.Edge10"), for messages


@dataclass(frozen=True, eq=False)  # each joint is itself: compared and hashed by identity
class FcJoint:
    """A joint object of the JointGroup, as stored."""

    name: str
    label: str
    type: str  # one of JOINT_TYPES
    first: Connector
    second: Connector
    activated: bool
    angle_limits: tuple[float | None, float | None]  # deg, as enabled
    length_limits: tuple[float | None, float | None]  # mm, as enabled
    distance: float  # pitch radius, pitch or radius 1 of couplings (mm)
    distance2: float  # radius 2 of gears and belts (mm)


@dataclass(eq=False)  # compared and hashed by identity: one per joint
class Pair:
    """A FreeCAD joint as a cad2sim joint between links i < j."""

    joint: FcJoint
    i: int
    j: int
    F_i: Array  # mm
    F_j: Array
    limits: tuple[float, float] | None  # model units (deg or mm) of q
    note: str


class FcBuiltinAssembly:
    """A document with a FreeCAD 1.0 Assembly: its components, joints and grounded parts."""

    def __init__(self, source: Path | FcAssembly):
        # the document and every document its links bring in (read once by the caller, or here)
        self.files = source if isinstance(source, FcAssembly) else FcAssembly(source)
        self.document = self.files.document
        self.path = self.files.path
        assemblies = [o for o in self.document.objects.values() if o.type == ASSEMBLY_TYPE]
        if not assemblies:
            raise self.document.error("", "holds no FreeCAD Assembly (Assembly::AssemblyObject)")
        self.assembly = assemblies[0]
        self.others = [a.label for a in assemblies[1:]]  # read the first, name the rest
        raw = self.document.properties
        group = members(self.document, self.assembly.group)
        listed = set(group)
        self.parts = [name for name in builtin_components(self.document) if name in listed]
        self._part_set = set(self.parts)
        # the assembly's members, then its joint groups' members: in the order FreeCAD lists
        # them, so the draft (its link numbers) is the same at every run
        inside = list(
            dict.fromkeys(
                [
                    *group,
                    *(
                        child
                        for name in group
                        if self.document.objects.get(name) is not None
                        and self.document.objects[name].type == "Assembly::JointGroup"
                        for child in self.document.objects[name].group
                    ),
                ]
            )
        )
        self.grounded = [
            _link(raw[name].get("ObjectToGround"))
            for name in sorted(inside)
            if name in raw and "ObjectToGround" in raw[name]
        ]
        self.joints: list[FcJoint] = []
        self.problems: list[Problem] = []
        self.unplaced: list[str] = []  # joints on parts inside missing files, said why
        for name in inside:
            properties = raw.get(name, {})
            if "JointType" in properties and ("Reference1" in properties or "Part1" in properties):
                try:
                    self.joints.append(self._joint(name, properties))
                except MissingFileError as error:
                    label = self.document.objects[name].label
                    self.unplaced.append(
                        f"joint {label} is on a part inside a missing file ("
                        f"{'; '.join(p.message for p in error.problems)}): left out, its part "
                        f"stays where the assembly placed it"
                    )
                except ModelError as error:
                    self.problems += error.problems

    def pose(self, part: str) -> Array:
        """A component's stored pose in the document's frame (mm)."""
        return self.document.local(part)

    def _joint(self, name: str, p: dict[str, ET.Element]) -> FcJoint:
        obj = self.document.objects[name]
        index = _integer(p.get("JointType"))
        if index is None or not 0 <= index < len(JOINT_TYPES):
            raise self.document.error(name, f"JointType {index} is not one of FreeCAD's 13")
        connectors = []
        for side in ("1", "2"):
            placement = read_placement(p.get(f"Placement{side}"), self.path.name, name)
            if placement is None:
                raise self.document.error(name, f"has no Placement{side}")
            reference = p.get(f"Reference{side}")
            if reference is None:  # before 1.0: Part, Object and Element, migrated as FreeCAD does
                reference = self._legacy_reference(p, side)
            part, frame, element = self._reference(name, reference, side)
            connectors.append(Connector(part, frame @ placement, element))
        angle = _limits(p, "Angle")
        length = _limits(p, "Length")
        return FcJoint(
            name,
            obj.label,
            JOINT_TYPES[index],
            connectors[0],
            connectors[1],
            # FreeCAD 1.1 replaced Activated with the Suppressed extension
            bool(boolean(p.get("Activated"), True)) and not boolean(p.get("Suppressed"), False),
            angle,
            length,
            _float(p.get("Distance")) or 0.0,
            _float(p.get("Distance2")) or 0.0,
        )

    def _legacy_reference(self, p: dict[str, ET.Element], side: str) -> ET.Element:
        """A joint saved before FreeCAD 1.0 (Ondsel ES 2024) names its component
        (``Part1``), the object inside it (``Object1``) and the element (``Element1``); FreeCAD
        1.0 turns them into ``Reference1``, rooted at the assembly, with the JCS in the same
        frame (JointObject.py's migration, format notes §12): the same reference built here."""
        part = _link(p.get(f"Part{side}"))
        names = [
            part,
            _string(p.get(f"Object{side}")),
            _string(p.get(f"Element{side}")),
        ]
        if names[1] == part:  # the component itself was picked
            names.pop(1)
        property_ = ET.Element("Property")
        xlink = ET.SubElement(property_, "XLink", name=self.assembly.name)
        ET.SubElement(xlink, "Sub", value=".".join(n for n in names if n))
        return property_

    def _reference(self, joint: str, node: ET.Element | None, side: str) -> tuple[str, Array, str]:
        """The moving part, the world pose of the referenced object, and the element picked."""
        xlink = node.find("XLink") if node is not None else None
        if xlink is None:
            raise self.document.error(joint, f"Reference{side} is empty")
        subs = [s.get("value", "") for s in xlink.iter("Sub")] or [xlink.get("sub", "")]
        path = subs[0].split(".")
        names, element = path[:-1], path[-1]
        if element and not ELEMENT.fullmatch(element) and element in self.document.objects:
            names, element = path, ""
        document: FcDocument = self.document
        root = xlink.get("name", "")
        if xlink.get("file"):
            raise self.document.error(joint, f"Reference{side} points into another file")
        root_object = document.objects.get(root)
        if root_object is not None and root_object.type != ASSEMBLY_TYPE:
            # FreeCAD 1.1 roots a reference at the component itself: it is the path's start
            names = [root, *names]
            container = document.container.get(root)
            T = document.local(container) if container is not None else np.eye(4)
            chain = []
        else:
            T = document.local(root)
            chain = [root] if root in self._part_set else []
        for k, name in enumerate(names):
            obj = document.objects.get(name)
            if obj is None:
                raise ModelError(
                    [
                        Problem(
                            self.path.name,
                            f"object {shown_name(joint)} Reference{side}",
                            f"names {shown(name)}, which is not in {document.path.name}",
                        )
                    ]
                )
            if obj.placement is not None:
                T = T @ obj.placement
            if document is self.document and name in self._part_set:
                chain.append(name)
            if self._stops(document, obj, names[k + 1 :]):
                break
            if obj.type == "App::Link":
                document, _ = self.files.linked_from(document, obj)
        if not chain:
            raise self.document.error(joint, f"Reference{side} names no part of the assembly")
        return chain[0], T, f"{'.'.join(names)}.{element}".strip(".")

    def _stops(self, document: FcDocument, obj: FcObject, rest: list[str]) -> bool:
        """Whether ``obj`` is the object a reference resolves to (§5)."""
        if not rest:
            return True
        if obj.type == "Part::Feature" or obj.type.startswith("Part::"):
            return True
        if obj.type == "PartDesign::Body":
            following = document.objects.get(rest[0])
            return following is None or following.type not in DATUM_TYPES
        if obj.type == "App::Link" and obj.linked is not None:
            target_document, target = self.files.linked_from(document, obj)
            linked = target_document.objects.get(target)
            return linked is not None and linked.type in ("Part::Feature", "PartDesign::Body")
        return False


def builtin_components(document: FcDocument) -> list[str]:
    """The components of every FreeCAD 1.0 Assembly in a document (none for Assembly4)."""
    out = []
    for assembly in document.objects.values():
        if assembly.type == ASSEMBLY_TYPE:
            out += [
                name
                for name in members(document, assembly.group)
                if name in document.objects and _component(document.objects[name])
            ]
    return out


def _component(obj: FcObject) -> bool:
    return obj.type in COMPONENT_TYPES or obj.type.startswith("Part::")


def members(document: FcDocument, names: list[str]) -> list[str]:
    """An assembly's group with every flexible AssemblyLink replaced by its own members (its
    component links and joint group), recursively, each member once: linear in the document
    however the sub-assemblies list each other (twice each, forty deep, or in a circle)."""
    out: list[str] = []
    seen: set[str] = set()
    expanded: set[str] = set()
    stack = list(reversed(names))
    while stack:
        name = stack.pop()
        obj = document.objects.get(name)
        if obj is not None and obj.type == ASSEMBLY_LINK and obj.rigid is False:
            if name not in expanded:
                expanded.add(name)
                stack.extend(reversed(obj.group))
        elif name not in seen:
            seen.add(name)
            out.append(name)
    return out


def _limits(p: dict[str, ET.Element], kind: str) -> tuple[float | None, float | None]:
    return tuple(  # type: ignore[return-value]
        _float(p.get(f"{kind}{end}")) if boolean(p.get(f"Enable{kind}{end}"), False) else None
        for end in ("Min", "Max")
    )


def _link(node: ET.Element | None) -> str:
    link = node.find("Link") if node is not None else None
    return "" if link is None else link.get("value", "")


def _string(node: ET.Element | None) -> str:
    value = node.find("String") if node is not None else None
    return "" if value is None else value.get("value", "")


def _integer(node: ET.Element | None) -> int | None:
    value = node.find("Integer") if node is not None else None
    try:
        return int(value.get("value", "")) if value is not None else None
    except ValueError:
        return None


def _float(node: ET.Element | None) -> float | None:
    value = node.find("Float") if node is not None else None
    try:
        number = float(value.get("value", "")) if value is not None else None
    except ValueError:
        return None
    return number if number is not None and np.isfinite(number) else None
