"""Find ``meshes/<link name>.stl|.obj|.ply``: one shape per link, in CAD coordinates and units."""

from __future__ import annotations

from pathlib import Path

import trimesh

from cad2sim.errors import Problem
from cad2sim.model.model import Link

EXTENSIONS = (".stl", ".obj", ".ply")


def find_meshes(
    folder: Path, label: str, links: tuple[Link, ...]
) -> tuple[dict[int, Path], list[Problem]]:
    """Map link numbers to their mesh file; every file must belong to a link and be readable."""
    if not folder.is_dir():
        return {}, []
    by_name = {link.name: link.index for link in links}
    meshes: dict[int, Path] = {}
    problems: list[Problem] = []
    for path in sorted(folder.iterdir()):
        if path.name.startswith(".") or path.is_dir():
            continue
        where = f"{label}/{path.name}"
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
        try:
            mesh = trimesh.load(path, force="mesh")
        except Exception as error:
            problems.append(Problem(where, "", f"cannot be read as a mesh: {error}"))
            continue
        if len(getattr(mesh, "faces", ())) == 0:
            problems.append(Problem(where, "", "holds no triangles"))
            continue
        meshes[index] = path
    return meshes, problems
