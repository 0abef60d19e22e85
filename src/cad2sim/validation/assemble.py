"""Load a model folder: find its files, run the readers, validate, and build the Model.

A folder holds ``mechanism.yaml`` or ``mechanism.py`` (not both), ``frames.csv``, and optionally
``dynamics.yaml`` and ``meshes/``.  Every problem in every file is collected before raising.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cad2sim.ground import files
from cad2sim.ground.errors import ModelError, Problem
from cad2sim.io.cad.source import cad_inertials, read_cad
from cad2sim.io.dynamics import parse_dynamics, read_dynamics
from cad2sim.io.frames_csv import FrameRow, read_frames
from cad2sim.io.freecad.live import FROM_CAD, live_spec
from cad2sim.io.meshes import OpenMeshError, find_meshes, mesh_inertial
from cad2sim.io.spec.parse import Spec, parse_spec
from cad2sim.io.spec.python import read_python_spec
from cad2sim.io.spec.yaml_file import read_yaml
from cad2sim.model.model import Coupling, Inertial, Model, Substructure
from cad2sim.model.naming import InterestFrameName, parse_frame_name
from cad2sim.validation.checks import (
    check_couplings,
    check_frames,
    check_substructures,
    check_tree,
)
from cad2sim.validation.loops import resolve_loops

SPEC_YAML = "mechanism.yaml"
SPEC_PYTHON = "mechanism.py"
FRAMES = "frames.csv"
DYNAMICS = "dynamics.yaml"
MESHES = "meshes"


def load_model(folder: str | Path, trust: bool = False) -> Model:
    """Read and validate the model folder; raise :class:`ModelError` listing every problem.

    ``trust``: import solver modules that came with the folder (``module:Class`` beside a YAML
    spec); a ``mechanism.py`` spec is code already and is always trusted.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ModelError(
            [
                Problem(
                    str(folder),
                    "",
                    "is not a folder; a model is a folder with "
                    f"{SPEC_YAML} (or {SPEC_PYTHON}) and {FRAMES}",
                )
            ]
        )
    raw, problems = _read_spec(folder)
    live_rows: list[FrameRow] = []
    if _joints_from_cad(raw):
        raw, live_rows, live_problems = live_spec(raw, folder)
        problems += live_problems
    spec, spec_problems = parse_spec(raw, _spec_label(folder)) if raw is not None else (None, [])
    problems += spec_problems
    if spec is None:
        problems += _frames_file_problems(folder)
        raise ModelError(problems)
    sources = [
        folder / name
        for name in (SPEC_YAML, SPEC_PYTHON, FRAMES, DYNAMICS)
        if files.is_present(folder / name)
    ]
    rows: list[FrameRow] = []
    if files.is_present(folder / FRAMES):
        rows, frame_problems = read_frames(folder / FRAMES, FRAMES, spec.units)
        problems += frame_problems
    elif spec.cad is None:
        problems += _frames_file_problems(folder)
    rows += live_rows
    cad_meshes: dict[int, Path] = {}
    no_mesh: dict[int, str] = {}
    if spec.cad is not None:
        shapes, cad_problems = read_cad(folder, spec, _spec_label(folder))
        cad_rows, cad_meshes, no_mesh = shapes.rows, shapes.meshes, shapes.no_mesh
        listed = {row.name for row in rows}
        problems += [
            Problem(
                _spec_label(folder),
                f"frames.{row.name}",
                f"is also in {FRAMES}; give each frame once",
            )
            for row in cad_rows
            if row.name in listed
        ]
        rows += cad_rows
        sources += shapes.sources
        problems += cad_problems
    inertials: dict[int, Inertial] = {}
    densities: dict[int, float] = {}
    if files.is_present(folder / DYNAMICS):
        inertials, densities, dynamics_problems = read_dynamics(
            folder / DYNAMICS, DYNAMICS, spec.units, spec.links
        )
        problems += dynamics_problems
        try:  # even with other problems, so that a density is not blamed on the mesh
            exact = cad_inertials(folder, spec, densities)
        except ModelError:  # the CAD file cannot be read: read_cad said so
            exact = {}
        inertials.update(exact)  # solids with a density: exact B-rep mass properties
        densities = {k: v for k, v in densities.items() if k not in exact}
    meshes, mesh_problems = find_meshes(folder / MESHES, MESHES, spec.links)
    problems += mesh_problems
    for link, path in cad_meshes.items():
        if link in meshes:
            problems.append(
                Problem(
                    f"{MESHES}/{meshes[link].name}",
                    "",
                    "this link's shape comes from the CAD file too; keep one",
                )
            )
        meshes[link] = path
    names = {link.index: link.name for link in spec.links}
    for link, density in densities.items():
        inertial, problem = _density_inertial(
            meshes.get(link), no_mesh.get(link), spec.units.to_m, density, names[link]
        )
        problems += [problem] if problem else []
        if inertial is not None:
            inertials[link] = inertial
    return _assemble(
        spec,
        _spec_label(folder),
        rows,
        FRAMES if files.is_present(folder / FRAMES) else _spec_label(folder),
        problems,
        inertials=inertials,
        meshes=meshes,
        no_mesh=no_mesh,
        sources=tuple(sources),
        digests=tuple(_digest(p) for p in sources),
        folder=folder,
        trust=trust or _spec_label(folder) == SPEC_PYTHON,
    )


def _digest(path: Path) -> str:
    """A source's SHA-256 as it was read ("" where it cannot be read now: its reader said why)."""
    try:
        return files.sha256(path)
    except files.UnreadableFileError:
        return ""


def build_model(
    spec: Mapping[str, Any],
    frames: Mapping[str, Any],
    resolve_loops: bool = True,
    dynamics: Mapping[str, Any] | None = None,
) -> Model:
    """Build a Model from memory: a spec mapping as in ``mechanism.yaml`` and frame poses.

    Args:
        spec: The same fields as ``mechanism.yaml``.
        frames: Frame name -> (4, 4) pose at the zero configuration, lengths in the spec's units.
        resolve_loops: Check each substructure's inputs and make its solver; off only for a
            model whose inputs are still to be chosen (drafts), which no Mechanism may use.
        dynamics: The same fields as ``dynamics.yaml`` (mass properties, no densities).
    """
    parsed, problems = parse_spec(spec, "spec")
    if parsed is None:
        raise ModelError(problems)
    inertials: dict[int, Inertial] = {}
    if dynamics:
        inertials, densities, dynamics_problems = parse_dynamics(
            dict(dynamics), "dynamics", parsed.units, parsed.links
        )
        problems += dynamics_problems
        problems += [
            Problem("dynamics", f"link {link}", "a density needs the link's mesh: give its mass")
            for link in densities
        ]
    rows = []
    for n, (name, pose) in enumerate(frames.items()):
        T = np.array(pose, dtype=float)
        if T.shape != (4, 4) or not np.isfinite(T).all():
            problems.append(
                Problem("frames", name, f"expected a finite 4x4 pose, found shape {T.shape}")
            )
            continue
        T[:3, 3] *= parsed.units.to_m
        rows.append(FrameRow(name, T, n + 1))
    return _assemble(
        parsed,
        "spec",
        rows,
        "frames",
        problems,
        trust=True,
        resolve=resolve_loops,
        inertials=inertials,
    )


def _assemble(
    spec: Spec,
    spec_label: str,
    rows: list[FrameRow],
    frames_label: str,
    problems: list[Problem],
    trust: bool,
    resolve: bool = True,
    **files: Any,
) -> Model:
    """Run the cross-file checks, raise every problem found, or build the Model.

    ``files`` are the optional parts read from a folder: inertials, meshes, sources, folder.
    """
    frames, frame_problems = check_frames(rows, spec, frames_label)
    tree, tree_problems = check_tree(spec, spec_label)
    substructures: tuple[Substructure, ...] = ()
    couplings: tuple[Coupling, ...] = ()
    if not tree_problems and not spec.unreadable_joints:
        substructures, loop_problems = check_substructures(spec, tree, spec_label)
        tree_problems += loop_problems
        couplings, coupling_problems = check_couplings(spec, substructures, spec_label)
        tree_problems += coupling_problems
    names = (
        {f.name for f in frames if isinstance(parse_frame_name(f.name), InterestFrameName)}
        if spec.end_effectors
        else set()
    )
    for effector in spec.end_effectors:
        if effector.frame not in names:
            frame_problems.append(
                Problem(
                    spec_label,
                    f"end_effectors.{effector.frame}",
                    "is not a frame of interest of the model",
                )
            )
    problems = problems + frame_problems + tree_problems
    if problems:
        raise ModelError(problems)
    model = Model(
        name=spec.name,
        units=spec.units,
        links=spec.links,
        joints=spec.joints,
        tree=tree,
        frames=frames,
        tolerances=spec.tolerances,
        substructures=substructures,
        end_effectors=spec.end_effectors,
        couplings=couplings,
        draft=spec.draft,
        **files,
    )
    if not resolve:
        return model
    model, loop_problems = resolve_loops(model, spec_label, trust)
    if loop_problems:
        raise ModelError(loop_problems)
    return model


def _density_inertial(
    mesh: Path | None, no_mesh: str | None, to_m: float, density: float, name: str
) -> tuple[Inertial | None, Problem | None]:
    """A link's mass properties from its mesh and a density, or the problem in the way."""
    where = f"link {name}"
    if mesh is None:
        why = f" (its CAD parts gave none: {no_mesh})" if no_mesh else ""
        return None, Problem(DYNAMICS, where, f"a density needs a mesh, but the link has none{why}")
    label = mesh.name if mesh.parent.name == MESHES else "its tessellated CAD parts"
    try:
        return mesh_inertial(mesh, to_m, density), None
    except OpenMeshError as error:
        return None, Problem(DYNAMICS, where, f"density: {label}: {error}")


def _spec_label(folder: Path) -> str:
    return SPEC_PYTHON if files.is_present(folder / SPEC_PYTHON) else SPEC_YAML


def _joints_from_cad(raw: object) -> bool:
    cad = raw.get("cad") if isinstance(raw, Mapping) else None
    return isinstance(cad, Mapping) and cad.get("joints") == FROM_CAD


def _read_spec(folder: Path) -> tuple[Any, list[Problem]]:
    has_yaml = files.is_present(folder / SPEC_YAML)
    has_python = files.is_present(folder / SPEC_PYTHON)
    if has_yaml and has_python:
        return None, [
            Problem(
                str(folder), "", f"has both {SPEC_YAML} and {SPEC_PYTHON}; keep exactly one spec"
            )
        ]
    if has_yaml:
        return read_yaml(folder / SPEC_YAML, SPEC_YAML)
    if has_python:
        return read_python_spec(folder / SPEC_PYTHON, SPEC_PYTHON)
    return None, [Problem(str(folder), "", f"has no spec: expected {SPEC_YAML} or {SPEC_PYTHON}")]


def _frames_file_problems(folder: Path) -> list[Problem]:
    if files.is_present(folder / FRAMES):
        return []
    return [Problem(str(folder), "", f"has no {FRAMES} (the frames exported from CAD)")]
