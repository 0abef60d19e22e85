"""Mesh files a robot description names: found (``package://``, ``file://``, relative paths),
vetted (never outside the description's and the packages' folders, never a FIFO or device),
read once however many links share them, and shapes made from primitives — one rule for every
robot format."""

from __future__ import annotations

import io
import os
import re
from functools import lru_cache
from itertools import islice
from pathlib import Path
from typing import TYPE_CHECKING

from cad2sim.ground import files
from cad2sim.ground.text import inert, shown_name
from cad2sim.ground.transforms import Array

if TYPE_CHECKING:
    import trimesh

REFUSED = "outside the robot's folder and the package folders: refused"


def resolve(filename: str, source: Path, package_dirs: tuple[Path, ...]) -> Path | str:
    """The file a mesh reference names: ``package://pkg/...`` in the package ``pkg``
    (:func:`package_roots`), ``file://`` or a path beside ``source``.  A string says why there
    is none: missing (a note, naming the file and where it was looked for), or — for a file
    that is there — one that leaves the package (or the description's and the packages'
    folders) through ``../``, a symlink or an absolute path: refused."""
    base = source.resolve().parent
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        # package:///path (no package: onshape-to-robot writes it) is the file's own folder,
        # or the package it lies in, or the folder holding that package (a ROS share/)
        roots = _unnamed_roots(base) if not package else package_roots(package, base, package_dirs)
        for root in roots:
            raw = root / rest
            if not raw.exists():
                continue
            candidate = raw.resolve()
            return candidate if candidate.is_relative_to(root.resolve()) else REFUSED
        if roots:
            return f"{shown_name(rest)} is not in package {shown_name(package)} ({roots[0]})"
        return (
            f"package {shown_name(package)} not found beside the file or in a --package-dir "
            "(a folder of that name, or whose package.xml names it)"
        )
    raw = Path(filename[len("file://") :]) if filename.startswith("file://") else base / filename
    if not raw.exists():
        return "no such file"
    candidate = raw.resolve()
    allowed = [base, *(d.resolve() for d in package_dirs)]
    if not any(candidate.is_relative_to(root) for root in allowed):
        return REFUSED
    return candidate  # ground.files says whether it is a regular file


def package_roots(package: str, base: Path, package_dirs: tuple[Path, ...]) -> list[Path]:
    """The folders that are ROS package ``package``, as ROS finds them: a ``--package-dir``
    that is it or holds it, else the description's own folder or an ancestor that is it, or a
    sibling of one.  A folder is the package when its ``package.xml`` names it (a repository
    checkout named otherwise, ``ur_description-main``, included) or, given by the user, when it
    has the package's name.  A folder found beside the file must hold a package.xml and be no
    symlink: ``/`` holds ``tmp``, and a folder shipped beside a robot may point anywhere."""
    found: list[Path] = []
    for folder in package_dirs:  # the user's word: followed as given
        inside = [folder, *_subfolders(folder)]
        found += [d for d in inside if d.name == package or declared_name(d) == package]
    for ancestor in (base, *base.parents):
        if declared_name(ancestor) == package or (
            ancestor.name == package and (ancestor / "package.xml").is_file()
        ):
            found.append(ancestor)
        sibling = ancestor / package
        if sibling.is_dir() and not sibling.is_symlink() and declared_name(sibling) == package:
            found.append(sibling)
    return list(dict.fromkeys(found))


def _unnamed_roots(base: Path) -> list[Path]:
    """Where a ``package:///path`` with no package name is looked for."""
    packages = [a for a in (base, *base.parents) if declared_name(a) is not None]
    return list(dict.fromkeys([base, *packages, *(p.parent for p in packages)]))


def declared_name(folder: Path) -> str | None:
    """The ``<name>`` a folder's package.xml gives it, if it has a readable one."""
    manifest = folder / "package.xml"
    if not manifest.is_file() or manifest.is_symlink():
        return None
    try:
        text = files.read_text(manifest, limit=1 << 20)
    except (OSError, UnicodeDecodeError):
        return None
    match = re.search(r"<name>\s*([^<\s]+)\s*</name>", text)
    return match.group(1) if match else None


def _subfolders(folder: Path, most: int = 1000) -> list[Path]:
    """A --package-dir's folders (a workspace's src/), at most ``most``, in name order."""
    try:
        entries = sorted(islice(os.scandir(folder), 10 * most), key=lambda e: e.name)[:most]
    except OSError:
        return []
    return [Path(e.path) for e in entries if e.is_dir()]


def refusal(filename: str, source: Path, package_dirs: tuple[Path, ...]) -> str | None:
    """Why a stranger's file must not make cad2sim read the mesh it names (out of the allowed
    folders, or not a regular file); None for a mesh that is fine or merely missing (a note)."""
    found = resolve(filename, source, package_dirs)
    if isinstance(found, str):
        return found if found == REFUSED else None
    return files.problem(found) if found.exists() else None


def mesh_shape(
    filename: str, scale: Array, source: Path, package_dirs: tuple[Path, ...], notes: list[str]
) -> trimesh.Trimesh | None:
    """The mesh a reference names, scaled, in its own coordinates; None and a note saying why
    where there is none."""
    found = resolve(filename, source, package_dirs)
    if isinstance(found, str):
        notes.append(f"mesh {label(filename)} not imported: {found}")
        return None
    status = found.stat()
    loaded = _mesh_file(found, status.st_mtime_ns, status.st_size)
    if isinstance(loaded, str):
        notes.append(f"mesh {label(filename)} not imported: {loaded}")
        return None
    mesh = loaded.copy()
    mesh.apply_scale(scale)
    return mesh


def primitive(kind: str, size: tuple[float, ...]) -> trimesh.Trimesh:
    """A box (x, y, z), cylinder (radius, length along z) or sphere (radius) as a mesh about
    its centre."""
    import trimesh

    if kind == "box":
        return trimesh.creation.box(extents=size)
    if kind == "cylinder":
        return trimesh.creation.cylinder(radius=size[0], height=size[1])
    return trimesh.creation.icosphere(radius=size[0])


@lru_cache(maxsize=256)
def _mesh_file(path: Path, mtime: int, size: int) -> trimesh.Trimesh | str:
    """The mesh in ``path``, read once however many links share it (a quadruped's four legs),
    or why it cannot be read (a stranger's mesh: any reader failure is a reason, not a crash);
    ``mtime`` and ``size`` key the cache, so a changed file is read again."""
    import trimesh

    try:
        data = files.read_bytes(path)
    except files.UnreadableFileError as error:
        return str(error)
    try:
        kind = path.suffix[1:].lower()
        mesh = trimesh.load(io.BytesIO(data), file_type=kind, force="mesh", process=False)
    except Exception as error:
        return inert(f"{type(error).__name__}: {error}")[:160]
    if not isinstance(mesh, trimesh.Trimesh) or mesh.is_empty:
        return "no triangles"
    return mesh


def label(filename: str) -> str:
    """A mesh reference as a note shows it: its end, where the file's own name is."""
    text = inert(filename)
    return text if len(text) <= 100 else "..." + text[-97:]


def inside_folder(
    base: Path, reference: str, top: Path, folder: bool = False
) -> tuple[Path, str | None]:
    """The one rule for a file a model names that an engine will open (an MJCF include or
    asset, an SDFormat include or mesh): ``reference`` (relative to ``base``) resolved, or why
    it is refused — absolute, outside the model's folder ``top`` (``../``, a symlink), or not a
    regular file (a folder, for ``folder``)."""
    if not reference:
        return base, "names no file"
    if Path(reference).is_absolute():
        return base, "an absolute path: refused (a model's files stay in its folder)"
    target = (base / reference).resolve()
    if not target.is_relative_to(top):
        return target, "leaves the model's folder (../ or a symlink): refused"
    if folder:
        return target, None if target.is_dir() else "is not a folder"
    return target, files.problem(target)


def vetted_tree(copies: dict[Path, bytes], top: Path, into: Path, main: Path) -> Path:
    """The files a gate let through (resolved path -> the bytes it read), written into
    ``into`` in their layout under the model's folder ``top``, for an engine to open instead of
    the originals; returns the copy of ``main``."""
    for file, data in copies.items():
        target = into / file.relative_to(top)
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    return into / main.resolve().relative_to(top)
