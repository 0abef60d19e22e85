"""Frames and shapes from the CAD file a spec points at (``cad: {file: ...}``), instead of (or
beside) frames.csv and meshes/.

The spec's ``frames:`` mapping names, for each two-frame frame, a coordinate system of the CAD, and
``cad.parts`` lists the CAD parts each link is made of; their shapes are tessellated
(OpenCASCADE) in the model's length unit, and a link with a ``density`` in dynamics.yaml gets the
exact mass properties of its solids.  Both are kept in the user's shape cache
(:mod:`cad2sim.io.cad.shape_cache`), never in the model folder, so a second load needs no
OpenCASCADE; frames never need it.

- FreeCAD Assembly4 (.FCStd, :mod:`cad2sim.io.freecad.links`): frames ``<part>#<LCS>`` or
  ``Parent Assembly#<LCS>``, or a pin's geometry, ``<part>#<object>#Edge12``
  (:mod:`cad2sim.io.freecad.elements`); parts by App::Link name.
- STEP (.step/.stp, :mod:`cad2sim.io.cad.step`): frames ``<file>#<name>`` of named
  AXIS2_PLACEMENT_3D, parts by instance (or product) name.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import Cad2SimWarning, ModelError, Problem
from cad2sim.ground.text import shown
from cad2sim.ground.transforms import Array, from_rt
from cad2sim.io.cad import shape_cache
from cad2sim.io.cad.occ import DEFLECTION, mass_properties, moved, ocp_available, tessellate
from cad2sim.io.cad.step import named_placements, read_step
from cad2sim.io.frames_csv import FrameRow
from cad2sim.io.freecad.assembly import builtin_components
from cad2sim.io.freecad.elements import element_frame, is_element
from cad2sim.io.freecad.links import FcAssembly
from cad2sim.io.freecad.shapes import (
    component_contents,
    component_fingerprint,
    component_shapes,
    link_contents,
    link_fingerprint,
    link_shapes,
)
from cad2sim.io.spec.parse import Spec
from cad2sim.io.spec.sections import CadSource
from cad2sim.model.mass import combine
from cad2sim.model.model import Inertial, frozen
from cad2sim.model.naming import JointFrameName, parse_frame_name

if TYPE_CHECKING:
    import trimesh

MM = 0.001  # CAD files here are in millimetres
INSTALL = "pip install 'cad2sim[cad]'"


@dataclass(frozen=True)
class CadPart:
    """One part of a CAD file: its solids (OpenCASCADE shapes in the file's frame, mm; needs
    the ``cad`` extra), what they depend on (file digests, names, placements: the cache key,
    read without OpenCASCADE), and what the part holds (to say why it has no solids)."""

    solids: Callable[[], list[object]]
    fingerprint: Callable[[], object]
    contents: Callable[[], str]


@dataclass(frozen=True)
class CadFile:
    """What the model needs from a CAD file, whatever its format."""

    path: Path
    # a CAD frame path -> its pose (mm) and whether only its z axis is fixed (a cylindrical
    # face); ModelError if unknown
    frame: Callable[[str], tuple[Array, bool]]
    parts: dict[str, CadPart]
    sources: tuple[Path, ...] = ()  # the files read, when several (else ``path``)


def open_cad(path: Path) -> CadFile:
    """Open a FreeCAD or STEP file (ModelError naming the file when it cannot be read)."""
    suffix = path.suffix.lower()
    if suffix in (".step", ".stp"):
        if not ocp_available():
            raise ModelError([Problem(path.name, "", f"reading STEP needs OpenCASCADE: {INSTALL}")])
        step_parts = read_step(path)
        named = named_placements(path)

        def step_frame(cad_frame: str) -> tuple[Array, bool]:
            key = cad_frame.partition("#")[2]
            if key not in named:
                raise ModelError(
                    [
                        Problem(
                            path.name,
                            "",
                            f"has no named coordinate system "
                            f"{shown(key)}; it has "
                            f"{', '.join(named) or 'none'}",
                        )
                    ]
                )
            return named[key], False

        digest = shape_cache.file_digest(path)
        instances: dict[str, list] = {}  # a name -> every instance of it (14 balls named Ball)
        for p in step_parts:
            instances.setdefault(p.name, []).append(p)
        parts = {}
        for name, same in instances.items():
            # the name is all its instances; "Ball[3]" is the third alone
            numbered = (
                [(name, same)]
                if len(same) == 1
                else [(name, same)] + [(f"{name}[{k}]", [p]) for k, p in enumerate(same, start=1)]
            )
            for key, chosen in numbered:
                parts[key] = CadPart(
                    partial(list, [p.shape for p in chosen]),
                    partial(list, [digest, key, [p.pose.tolist() for p in chosen]]),
                    partial(str, f"STEP part {key}"),
                )
        return CadFile(path, step_frame, parts)
    if suffix != ".fcstd":
        raise ModelError(
            [Problem(path.name, "", "expected a FreeCAD .FCStd or a STEP .step/.stp file")]
        )
    assembly = FcAssembly(path)
    for warning in assembly.warnings:
        warnings.warn(Cad2SimWarning(warning), stacklevel=2)
    parts = {
        link.name: CadPart(
            partial(link_shapes, assembly, link),
            partial(link_fingerprint, assembly, link),
            partial(link_contents, assembly, link),
        )
        for link in assembly.links
    }
    for name, scope, link in assembly.nested_links():  # parts inside sub-assemblies
        parts[name] = CadPart(
            partial(link_shapes, scope, link),
            partial(link_fingerprint, scope, link),
            partial(link_contents, scope, link),
        )
    for component in builtin_components(assembly.document):  # FreeCAD 1.0 Assembly parts
        parts.setdefault(
            component,
            CadPart(
                partial(component_shapes, assembly, component),
                partial(component_fingerprint, assembly, component),
                partial(component_contents, assembly, component),
            ),
        )

    def freecad_frame(cad_frame: str) -> tuple[Array, bool]:
        if is_element(cad_frame):
            return element_frame(assembly, cad_frame)
        return assembly.resolve(cad_frame), False

    return CadFile(path, freecad_frame, parts)


def _inside(folder: Path, file: str) -> Path:
    """``folder / file``, when it resolves into ``folder`` (ModelError otherwise)."""
    path = folder / file
    if files.is_present(path):
        refused = files.problem(path, inside=folder)
        if refused is not None:
            raise ModelError([Problem(path.name, "", refused)])
    return path


def open_sources(folder: Path, source: CadSource) -> CadFile:
    """The spec's CAD file, or its several files as one: references ``<file name>#...`` go
    to that file, its frames and solids placed where the spec puts the file; a part path
    ``<file name>`` alone is all of that file's parts.  Every file that cannot be read is
    reported at once (ModelError).  The files must resolve inside the model folder (a symlink
    out of it is refused); files they link to may lie beside them."""
    if not source.several:
        return open_cad(_inside(folder, source.file))
    opened: dict[str, tuple[CadFile, Array]] = {}
    problems: list[Problem] = []
    for ref in source.files:
        try:
            cad = open_cad(_inside(folder, ref.file))
        except ModelError as error:
            problems += error.problems
            continue
        pose = ref.pose.copy()
        pose[:3, 3] /= MM  # the CAD's coordinates are mm
        opened[ref.name] = (cad, pose)
    if problems:
        raise ModelError(problems)
    parts: dict[str, CadPart] = {}
    for name, (cad, pose) in opened.items():
        placed = {f"{name}#{part}": _placed(p, pose) for part, p in cad.parts.items()}
        parts.update(placed)
        parts[name] = _joined(list(placed.values()), f"{name}: no parts")

    def frame(path: str) -> tuple[Array, bool]:
        name, _, rest = path.partition("#")
        if name not in opened:
            raise ModelError(
                [Problem("", "", f"names no file of cad.files; they are {', '.join(opened)}")]
            )
        cad, pose = opened[name]
        T, slides = cad.frame(path if cad.path.suffix.lower() != ".fcstd" else rest)
        return pose @ T, slides

    files = tuple(folder / ref.file for ref in source.files)
    return CadFile(Path("cad.files"), frame, parts, files)


def _placed(part: CadPart, pose: Array) -> CadPart:
    """A part moved by ``pose`` (mm), its cache key saying where."""
    return CadPart(
        lambda: [moved(shape, pose) for shape in part.solids()],
        lambda: [part.fingerprint(), np.round(pose, 12).tolist()],
        part.contents,
    )


def _joined(parts: list[CadPart], empty: str) -> CadPart:
    """Several parts as one (a whole file's parts for one link)."""
    return CadPart(
        lambda: [shape for p in parts for shape in p.solids()],
        lambda: [p.fingerprint() for p in parts],
        lambda: "; ".join(p.contents() for p in parts) or empty,
    )


@dataclass(frozen=True)
class CadShapes:
    """What a model reads from its CAD file: frame rows (SI), a mesh per link (in the model's
    length unit, in the shape cache), why the other linked parts have none, the source files."""

    rows: list[FrameRow]
    meshes: dict[int, Path]
    no_mesh: dict[int, str]
    sources: list[Path]


def read_cad(folder: Path, spec: Spec, label: str) -> tuple[CadShapes, list[Problem]]:
    """Frames and shapes from the spec's CAD file, and every problem found."""
    assert spec.cad is not None
    try:
        cad = open_sources(folder, spec.cad)
    except ModelError as error:
        return CadShapes([], {}, {}, []), list(error.problems)
    poses: dict[str, Array] = {}
    along: set[str] = set()  # frames whose origin may slide along their z axis
    problems = []
    for name, cad_frame in spec.cad.frames.items():
        try:
            T, slides = cad.frame(cad_frame)
        except ModelError as error:
            problems += [
                Problem(
                    label,
                    f"frames.{name}",
                    f"{shown(cad_frame)}: {p.message}{_located(p)}",
                )
                for p in error.problems
            ]
            continue
        T = T.copy()
        T[:3, 3] *= MM
        if name in spec.cad.turns:  # the joint frame is turned from the CAD's
            turn = spec.cad.turns[name]
            T = T @ from_rt(turn, np.zeros(3))
            slides = slides and abs(turn[2, 2]) > 1 - 1e-12  # the axis is still the CAD's
        poses[name] = T
        if slides:
            along.add(name)
    _slide_to_partners(poses, along)
    rows = [
        FrameRow(name, T, n, file=label, where=f"frames.{name} ({spec.cad.frames[name]})")
        for n, (name, T) in enumerate(poses.items())
    ]
    meshes: dict[int, Path] = {}
    no_mesh: dict[int, str] = {}
    links = {link.name: link.index for link in spec.links}
    scale = MM / spec.units.to_m  # into the model's length unit, like meshes/
    problems += _overlaps(spec.cad.parts, label)
    for link, names in spec.cad.parts.items():
        unknown = [n for n in names if n not in cad.parts]
        if unknown:
            problems.append(
                Problem(
                    label,
                    f"cad.parts.{link}",
                    f"no parts {', '.join(unknown)} "
                    f"in {cad.path.name}; it has "
                    f"{', '.join(cad.parts)}",
                )
            )
            continue
        parts = [cad.parts[n] for n in names]
        entry = shape_cache.key("mesh", DEFLECTION, scale, [p.fingerprint() for p in parts])
        mesh = shape_cache.cached_mesh(entry, partial(_tessellate, parts, scale))
        if isinstance(mesh, Path):
            meshes[links[link]] = mesh
        else:
            no_mesh[links[link]] = f"{', '.join(names)}: {mesh}"
    return CadShapes(rows, meshes, no_mesh, list(cad.sources or [cad.path])), problems


def _overlaps(selection: Mapping[str, Sequence[str]], label: str) -> list[Problem]:
    """Parts chosen twice, or a part and what contains it (``Ball`` and ``Ball[3]``, ``Arm``
    and ``Arm/Wrist``, ``base`` and ``base#link``): their mass would count twice."""
    owner: dict[str, str] = {}
    for link, names in selection.items():
        for name in names:
            owner.setdefault(name, link)
    out = []
    twice = "its solids and mass would count twice; choose each part once"
    for link, names in selection.items():
        for k, name in enumerate(names):
            where = f"cad.parts.{link}"
            if name in names[:k] or owner[name] != link:
                out.append(
                    Problem(
                        label,
                        where,
                        f"{shown(name)} is chosen twice (also for link {owner[name]}): {twice}",
                    )
                )
            for container in (n for n in _containers(name) if n in owner):
                out.append(
                    Problem(
                        label,
                        where,
                        f"{shown(name)} is inside {shown(container)} "
                        f"(link {owner[container]}): {twice}",
                    )
                )
    return out


def _containers(name: str) -> list[str]:
    """The selections that hold part ``name``: its file, sub-assembly or all instances."""
    out = []
    for separator in ("[", "/", "#"):
        at = name.rfind(separator)
        while at > 0:
            out.append(name[:at])
            at = name.rfind(separator, 0, at)
    return out


def _located(problem: Problem) -> str:
    """`` (file, where)`` of a problem found inside a CAD file, or nothing."""
    where = ", ".join(part for part in (problem.file, problem.where) if part)
    return f" ({where})" if where else ""


def _slide_to_partners(poses: dict[str, Array], along: set[str]) -> None:
    """A cylindrical face fixes an axis, not a point: its frame's origin goes to the point of
    the axis nearest its joint partner's origin (F_i_j_i <-> F_i_j_j), so the pair coincides."""
    for name in sorted(along):
        key = parse_frame_name(name)
        if not isinstance(key, JointFrameName):
            continue
        partner = f"F_{key.i}_{key.j}_{key.j if key.k == key.i else key.i}"
        if partner not in poses or (partner in along and partner > name):
            continue  # two faces: the second one slides onto the first's middle
        T = poses[name]
        z = T[:3, 2]
        T[:3, 3] += z * float(z @ (poses[partner][:3, 3] - T[:3, 3]))


def _tessellate(parts: list[CadPart], scale: float) -> trimesh.Trimesh | str:
    """One mesh of the parts' solids, or why there is none."""
    import trimesh

    if not ocp_available():
        return f"no mesh without OpenCASCADE ({INSTALL})"
    triangles = [t for part in parts for shape in part.solids() if (t := tessellate(shape))]
    if not triangles:
        return "; ".join(dict.fromkeys(part.contents() for part in parts))  # each reason once
    mesh = trimesh.util.concatenate([trimesh.Trimesh(*t, process=True) for t in triangles])
    mesh.apply_scale(scale)
    return cast(trimesh.Trimesh, mesh)


def cad_inertials(folder: Path, spec: Spec, densities: dict[int, float]) -> dict[int, Inertial]:
    """Exact mass properties (SI, CAD axes) of the CAD solids of every link given a density:
    integrals over the B-rep, not over its tessellation (cached like the meshes)."""
    if spec.cad is None:
        return {}
    cad = open_sources(folder, spec.cad)
    links = {link.name: link.index for link in spec.links}
    out = {}
    for link, names in spec.cad.parts.items():
        index = links[link]
        if index not in densities or any(n not in cad.parts for n in names):
            continue
        parts = [cad.parts[n] for n in names]
        entry = shape_cache.key("mass", densities[index], [p.fingerprint() for p in parts])
        value = shape_cache.cached_json(entry, partial(_mass, parts, densities[index]))
        if value is None:
            continue
        assert isinstance(value, dict)
        out[index] = Inertial(
            value["mass"],
            frozen(np.array(value["com"]) * MM),
            frozen(np.array(value["inertia"]) * MM**2),
        )
    return out


def _mass(parts: list[CadPart], density: float) -> dict | None:
    """Mass (kg), COM (mm), inertia (kg mm^2) of the parts' solids; None without solids."""
    if not ocp_available():
        return None
    solids = [shape for part in parts for shape in part.solids()]
    if not solids:
        return None
    masses, coms, inertias = zip(
        *(mass_properties(shape, density) for shape in solids), strict=True
    )
    total, com, inertia = combine(masses, coms, inertias)
    return {"mass": float(total), "com": com.tolist(), "inertia": inertia.tolist()}
