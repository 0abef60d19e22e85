"""Find ``meshes/<link name>.stl|.obj|.ply`` (one shape per link, in CAD coordinates and units)
and integrate the mass properties of a mesh given a density.

trimesh is imported where a mesh is read, so that ``import cad2sim`` stays light.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, cast

from cad2sim.ground import files
from cad2sim.ground.errors import Problem
from cad2sim.ground.transforms import Array
from cad2sim.io.cad import shape_cache
from cad2sim.model.mass import combine
from cad2sim.model.model import Inertial, Link, frozen

if TYPE_CHECKING:
    import trimesh

EXTENSIONS = (".stl", ".obj", ".ply")


def find_meshes(
    folder: Path, label: str, links: tuple[Link, ...]
) -> tuple[dict[int, Path], list[Problem]]:
    """Map link numbers to their mesh file; every file must belong to a link and be a readable
    regular file inside the model folder (``folder``'s parent)."""
    if not folder.is_dir():
        return {}, []
    by_name = {link.name: link.index for link in links}
    meshes: dict[int, Path] = {}
    problems: list[Problem] = []
    for path in sorted(folder.iterdir()):
        if path.name.startswith(".") or path.is_dir():
            continue
        where = f"{label}/{path.name}"
        refused = files.problem(path, inside=folder.parent)
        if refused is not None:
            problems.append(Problem(where, "", refused))
            continue
        if path.suffix.lower() not in EXTENSIONS:
            problems.append(
                Problem(where, "", f"unsupported mesh type; expected {', '.join(EXTENSIONS)}")
            )
            continue
        index = by_name.get(path.stem)
        if index is None:
            problems.append(
                Problem(
                    where,
                    "",
                    f"belongs to no link: the name must be a link's ({', '.join(by_name)})",
                )
            )
            continue
        if index in meshes:
            problems.append(
                Problem(
                    where,
                    "",
                    f"link {path.stem} already has {meshes[index].name}; one mesh per link",
                )
            )
            continue
        entry = shape_cache.key("mesh check", shape_cache.file_digest(path), path.suffix.lower())
        problem = shape_cache.cached_json(entry, partial(_mesh_problem, path))
        if problem:
            problems.append(Problem(where, "", str(problem)))
            continue
        meshes[index] = path
    return meshes, problems


def _mesh_problem(path: Path) -> str:
    """What is wrong with a mesh file ("" when it holds triangles); cached by content, so that
    a second load of the model needs no trimesh."""
    import trimesh

    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as error:  # trimesh raises many kinds on files it cannot read
        return f"cannot be read as a mesh: {error}"
    return "" if len(getattr(mesh, "faces", ())) else "holds no triangles"


class OpenMeshError(ValueError):
    """A mesh with parts that are not closed has no volume to take mass from."""


def mass_from_mesh(mesh: trimesh.Trimesh, density: float) -> tuple[float, Array, Array]:
    """Mass, COM and inertia about the COM (the mesh's units and axes) of a mesh of closed
    parts at ``density``: every part integrated, combined by the parallel-axis theorem."""
    parts = mesh.split(only_watertight=False) if len(mesh.faces) else []
    open_parts = [p for p in parts if not p.is_watertight]
    if not parts or open_parts:
        raise OpenMeshError(
            f"{len(open_parts)} of its {len(parts)} part(s) are not closed, so it has no "
            f"volume to compute mass from; close the mesh or give mass, com and inertia"
        )
    masses, coms, inertias = [], [], []
    for part in parts:
        if part.volume < 0:
            part.invert()  # inside-out normals
        masses.append(part.volume * density)
        coms.append(part.center_mass)
        inertias.append(part.moment_inertia * density)
    return combine(masses, coms, inertias)


def mesh_inertial(path: Path, to_m: float, density: float) -> Inertial:
    """SI mass properties, CAD axes, of a mesh file in model units at ``density`` (kg/m^3);
    cached by the file's content.  Raises OpenMeshError (or what trimesh raises on a file it
    cannot read)."""

    def compute() -> dict:
        import trimesh

        mesh = cast(trimesh.Trimesh, trimesh.load(path, force="mesh"))
        mesh.apply_scale(to_m)
        mass, com, inertia = mass_from_mesh(mesh, density)
        return {"mass": float(mass), "com": com.tolist(), "inertia": inertia.tolist()}

    entry = shape_cache.key("mesh mass", shape_cache.file_digest(path), to_m, density)
    value = shape_cache.cached_json(entry, compute)
    assert isinstance(value, dict)
    return Inertial(value["mass"], frozen(value["com"]), frozen(value["inertia"]))
