"""The spec's sections beyond links, joints and tree: closed-loop substructures, end-effectors, and
the CAD file frames and shapes come from.  Each parser checks its section and reports problems
like the rest of :mod:`cad2sim.io.spec.parse`."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import PurePosixPath

import numpy as np

from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array, axis_rotation, from_rpy, from_rt, z_onto
from cad2sim.ground.units import Units
from cad2sim.io.values import Reporter
from cad2sim.model.model import EndEffector, Link, frozen
from cad2sim.model.naming import IDENTIFIER, NAME_RULE, JointKey, parse_joint_key

SUBSTRUCTURE_FIELDS = ("name", "joints", "inputs", "idle", "solver")
# A CAD frame's axis -> the rotation (about its own axes) that makes that axis the new z
AXIS_TURNS = {
    "z": ("x", 0.0),
    "-z": ("x", 180.0),
    "x": ("y", 90.0),
    "-x": ("y", -90.0),
    "y": ("x", -90.0),
    "-y": ("x", 90.0),
}
COUPLING_FIELDS = ("follower", "leader", "ratio", "radii", "pitch", "offset")
COUPLING_FORMS = ("ratio", "radii", "pitch")


@dataclass(frozen=True)
class CouplingSpec:
    """A coupling as the spec gives it, in model units (checked and converted to SI by the
    validation layer, which knows each variable's quantity): ``form`` is ``ratio`` (follower
    units per leader unit), ``radii`` ([leader, follower] pitch radii of meshing gears, which
    turn opposite ways) or ``pitch`` (length per turn of a rack or screw)."""

    where: str
    follower: str
    leader: str
    form: str
    values: tuple[float, ...]
    offset: float = 0.0


@dataclass(frozen=True)
class SubstructureSpec:
    """A substructure as the spec gives it (checked against the tree by the validation layer)."""

    name: str
    joints: tuple[JointKey, ...]
    inputs: tuple[str, ...]
    solver: object  # "auto", a built-in name, "module:Class", or a class (mechanism.py)
    idle: tuple[str, ...] = ()  # variables held at zero (idle motions, e.g. a rod's spin)


@dataclass(frozen=True)
class CadFileRef:
    """One CAD file of a model: the name references use, its path relative to the model
    folder, and where its coordinates sit in the model (SI, 4x4)."""

    name: str
    file: str
    pose: Array


@dataclass(frozen=True)
class CadSource:
    """The CAD file(s) the model reads frames and shapes from (instead of frames.csv /
    meshes/).

    Attributes:
        files: ``cad: {file}`` gives one, placed at the origin; ``cad: {files: [...]}`` several
            (a robot published as one STEP file per link), each referred to by its name.
        parts: Link name -> the CAD parts (Assembly4 App::Link names, STEP instance names)
            that make it up; with several files ``<file name>#<part>``, or ``<file name>``
            for all of a file's parts.
        frames: Two-frame name -> CAD frame path, ``<part>#<LCS>`` or
            ``Parent Assembly#<LCS>`` (the assembly's own), ``<part>#<object>#Edge12``; with
            several files prefixed by the file's name.
        turns: Two-frame name -> the rotation (3x3, in the CAD frame's own axes) from the CAD
            frame to the joint frame, where they differ (``{cad: "Bar_1#LCS_0", z: y}``: a
            pin about the LCS's y axis; ``z: [0, 1, 1]``; ``rpy: [0, 90, 0]``).
        several: Whether the spec named ``files`` (references are prefixed by file name).
    """

    files: tuple[CadFileRef, ...]
    parts: dict[str, tuple[str, ...]]
    frames: dict[str, str]
    turns: dict[str, Array] = field(default_factory=dict)
    several: bool = False

    @property
    def file(self) -> str:
        """The (first) file, relative to the model folder."""
        return self.files[0].file


def parse_substructures(value: object, r: Reporter) -> tuple[SubstructureSpec, ...]:
    if not isinstance(value, list | tuple):
        r.add(
            "substructures",
            f"expected a list of {{name, joints, inputs, solver}}, found {shown(value)}",
        )
        return ()
    out: list[SubstructureSpec] = []
    for n, body in enumerate(value):
        where = f"substructures[{n}]"
        if not isinstance(body, Mapping):
            r.add(where, f"expected {{name, joints, inputs, solver}}, found {shown(body)}")
            continue
        r.unknown_keys(dict(body), SUBSTRUCTURE_FIELDS, where)
        name = body.get("name")
        if not isinstance(name, str) or not IDENTIFIER.fullmatch(name):
            r.add(where, f"name must be {NAME_RULE}, found {shown(name)}")
            continue
        where = f"substructure {name}"
        joints = []
        listed = body.get("joints") or []
        if not isinstance(listed, list | tuple):
            r.add(where, f"joints must be a list such as [1-2, 2-3], found {shown(listed)}")
            listed = []
        for item in listed:
            key = parse_joint_key(item)
            if key is None:
                r.add(where, f"joints must be written 'i-j', found {shown(item)}")
            else:
                joints.append(key)
        if not joints:
            r.add(where, "needs 'joints': the joints of its loop(s), cut joints included")
        inputs = body.get("inputs") or []
        if not isinstance(inputs, list | tuple) or not all(isinstance(v, str) for v in inputs):
            r.add(
                where,
                f"inputs must be a list of variable names such as [q_1_2], found {shown(inputs)}",
            )
            inputs = []
        solver = body.get("solver", "auto")
        if not isinstance(solver, str | type):
            r.add(
                where,
                f"solver must be 'auto', a built-in solver's name, 'module:Class' or a "
                f"class, found {shown(solver)}",
            )
        idle = body.get("idle") or []
        if not isinstance(idle, list | tuple) or not all(isinstance(v, str) for v in idle):
            r.add(where, f"idle must be a list of variable names, found {shown(idle)}")
            idle = []
        out.append(SubstructureSpec(name, tuple(joints), tuple(inputs), solver, tuple(idle)))
    return tuple(out)


def parse_end_effectors(
    value: object, links: tuple[Link, ...], r: Reporter
) -> tuple[EndEffector, ...]:
    """``[F_7_tool]`` or ``{F_7_tool: {base: 1, direction: [0, 0, 1]}}``: frames of interest that
    are end-effectors (OpenRAVE manipulators), with the chain's base link and the approach
    direction in the frame (default: base link 1, direction z)."""
    if isinstance(value, list | tuple) and not all(isinstance(v, str) for v in value):
        r.add("end_effectors", f"expected a list of frame names, found {shown(value)}")
        return ()
    entries = {name: {} for name in value} if isinstance(value, list | tuple) else value
    if not isinstance(entries, Mapping):
        r.add(
            "end_effectors",
            f"expected a list of frames or a mapping frame -> {{base, direction}}"
            f", found {shown(value)}",
        )
        return ()
    by_name = {link.name: link.index for link in links}
    out = []
    for frame, body in entries.items():
        where = f"end_effectors.{frame}"
        body = body or {}
        if not isinstance(body, Mapping):
            r.add(where, f"expected {{base, direction}}, found {shown(body)}")
            continue
        r.unknown_keys(dict(body), ("base", "direction"), where)
        base = r.link(body.get("base", 1), by_name, where, "base")
        if base is None:
            continue
        direction = r.vector(body.get("direction", [0, 0, 1]), 3, where, "direction")
        if direction is None:
            continue
        norm = sum(d * d for d in direction) ** 0.5
        if norm == 0:
            r.add(where, "direction must not be zero")
            continue
        out.append(EndEffector(str(frame), base, frozen(np.array(direction) / norm)))
    return tuple(out)


def parse_cad(
    value: object, frames: object, links: tuple[Link, ...], units: Units, r: Reporter
) -> CadSource | None:
    """``cad: {file | files, parts}`` and the ``frames:`` mapping of two-frame names to CAD
    frames."""
    if value is None:
        if frames is not None:
            r.add("frames", "maps frames to a CAD file, but the spec names none (cad: {file: ...})")
        return None
    if not isinstance(value, Mapping) or ("file" in value) == ("files" in value):
        r.add(
            "cad",
            f"expected {{file: assembly.FCStd, parts: {{link: [part, ...]}}}} or "
            f"{{files: [a.step, {{file: b.step, placement: {{xyz: [...], rpy: [...]}}}}], "
            f"parts: ...}}, found {shown(value)}",
        )
        return None
    r.unknown_keys(dict(value), ("file", "files", "parts", "joints"), "cad")
    if "joints" in value and value["joints"] != "from-cad":
        r.add(
            "cad.joints",
            f"expected from-cad (take them from a FreeCAD Assembly), found "
            f"{shown(value['joints'])}",
        )
    several = "files" in value
    files = _cad_files(value["files"] if several else [value["file"]], several, units, r)
    if not files:
        return None
    names = {link.name for link in links}
    parts: dict[str, tuple[str, ...]] = {}
    raw_parts = value.get("parts") or {}
    if not isinstance(raw_parts, Mapping):
        r.add("cad.parts", f"expected link -> [CAD part, ...], found {shown(raw_parts)}")
        raw_parts = {}
    for link, items in raw_parts.items():
        if link not in names:
            r.add(f"cad.parts.{link}", f"is not a link of the spec; links are {', '.join(names)}")
            continue
        items = [items] if isinstance(items, str) else items
        if not isinstance(items, list | tuple) or not all(isinstance(i, str) for i in items):
            r.add(f"cad.parts.{link}", f"expected a list of CAD part names, found {shown(items)}")
            continue
        parts[str(link)] = tuple(items)
    mapping: dict[str, str] = {}
    turns: dict[str, Array] = {}
    if frames is not None:
        if not isinstance(frames, Mapping):
            r.add("frames", "expected frame -> '<part>#<LCS>' (or 'Parent Assembly#<LCS>')")
            frames = {}
        for key, ref in frames.items():
            where = f"frames.{key}"
            if isinstance(ref, Mapping):
                turn = _frame_turn(ref, units, where, r)
                if turn is None:
                    continue
                turns[str(key)] = turn
                ref = ref.get("cad")
            if not isinstance(ref, str) or "#" not in ref:
                r.add(
                    where,
                    f"expected '<part>#<LCS>' (or 'Parent Assembly#<LCS>'), a part's "
                    f"element ('<part>#<object>#Edge12': a circular edge, a cylindrical face, "
                    f"a vertex), or {{cad: '<part>#<LCS>', z: y}}, found {shown(ref)}",
                )
                continue
            mapping[str(key)] = ref
    return CadSource(files, parts, mapping, turns, several)


def _frame_turn(ref: Mapping, units: Units, where: str, r: Reporter) -> Array | None:
    """``{cad, z}`` or ``{cad, rpy}``: the rotation (3x3, in the CAD frame's own axes) that
    turns the CAD frame into the joint frame; ``z`` names the axis that is the joint's (``y``,
    ``-x``, ...) or gives it as a direction, ``rpy`` is any turn (the spec's angle unit)."""
    r.unknown_keys(dict(ref), ("cad", "z", "rpy"), where)
    if "z" in ref and "rpy" in ref:
        r.add(where, "give z (the joint's axis) or rpy (a turn), not both")
        return None
    if "rpy" in ref:
        angles = r.vector(ref["rpy"], 3, where, "rpy")
        if angles is None:
            return None
        return from_rpy(*(a * units.to_rad for a in angles))[:3, :3]
    axis = ref.get("z", "z")
    if isinstance(axis, list | tuple):
        direction = r.vector(axis, 3, where, "z")
        if direction is None:
            return None
        if not any(direction):
            r.add(where, "z must not be the zero vector")
            return None
        return z_onto(direction)
    if axis not in AXIS_TURNS:
        r.add(
            where,
            f"z must be one of {', '.join(AXIS_TURNS)} (the CAD frame's axis that is the "
            f"joint's) or a direction [x, y, z] in the CAD frame's axes, found {shown(axis)}",
        )
        return None
    turn_axis, degrees = AXIS_TURNS[str(axis)]
    return axis_rotation(turn_axis, np.radians(degrees))[:3, :3]


def _cad_files(value: object, several: bool, units: Units, r: Reporter) -> tuple[CadFileRef, ...]:
    """The ``files:`` list (or the one ``file:``), every problem reported."""
    where = "cad.files" if several else "cad.file"
    if not isinstance(value, list | tuple) or not value:
        r.add(where, f"expected a list of CAD files, found {shown(value)}")
        return ()
    out: list[CadFileRef] = []
    for n, entry in enumerate(value):
        at = f"{where}[{n}]" if several else where
        body = entry if isinstance(entry, Mapping) else {"file": entry}
        if several:
            r.unknown_keys(dict(body), ("file", "name", "placement"), at)
        path = body.get("file")
        if not isinstance(path, str):
            r.add(at, f"expected a file name, found {shown(path)}")
            continue
        file = PurePosixPath(path.replace("\\", "/"))
        if file.is_absolute() or ".." in file.parts or not file.parts:
            r.add(
                at,
                f"must be a path inside the model folder (no '..', not absolute), found "
                f"{shown(path)}",
            )
            continue
        name = body.get("name", file.stem)
        if not isinstance(name, str) or not name or "#" in name:
            r.add(at, f"name must be text without '#', found {shown(name)}")
            continue
        if name in {f.name for f in out}:
            r.add(at, f"name {shown(name)} is used by another file: give each a name")
            continue
        pose = _placement(body.get("placement", {}), units, at, r)
        if pose is not None:
            out.append(CadFileRef(name, path, pose))
    return tuple(out)


def _placement(value: object, units: Units, where: str, r: Reporter) -> Array | None:
    """``placement: {xyz, rpy}`` in the model's units -> a pose in SI."""
    if not isinstance(value, Mapping):
        r.add(
            f"{where}.placement",
            f"expected {{xyz: [x, y, z], rpy: [r, p, y]}}, found {shown(value)}",
        )
        return None
    r.unknown_keys(dict(value), ("xyz", "rpy"), f"{where}.placement")
    xyz = r.vector(value.get("xyz", [0, 0, 0]), 3, f"{where}.placement", "xyz")
    angles = r.vector(value.get("rpy", [0, 0, 0]), 3, f"{where}.placement", "rpy")
    if xyz is None or angles is None:
        return None
    roll, pitch, yaw = (a * units.to_rad for a in angles)
    return from_rt(from_rpy(roll, pitch, yaw)[:3, :3], np.array(xyz) * units.to_m)


def parse_couplings(value: object, r: Reporter) -> tuple[CouplingSpec, ...]:
    """The ``couplings:`` list: ``{follower, leader, ratio | radii | pitch, offset}``."""
    expected = "{follower: q_i_j, leader: q_k_l, ratio: r} (or radii: [r1, r2], or pitch: p)"
    if not isinstance(value, list | tuple):
        r.add("couplings", f"expected a list of {expected}, found {shown(value)}")
        return ()
    out = []
    for n, body in enumerate(value):
        where = f"couplings[{n}]"
        if not isinstance(body, Mapping):
            r.add(where, f"expected {expected}, found {shown(body)}")
            continue
        r.unknown_keys(dict(body), COUPLING_FIELDS, where)
        names = [body.get(key) for key in ("follower", "leader")]
        if not all(isinstance(v, str) for v in names):
            r.add(
                where,
                f"follower and leader must be variable names such as q_2_3, found "
                f"{shown(names[0])} and {shown(names[1])}",
            )
            continue
        forms = [key for key in COUPLING_FORMS if key in body]
        if len(forms) != 1:
            r.add(where, f"give exactly one of ratio, radii or pitch, found {forms or 'none'}")
            continue
        form = forms[0]
        raw = body[form]
        if form == "radii":
            numbers = r.vector(raw, 2, where, "radii")
            if numbers is not None and min(numbers) <= 0:
                r.add(where, f"radii must be positive, found {shown(raw)}")
                numbers = None
        else:
            number = r.number(raw, where, form)
            numbers = None if number is None else [number]
            if form == "pitch" and number is not None and number == 0:
                r.add(where, "pitch must not be 0")
                numbers = None
        offset = r.number(body.get("offset", 0.0), where, "offset")
        if numbers is None or offset is None:
            continue
        follower, leader = (str(v) for v in names)
        out.append(CouplingSpec(where, follower, leader, form, tuple(numbers), offset))
    return tuple(out)
