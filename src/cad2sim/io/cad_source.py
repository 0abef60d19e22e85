"""Frames and shapes from the CAD file a spec points at (``cad: {file: ...}``), instead of (or
beside) frames.csv and meshes/.

FreeCAD Assembly4 assemblies are read directly (:mod:`cad2sim.io.freecad`): the spec's ``frames:``
mapping names, for each two-frame frame, a coordinate system of the CAD, and ``cad.parts`` lists
the CAD parts each link is made of; their shapes are tessellated (OpenCASCADE) into a cache folder
inside the model folder, in the model's length unit.
"""

from __future__ import annotations

from pathlib import Path

import trimesh

from cad2sim.errors import ModelError, Problem
from cad2sim.io.frames_csv import FrameRow
from cad2sim.io.freecad import FcAssembly
from cad2sim.io.freecad_shapes import link_mesh, ocp_available
from cad2sim.io.spec import Spec

CACHE = ".cad2sim-cache"
MM = 0.001  # FreeCAD writes millimetres


def read_cad(
    folder: Path, spec: Spec, label: str
) -> tuple[list[FrameRow], dict[int, Path], list[Path], list[Problem]]:
    """Frame rows (SI), mesh files per link number, source files, and problems."""
    assert spec.cad is not None
    path = folder / spec.cad.file
    if path.suffix.lower() != ".fcstd":
        return (
            [],
            {},
            [],
            [
                Problem(
                    label,
                    "cad.file",
                    f"{spec.cad.file}: only FreeCAD .FCStd assemblies are read so far",
                )
            ],
        )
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
