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

from cad2sim.ground import files
from cad2sim.ground.errors import Cad2SimWarning, ModelError, Problem
from cad2sim.ground.text import shown, shown_name
from cad2sim.ground.transforms import Array
from cad2sim.io.cad.occ import interruptible, moved, silenced

MAX_INSTANCES = 20_000  # part instances of one file: minutes of OpenCASCADE's work beyond
_ENTITY = re.compile(r"#(\d+)\s*=\s*([A-Z0-9_]+)\s*\((.*?)\)\s*;", re.S)


@dataclass(frozen=True)
class StepPart:
    """One part instance of the assembly: its name (the instance's, else its product's), pose
    (mm), shape (an OCP TopoDS_Shape, already moved to its pose), and the top-level component
    of the assembly it belongs to (its number and name: one moving unit, a servo with its
    horn, a sub-assembly)."""

    name: str
    pose: Array
    shape: object
    top: int = 0
    top_name: str = ""


def read_step(path: Path) -> list[StepPart]:
    """The assembly's part instances (a single part file gives one)."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPCAFControl import STEPCAFControl_Reader
    from OCP.TCollection import TCollection_ExtendedString
    from OCP.TDocStd import TDocStd_Document
    from OCP.XCAFDoc import XCAFDoc_DocumentTool, XCAFDoc_ShapeTool

    try:
        instances = files.read_bytes(path).count(b"NEXT_ASSEMBLY_USAGE_OCCURRENCE")
    except files.UnreadableFileError as error:
        raise ModelError([Problem(path.name, "", str(error))]) from None
    if instances > MAX_INSTANCES:
        raise ModelError(
            [
                Problem(
                    path.name,
                    "",
                    f"has {instances} part instances, more than the {MAX_INSTANCES} cad2sim "
                    f"reads (each is meshed and placed); export the mechanism's parts without "
                    f"the fasteners, or as one file per link",
                )
            ]
        )
    document = TDocStd_Document(TCollection_ExtendedString("cad2sim"))
    reader = STEPCAFControl_Reader()
    reader.SetNameMode(True)
    with silenced(), interruptible():
        read = reader.ReadFile(str(path)) == IFSelect_RetDone and reader.Transfer(document)
    if not read:
        raise ModelError([Problem(path.name, "", "cannot be read as STEP")])
    tool = XCAFDoc_DocumentTool.ShapeTool_s(document.Main())
    parts: list[StepPart] = []
    loose: tuple[int, str] | None = None  # free bodies outside any assembly: one unit, the file's
    for label in _sequence(tool.GetFreeShapes):
        if XCAFDoc_ShapeTool.IsAssembly_s(label):
            _collect(tool, label, np.eye(4), parts, None)
        else:
            loose = loose or (_next_top(parts), _name(label) or path.stem)
            _collect(tool, label, np.eye(4), parts, loose)
    return parts


def _collect(
    tool: object, label: object, T: Array, parts: list[StepPart], top: tuple[int, str] | None
) -> None:
    """The part instances below ``label``; ``top``: the top-level component they are in
    (None at the root, whose components are the top-level ones)."""
    from OCP.TDF import TDF_Label
    from OCP.XCAFDoc import XCAFDoc_ShapeTool

    if XCAFDoc_ShapeTool.IsAssembly_s(label):
        for component in _sequence(lambda s: XCAFDoc_ShapeTool.GetComponents_s(label, s)):
            referred = TDF_Label()
            XCAFDoc_ShapeTool.GetReferredShape_s(component, referred)
            location = _matrix(XCAFDoc_ShapeTool.GetLocation_s(component).Transformation())
            name = instance_name(_name(component), _name(referred))
            unit = top if top is not None else (_next_top(parts), name)
            if XCAFDoc_ShapeTool.IsAssembly_s(referred):
                _collect(tool, referred, T @ location, parts, unit)
            else:
                shape = XCAFDoc_ShapeTool.GetShape_s(referred)
                parts.append(StepPart(name, T @ location, moved(shape, T @ location), *unit))
        return
    name = _name(label)
    unit = top if top is not None else (_next_top(parts), name)
    parts.append(StepPart(name, T, moved(XCAFDoc_ShapeTool.GetShape_s(label), T), *unit))


def _next_top(parts: list[StepPart]) -> int:
    return max((p.top for p in parts), default=-1) + 1


_GENERATED = re.compile(r"(NAUO\d*|[\d:_.\-\s]*|=>\[.*\])", re.I)


def instance_name(instance: str, product: str) -> str:
    """What to call a part instance: its own name, unless a CAD generated it (SolidWorks'
    ``NAUO12``, XCAF's ``0:1:1:12``), then its product's (``Robotis_XL330``)."""
    if instance and not _GENERATED.fullmatch(instance.strip()):
        return instance
    return product or instance


PLACEHOLDERS = {"", "NONE"}  # names CAD tools give every unnamed placement (SolidWorks: NONE)
# A length unit's size in mm: SI prefixes of METRE, and the conversion-based units CAD writes
# ISO 10303-41's si_prefix values, every one a file may give, as powers of ten of a metre
SI_EXPONENT = {
    "EXA": 18, "PETA": 15, "TERA": 12, "GIGA": 9, "MEGA": 6, "KILO": 3, "HECTO": 2, "DECA": 1,
    "": 0, "DECI": -1, "CENTI": -2, "MILLI": -3, "MICRO": -6, "NANO": -9, "PICO": -12,
    "FEMTO": -15, "ATTO": -18,
}  # fmt: skip
SI_PREFIX_MM = {prefix: 10.0 ** (exponent + 3) for prefix, exponent in SI_EXPONENT.items()}
CONVERTED_MM = {
    "INCH": 25.4,
    "FOOT": 304.8,
    "YARD": 914.4,
    "MIL": 0.0254,
    "MILLIMETRE": 1.0,
    "CENTIMETRE": 10.0,
    "METRE": 1000.0,
    "KILOMETRE": 1e6,
    "MICRON": 1e-3,
    "MICROMETRE": 1e-3,
}


def length_unit_mm(text: str, label: str = "") -> float:
    """The file's length unit in mm (its first LENGTH_UNIT; mm when it names none).

    Raises:
        ModelError: a unit it does not know exactly (a wrong guess would scale every frame).
    """
    for entity in re.finditer(r"=\s*\(([^;]*?\bLENGTH_UNIT\s*\([^;]*)\)\s*;", text):
        body = entity[1]
        si = re.search(r"SI_UNIT\s*\(\s*(?:\.(\w+)\.|\$)\s*,\s*\.METRE\.", body)
        if si:
            prefix = (si[1] or "").upper()
            if prefix in SI_PREFIX_MM:
                return SI_PREFIX_MM[prefix]
            found = f"the SI prefix {shown_name(prefix)}"
        else:
            converted = re.search(r"CONVERSION_BASED_UNIT\s*\(\s*'([^']*)'", body)
            if not converted:
                continue
            name = converted[1].strip().upper()
            if name in CONVERTED_MM:
                return CONVERTED_MM[name]
            found = f"the unit {shown_name(converted[1])}"
        raise ModelError(
            [
                Problem(
                    label,
                    "LENGTH_UNIT",
                    f"has {found}, which cad2sim cannot convert exactly; expected an SI prefix "
                    f"of METRE or one of {', '.join(u.lower() for u in CONVERTED_MM)}",
                )
            ]
        )
    return 1.0


def named_placements(path: Path) -> dict[str, Array]:
    """Named ``AXIS2_PLACEMENT_3D`` entities: name -> pose (mm, whatever unit the file is in).
    Placeholder names (``NONE``, empty) are not names: such placements are skipped, and said
    once per file.

    Raises:
        ModelError: every named placement that refers to a missing entity, has a point or a
            direction that is not three finite numbers, or a zero-length direction.
    """
    try:
        text = files.read_bytes(path).decode(errors="replace")
    except files.UnreadableFileError as error:
        raise ModelError([Problem(path.name, "", str(error))]) from None
    to_mm = length_unit_mm(text, path.name)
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
