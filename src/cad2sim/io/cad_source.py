"""Frames and shapes from the CAD file a spec points at (``cad: {file: ...}``), instead of (or
beside) frames.csv and meshes/.

The spec's ``frames:`` mapping names, for each two-frame frame, a coordinate system of the CAD, and
``cad.parts`` lists the CAD parts each link is made of; their shapes are tessellated
(OpenCASCADE) into a cache folder inside the model folder, in the model's length unit.

- FreeCAD Assembly4 (.FCStd, :mod:`cad2sim.io.freecad`): frames ``<part>#<LCS>`` or
  ``Parent Assembly#<LCS>``, parts by App::Link name.
- STEP (.step/.stp, :mod:`cad2sim.io.step`): frames ``#<name>`` of named AXIS2_PLACEMENT_3D, parts
  by instance (or product) name; a link with a ``density`` in dynamics.yaml gets the exact mass
  properties of its solids.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import trimesh

from cad2sim.errors import ModelError, Problem
from cad2sim.io.frames_csv import FrameRow
from cad2sim.io.freecad import FcAssembly
from cad2sim.io.freecad_shapes import link_mesh, link_shapes, ocp_available
from cad2sim.io.occ import mass_properties, tessellate
from cad2sim.io.spec import Spec
from cad2sim.io.step import named_placements, read_step
from cad2sim.model.model import Inertial, frozen

CACHE = ".cad2sim-cache"
MM = 0.001  # FreeCAD writes millimetres


def read_cad(
    folder: Path, spec: Spec, label: str
) -> tuple[list[FrameRow], dict[int, Path], list[Path], list[Problem]]:
    """Frame rows (SI), mesh files per link number, source files, and problems."""
    assert spec.cad is not None
    path = folder / spec.cad.file
    if path.suffix.lower() in (".step", ".stp"):
        return _read_step(folder, path, spec, label)
    if path.suffix.lower() != ".fcstd":
        message = f"{spec.cad.file}: expected a FreeCAD .FCStd or a STEP .step/.stp file"
        return [], {}, [], [Problem(label, "cad.file", message)]
    try:
        assembly = FcAssembly(path)
    except ModelError as error:
        return [], {}, [], list(error.problems)
    rows, problems = [], []
    for n, (name, cad_frame) in enumerate(spec.cad.frames.items()):
        try:
            T = assembly.resolve(cad_frame).copy()
        except ModelError as error:
            problems += [
                Problem(
                    label, f"frames.{name}", f"{cad_frame!r}: {p.message} ({p.file}, {p.where})"
                )
                for p in error.problems
            ]
            continue
        T[:3, 3] *= MM
        rows.append(FrameRow(name, T, n, file=label, where=f"frames.{name} ({cad_frame})"))
    meshes: dict[int, Path] = {}
    if spec.cad.parts and not ocp_available():
        problems.append(
            Problem(
                label,
                "cad.parts",
                "tessellating CAD shapes needs OpenCASCADE: pip install 'cad2sim[cad]'",
            )
        )
        return rows, meshes, [path], problems
    links = {link.name: link.index for link in spec.links}
    parts = {o.name: o for o in assembly.links}
    for link, names in spec.cad.parts.items():
        unknown = [n for n in names if n not in parts]
        if unknown:
            problems.append(
                Problem(
                    label,
                    f"cad.parts.{link}",
                    f"no parts {', '.join(unknown)} in {path.name}; it has {', '.join(parts)}",
                )
            )
            continue
        pieces = [m for m in (link_mesh(assembly, parts[n]) for n in names) if m is not None]
        if not pieces:
            continue
        mesh = trimesh.util.concatenate(pieces)
        mesh.apply_scale(MM / spec.units.to_m)  # into the model's length unit, like meshes/
        target = folder / CACHE / "meshes" / f"{link}.stl"
        target.parent.mkdir(parents=True, exist_ok=True)
        mesh.export(target)
        meshes[links[link]] = target
    return rows, meshes, [path], problems


def _read_step(
    folder: Path, path: Path, spec: Spec, label: str
) -> tuple[list[FrameRow], dict[int, Path], list[Path], list[Problem]]:
    assert spec.cad is not None
    if not ocp_available():
        return (
            [],
            {},
            [],
            [
                Problem(
                    label, "cad.file", "reading STEP needs OpenCASCADE: pip install 'cad2sim[cad]'"
                )
            ],
        )
    try:
        parts = read_step(path)
    except ModelError as error:
        return [], {}, [], list(error.problems)
    named = named_placements(path)
    rows, problems = [], []
    for n, (name, cad_frame) in enumerate(spec.cad.frames.items()):
        key = cad_frame.partition("#")[2]
        if key not in named:
            problems.append(
                Problem(
                    label,
                    f"frames.{name}",
                    f"{cad_frame!r}: {path.name} has no "
                    f"named coordinate system {key!r}; "
                    f"it has {', '.join(named) or 'none'}",
                )
            )
            continue
        T = named[key].copy()
        T[:3, 3] *= MM
        rows.append(FrameRow(name, T, n, file=label, where=f"frames.{name} ({cad_frame})"))
    by_name = {p.name: p for p in parts}
    links = {link.name: link.index for link in spec.links}
    meshes: dict[int, Path] = {}
    for link, names in spec.cad.parts.items():
        unknown = [n for n in names if n not in by_name]
        if unknown:
            problems.append(
                Problem(
                    label,
                    f"cad.parts.{link}",
                    f"no parts {', '.join(unknown)} in {path.name}; it has {', '.join(by_name)}",
                )
            )
            continue
        pieces = [
            trimesh.Trimesh(*t)
            for t in (tessellate(by_name[n].shape) for n in names)
            if t is not None
        ]
        if pieces:
            mesh = trimesh.util.concatenate(pieces)
            mesh.apply_scale(MM / spec.units.to_m)
            target = folder / CACHE / "meshes" / f"{link}.stl"
            target.parent.mkdir(parents=True, exist_ok=True)
            mesh.export(target)
            meshes[links[link]] = target
    return rows, meshes, [path], problems


def cad_inertials(folder: Path, spec: Spec, densities: dict[int, float]) -> dict[int, Inertial]:
    """Exact mass properties (SI, CAD axes) of the CAD solids of every link given a density:
    integrals over the B-rep, not over its tessellation."""
    if spec.cad is None or not ocp_available():
        return {}
    path = folder / spec.cad.file
    if path.suffix.lower() in (".step", ".stp"):
        shapes = {p.name: [p.shape] for p in read_step(path)}
    else:
        assembly = FcAssembly(path)
        shapes = {link.name: link_shapes(assembly, link) for link in assembly.links}
    links = {link.name: link.index for link in spec.links}
    out = {}
    for link, names in spec.cad.parts.items():
        index = links[link]
        if index not in densities or any(n not in shapes for n in names):
            continue
        solids = [shape for n in names for shape in shapes[n]]
        if not solids:
            continue
        masses, coms, inertias = zip(
            *(mass_properties(shape, densities[index]) for shape in solids), strict=True
        )
        total = sum(masses)
        com = sum(m * c for m, c in zip(masses, coms, strict=True)) / total
        inertia = np.zeros((3, 3))
        for m, c, I in zip(masses, coms, inertias, strict=True):
            d = c - com
            inertia += I + m * (d @ d * np.eye(3) - np.outer(d, d))  # parallel-axis theorem
        out[index] = Inertial(total, frozen(com * MM), frozen(inertia * MM**2))
    return out
