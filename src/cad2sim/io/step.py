"""Read STEP assemblies (AP203/AP214/AP242) with OpenCASCADE's XCAF: parts with their names and
placements, their tessellation, mass properties of their solids, and named coordinate systems.

Named coordinate systems are the file's ``AXIS2_PLACEMENT_3D`` entities that carry a name, read from
the STEP text itself (XCAF drops them); their pose is as written, in the file's coordinates.
OpenCASCADE is the ``cad2sim[cad]`` extra.
"""

from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cad2sim.errors import Cad2SimWarning, ModelError, Problem
from cad2sim.io.occ import moved, silenced
from cad2sim.text import shown, shown_name
from cad2sim.transforms import Array

_ENTITY = re.compile(r"#(\d+)\s*=\s*([A-Z0-9_]+)\s*\((.*?)\)\s*;", re.S)


@dataclass(frozen=True)
class StepPart:
    """One part instance of the assembly: its name, pose (mm) and shape (an OCP TopoDS_Shape,
    already moved to its pose)."""

    name: str
    pose: Array
    shape: object


def read_step(path: Path) -> list[StepPart]:
    """The assembly's part instances (a single part file gives one)."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_DocumentTool

    if not path.is_file():
        raise ModelError([Problem(path.name, "", "not found")])
    document = TDocStd_Document(TCollection_ExtendedString("cad2sim"))
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    with silenced():
        read = reader.ReadFile(str(path)) == IFSelect_RetDone and reader.Transfer(document)
    if not read:
        raise ModelError([Problem(path.name, "", "cannot be read as STEP")])
    tool = XCAFDoc_DocumentTool.ShapeTool_s(document.Main())
    parts: list[StepPart] = []
    for label in _sequence(tool.GetFreeShapes):
        _collect(tool, label, np.eye(4), parts)
    return parts


def _collect(tool: object, label: object, T: Array, parts: list[StepPart]) -> None:
    from OCP.TDF import TDF_Label
    from OCP.XCAFDoc import XCAFDoc_ShapeTool

    if XCAFDoc_ShapeTool.IsAssembly_s(label):
        for component in _sequence(lambda s: XCAFDoc_ShapeTool.GetComponents_s(label, s)):
            referred = TDF_Label()
            XCAFDoc_ShapeTool.GetReferredShape_s(component, referred)
            location = _matrix(XCAFDoc_ShapeTool.GetLocation_s(component).Transformation())
            name = _name(component) or _name(referred)
            if XCAFDoc_ShapeTool.IsAssembly_s(referred):
                _collect(tool, referred, T @ location, parts)
            else:
                shape = XCAFDoc_ShapeTool.GetShape_s(referred)
                parts.append(StepPart(name, T @ location, moved(shape, T @ location)))
        return
    parts.append(StepPart(_name(label), T, moved(XCAFDoc_ShapeTool.GetShape_s(label), T)))


PLACEHOLDERS = {"", "NONE"}  # names CAD tools give every unnamed placement (SolidWorks: NONE)
# A length unit's size in mm: SI prefixes of METRE, and the conversion-based units CAD writes
SI_PREFIX_MM = {"": 1000.0, "MILLI": 1.0, "CENTI": 10.0, "DECI": 100.0, "MICRO": 1e-3, "KILO": 1e6}
CONVERTED_MM = {"INCH": 25.4, "FOOT": 304.8, "MILLIMETRE": 1.0, "METRE": 1000.0}


def length_unit_mm(text: str) -> float:
    """The file's length unit in mm (its first LENGTH_UNIT; mm when it names none)."""
    for entity in re.finditer(r"=\s*\(([^;]*?\bLENGTH_UNIT\s*\([^;]*)\)\s*;", text):
        body = entity[1]
        si = re.search(r"SI_UNIT\s*\(\s*(?:\.(\w+)\.|\$)\s*,\s*\.METRE\.", body)
        if si:
            return SI_PREFIX_MM.get(si[1] or "", 1.0)
        converted = re.search(r"CONVERSION_BASED_UNIT\s*\(\s*'([^']*)'", body)
        if converted:
            return CONVERTED_MM.get(converted[1].strip().upper(), 1.0)
    return 1.0


def named_placements(path: Path) -> dict[str, Array]:
    """Named ``AXIS2_PLACEMENT_3D`` entities: name -> pose (mm, whatever unit the file is in).
    Placeholder names (``NONE``, empty) are not names: such placements are skipped, and said
    once per file.

    Raises:
        ModelError: every named placement that refers to a missing entity, has a point or a
            direction that is not three finite numbers, or a zero-length direction.
    """
    text = path.read_text(errors="replace")
    to_mm = length_unit_mm(text)
    entities = {int(m[1]): (m[2], m[3]) for m in _ENTITY.finditer(text)}
    problems: list[Problem] = []
    out = {}
    placeholders = 0
    for number, (kind, args) in entities.items():
        if kind != "AXIS2_PLACEMENT_3D":
            continue
        name, *refs = [a.strip() for a in args.split(",")]
        name = name.strip("'")
        if len(refs) != 3:
            continue
        if name.strip().upper() in PLACEHOLDERS:
            placeholders += name.strip().upper() == "NONE"
            continue
        try:
            origin = _triple(entities, refs[0], "location")
            z = _triple(entities, refs[1], "axis") if refs[1] != "$" else np.array([0, 0, 1.0])
            x = _triple(entities, refs[2], "ref_direction") if refs[2] != "$" else np.eye(3)[0]
            if np.linalg.norm(z) == 0 or np.linalg.norm(x - (x @ z) * z / (z @ z)) == 0:
                raise ValueError("its axis is zero or its ref_direction is zero or along it")
        except ValueError as error:
            problems.append(Problem(path.name, f"#{number} ({shown_name(name)})", str(error)))
            continue
        z = z / np.linalg.norm(z)
        x = x - (x @ z) * z
        x = x / np.linalg.norm(x)
        T = np.eye(4)
        T[:3, :3] = np.column_stack([x, np.cross(z, x), z])
        T[:3, 3] = origin * to_mm
        out[name] = T
    if problems:
        raise ModelError(problems)
    if placeholders:
        warnings.warn(
            Cad2SimWarning(
                f"{path.name}: {placeholders} coordinate systems named NONE (a CAD's name for "
                f"unnamed ones) are not frames; name the ones the model needs"
            ),
            stacklevel=2,
        )
    return out


def _triple(entities: dict[int, tuple[str, str]], ref: str, what: str) -> Array:
    """The three numbers of the CARTESIAN_POINT or DIRECTION ``ref`` points at."""
    try:
        entity = entities[int(ref.strip().lstrip("#"))]
    except (KeyError, ValueError):
        raise ValueError(f"its {what} {shown(ref)} is no entity of the file") from None
    numbers = re.search(r"\(([^()]*)\)\s*$", entity[1])
    try:
        values = [float(v) for v in numbers[1].split(",")] if numbers else []
    except ValueError:
        values = []
    if len(values) != 3 or not all(np.isfinite(values)):
        raise ValueError(f"its {what} {shown(ref)} is not three finite numbers: {shown(entity[1])}")
    return np.array(values)


def _sequence(fill: object) -> list:
    from OCP.collections import Sequence_TDF_Label

    sequence = Sequence_TDF_Label()
    fill(sequence)  # type: ignore[operator]
    return [sequence.Value(k) for k in range(1, sequence.Length() + 1)]


def _name(label: object) -> str:
    from OCP.TDataStd import TDataStd_Name

    attribute = TDataStd_Name()
    if label.FindAttribute(TDataStd_Name.GetID_s(), attribute):  # type: ignore[attr-defined]
        return attribute.Get().ToExtString()
    return ""


def _matrix(transform: object) -> Array:
    T = np.eye(4)
    for i in range(3):
        for j in range(4):
            T[i, j] = transform.Value(i + 1, j + 1)  # type: ignore[attr-defined]
    return T
