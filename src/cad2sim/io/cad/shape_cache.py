"""What CAD shapes give — tessellated meshes and exact mass properties — cached by content.

Tessellating a CAD assembly takes seconds, so its results are kept, but never beside the model:
a model folder may be read-only or come from a stranger (a planted symlink there must not make
cad2sim write elsewhere).  The cache lives in the user's private ``shapes`` folder of
:mod:`cad2sim.ground.user_cache` (one another user could have written is not read), each entry
named by a SHA-256 of everything it depends on (the bytes of the CAD files a part's shapes come
from, the shapes' names and placements, the tessellation tolerance and the unit), so a changed
CAD file is a new entry and entries are never stale.  Entries are written atomically (a
temporary file renamed into place); an entry that is not a regular file (a symlink, a folder)
is ignored and replaced.  When the cache folder cannot be written, results are computed every
time.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from cad2sim.ground import files
from cad2sim.ground.user_cache import UntrustedFolderError, private_folder

if TYPE_CHECKING:
    import trimesh

VERSION = "1"  # of the entries' format: bump to invalidate every entry


def file_digest(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    stat = Path(path).stat()
    return _digest(Path(path).resolve(), stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=1024)
def _digest(path: Path, mtime_ns: int, size: int) -> str:
    """Remembered per process while the file is unchanged: an assembly reads its parts often."""
    digest = hashlib.sha256()
    with files.open_regular(path) as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def key(*parts: object) -> str:
    """An entry name from what it depends on (strings, numbers, nested lists of them)."""
    return hashlib.sha256(json.dumps([VERSION, *parts], default=str).encode()).hexdigest()


def cached_mesh(name: str, tessellate: Callable[[], trimesh.Trimesh | str]) -> Path | str:
    """The cached STL of entry ``name``, or why there is none; ``tessellate`` makes the mesh
    (or says why it cannot) when the entry is missing."""
    stl, none = _entry(name + ".stl"), _entry(name + ".none")
    if _regular(stl):
        return stl
    if _regular(none):
        return none.read_text()
    result = tessellate()
    if isinstance(result, str):
        _store(none, lambda path: path.write_text(result))
        return result
    return _store(stl, lambda path: result.export(path, file_type="stl"))


def cached_json(name: str, compute: Callable[[], object]) -> object:
    """The JSON entry ``name``, computed and stored when it is missing."""
    path = _entry(name + ".json")
    if _regular(path):
        return json.loads(path.read_text())
    value = compute()
    _store(path, lambda target: target.write_text(json.dumps(value)))
    return value


def _entry(name: str) -> Path:
    try:
        root = private_folder("shapes")
    except UntrustedFolderError:  # results computed every time rather than read from there
        root = Path(_private_folder().name)
    return root / name[:2] / name


def _regular(path: Path) -> bool:
    return path.is_file() and not path.is_symlink()


def _store(path: Path, write: Callable[[Path], object]) -> Path:
    """Write an entry atomically; without a writable cache, into a folder of this process."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        handle, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
        os.close(handle)
    except OSError:
        target = Path(_private_folder().name) / path.name
        write(target)
        return target
    try:
        write(Path(tmp))
        os.replace(tmp, path)  # replaces a planted symlink itself, never its target
    finally:
        if os.path.lexists(tmp):
            os.unlink(tmp)
    return path


@functools.cache
def _private_folder() -> tempfile.TemporaryDirectory:
    return tempfile.TemporaryDirectory(prefix="cad2sim-shapes-")  # removed when the process ends
