"""Frames and shapes from the CAD file a spec points at (``cad: {file: ...}``), instead of (or
beside) frames.csv and meshes/.

The spec's ``frames:`` mapping names, for each two-frame frame, a coordinate system of the CAD, and
``cad.parts`` lists the CAD parts each link is made of; their shapes are tessellated
(OpenCASCADE) into a cache folder inside the model folder, in the model's length unit, and a link
with a ``density`` in dynamics.yaml gets the exact mass properties of its solids.

- FreeCAD Assembly4 (.FCStd, :mod:`cad2sim.io.freecad`): frames ``<part>#<LCS>`` or
  ``Parent Assembly#<LCS>``, parts by App::Link name.
- STEP (.step/.stp, :mod:`cad2sim.io.step`): frames ``<file>#<name>`` of named
  AXIS2_PLACEMENT_3D, parts by instance (or product) name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import trimesh

from cad2sim.errors import ModelError, Problem
from cad2sim.io.frames_csv import FrameRow
from cad2sim.io.freecad import FcAssembly
from cad2sim.io.freecad_shapes import link_shapes
from cad2sim.io.occ import mass_properties, ocp_available, tessellate
from cad2sim.io.spec import Spec
from cad2sim.io.step import named_placements, read_step
from cad2sim.model.mass import combine
from cad2sim.model.model import Inertial, frozen
from cad2sim.transforms import Array

CACHE = ".cad2sim-cache"
MM = 0.001  # CAD files here are in millimetres
INSTALL = "pip install 'cad2sim[cad]'"


@dataclass(frozen=True)
class CadFile:
    """What the model needs from a CAD file, whatever its format."""

    path: Path
    frame: Callable[[str], Array]  # a CAD frame path -> its pose (mm); ModelError if unknown
    parts: dict[str, Callable[[], list[object]]]  # part name -> its solids (OpenCASCADE shapes)


def open_cad(path: Path) -> CadFile:
    """Open a FreeCAD or STEP file (ModelError naming the file when it cannot be read)."""
    suffix = path.suffix.lower()
    if suffix in (".step", ".stp"):
        if not ocp_available():
            raise ModelError([Problem(path.name, "", f"reading STEP needs OpenCASCADE: {INSTALL}")])
        parts = read_step(path)
        named = named_placements(path)

        def step_frame(cad_frame: str) -> Array:
            key = cad_frame.partition("#")[2]
            if key not in named:
                raise ModelError(
                    [
                        Problem(
                            path.name,
                            "",
                            f"has no named coordinate system "
                            f"{key!r}; it has "
                            f"{', '.join(named) or 'none'}",
                        )
                    ]
                )
            return named[key]

        return CadFile(path, step_frame, {p.name: partial(list, [p.shape]) for p in parts})
    if suffix != ".fcstd":
        raise ModelError(
            [Problem(path.name, "", "expected a FreeCAD .FCStd or a STEP .step/.stp file")]
        )
    assembly = FcAssembly(path)
    return CadFile(
        path,
        assembly.resolve,
        {link.name: partial(link_shapes, assembly, link) for link in assembly.links},
    )


def read_cad(
    folder: Path, spec: Spec, label: str
) -> tuple[list[FrameRow], dict[int, Path], list[Path], list[Problem]]:
    """Frame rows (SI), mesh files per link number, source files, and problems."""
    assert spec.cad is not None
    try:
        cad = open_cad(folder / spec.cad.file)
    except ModelError as error:
        return [], {}, [], list(error.problems)
    rows, problems = [], []
    for n, (name, cad_frame) in enumerate(spec.cad.frames.items()):
        try:
            T = cad.frame(cad_frame).copy()
        except ModelError as error:
            problems += [
                Problem(
                    label,
                    f"frames.{name}",
                    f"{cad_frame!r}: {p.message} ({p.file}{', ' + p.where if p.where else ''})",
                )
                for p in error.problems
            ]
            continue
        T[:3, 3] *= MM
        rows.append(FrameRow(name, T, n, file=label, where=f"frames.{name} ({cad_frame})"))
    meshes: dict[int, Path] = {}
    if spec.cad.parts and not ocp_available():
        problems.append(
            Problem(label, "cad.parts", f"tessellating CAD shapes needs OpenCASCADE: {INSTALL}")
        )
        return rows, meshes, [cad.path], problems
    links = {link.name: link.index for link in spec.links}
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
        triangles = [t for n in names for shape in cad.parts[n]() if (t := tessellate(shape))]
        if not triangles:
            continue
        mesh = trimesh.util.concatenate([trimesh.Trimesh(*t, process=True) for t in triangles])
        mesh.apply_scale(MM / spec.units.to_m)  # into the model's length unit, like meshes/
        target = folder / CACHE / "meshes" / f"{link}.stl"
        target.parent.mkdir(parents=True, exist_ok=True)
        mesh.export(target)
        meshes[links[link]] = target
    return rows, meshes, [cad.path], problems


def cad_inertials(folder: Path, spec: Spec, densities: dict[int, float]) -> dict[int, Inertial]:
    """Exact mass properties (SI, CAD axes) of the CAD solids of every link given a density:
    integrals over the B-rep, not over its tessellation."""
    if spec.cad is None or not ocp_available():
        return {}
    cad = open_cad(folder / spec.cad.file)
    links = {link.name: link.index for link in spec.links}
    out = {}
    for link, names in spec.cad.parts.items():
        index = links[link]
        if index not in densities or any(n not in cad.parts for n in names):
            continue
        solids = [shape for n in names for shape in cad.parts[n]()]
        if not solids:
            continue
        masses, coms, inertias = zip(
            *(mass_properties(shape, densities[index]) for shape in solids), strict=True
        )
        total, com, inertia = combine(masses, coms, inertias)
        out[index] = Inertial(total, frozen(com * MM), frozen(inertia * MM**2))
    return out
