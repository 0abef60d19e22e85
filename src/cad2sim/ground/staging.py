"""Putting a staged output in place: whole or not at all, and never over files cad2sim did not
write.

Everything is written into a staging folder first.  Installing then checks every target before
touching any: a file that exists and is not listed in the folder's manifest (the files an earlier
cad2sim run wrote there) is refused unless ``force``; a folder where a file is meant is refused;
an output inside the model folder is refused.  Then the old files are moved aside, the new ones
moved in, files of the previous run that this one no longer writes are removed, and the manifest
is rewritten; a failure on the way puts the old files back.
"""

from __future__ import annotations

import contextlib
import hashlib
import hmac
import json
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from cad2sim.ground import files
from cad2sim.ground.errors import ExportError
from cad2sim.ground.text import inert
from cad2sim.ground.user_cache import secret_key

MANIFEST = ".cad2sim-manifest.json"

# What a SIGTERM must clean up: this process's staging folders, and whether an install is moving
# files right now (then the stop waits for it to finish or roll back).  Raising from the signal
# handler is not enough: libraries catch BaseException (trimesh while it imports its optional
# parts), which would swallow the stop.
_staging: set[Path] = set()
_installing = False
_stop_requested: int | None = None


@contextlib.contextmanager
def staged(parent: Path, prefix: str) -> Iterator[Path]:
    """A staging folder in ``parent`` (beside the output, so the final moves are renames),
    removed afterwards whatever happens, SIGTERM included."""
    parent.mkdir(parents=True, exist_ok=True)
    path = Path(tempfile.mkdtemp(dir=parent, prefix=prefix))
    _staging.add(path)
    try:
        yield path
    finally:
        shutil.rmtree(path, ignore_errors=True)
        _staging.discard(path)


def busy() -> bool:
    """Whether this process has staging folders (so a stop must clean them up)."""
    return bool(_staging)


def terminate(signum: int, frame: object) -> None:
    """SIGTERM: remove every staging folder and exit at once — unless files are being moved into
    place, then right after that step finishes (or is rolled back)."""
    global _stop_requested
    if _installing:
        _stop_requested = signum
        return
    _exit(signum)


def _exit(signum: int) -> None:
    for path in list(_staging):
        shutil.rmtree(path, ignore_errors=True)
    os._exit(128 + signum)


def check_output(folder: Path, model_folder: Path | None) -> None:
    """Refuse an output folder that is, or is inside, the model folder (exports would overwrite
    the model's own meshes)."""
    if model_folder is None:
        return
    target, model = folder.resolve(), model_folder.resolve()
    if target == model or model in target.parents:
        raise ExportError(
            f"the output {inert(str(folder))} is inside the model folder "
            f"{inert(str(model_folder))}: writing there would overwrite the model's own files; "
            f"choose a folder outside it"
        )


def install(staging: Path, folder: Path, force: bool = False) -> list[Path]:
    """Move every file of ``staging`` into ``folder`` as one step; returns the installed files.

    Raises:
        ExportError: a target is a folder, or a file cad2sim did not write (without ``force``).
    """
    if folder.is_symlink() or (folder.exists() and not folder.is_dir()):
        what = "a symlink" if folder.is_symlink() else "a file"
        raise ExportError(
            f"not writing into {inert(str(folder))}: it is {what}, not a folder (a symlink is "
            "not followed: give the folder it points to, if that is meant)"
        )
    new = sorted(p.relative_to(staging) for p in staging.rglob("*") if p.is_file())
    previous = _manifest(folder)
    problems = []
    for relative in new:
        target = folder / relative
        for parent in [*reversed(relative.parents[:-1])]:
            if (folder / parent).is_symlink():
                problems.append(
                    f"{inert(str(folder / parent))} is a symlink where a folder is meant "
                    f"(not followed: files are written inside the output folder only)"
                )
            elif (folder / parent).exists() and not (folder / parent).is_dir():
                problems.append(f"{inert(str(folder / parent))} is a file where a folder is meant")
        if target.is_dir() and not target.is_symlink():
            problems.append(f"{inert(str(target))} is a folder where a file is meant")
        elif (target.exists() or target.is_symlink()) and relative not in previous and not force:
            problems.append(f"{inert(str(target))} exists and was not written by cad2sim")
        elif relative in previous and not force and _changed(folder, relative, previous[relative]):
            problems.append(f"{inert(str(target))} was changed since cad2sim wrote it")
    if problems:
        raise ExportError(
            f"not writing into {inert(str(folder))}: {'; '.join(sorted(set(problems)))} "
            f"(use --force to replace files cad2sim did not write)"
        )
    written = set(new)
    stale = [  # files of the last run this one does not write: removed, unless changed since
        p
        for p, digest in previous.items()
        if p not in written and _reachable(folder, p) and (force or not _changed(folder, p, digest))
    ]
    folder.mkdir(parents=True, exist_ok=True)
    global _installing
    _installing = True
    backup = Path(tempfile.mkdtemp(dir=folder, prefix=".cad2sim-old-"))
    moved: list[Path] = []  # targets whose old version is in the backup
    placed: list[Path] = []
    try:
        for relative in [*new, *stale]:
            target = folder / relative
            if target.exists() or target.is_symlink():
                (backup / relative).parent.mkdir(parents=True, exist_ok=True)
                os.replace(target, backup / relative)  # a symlink is moved, never followed
                moved.append(relative)
        for relative in new:
            target = folder / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(staging / relative, target)
            placed.append(relative)
        _write_manifest(folder, new)
    except BaseException:
        for relative in placed:
            (folder / relative).unlink(missing_ok=True)
        for relative in moved:
            os.replace(backup / relative, folder / relative)
        raise
    finally:
        shutil.rmtree(backup, ignore_errors=True)
        _installing = False
        if _stop_requested is not None:
            _exit(_stop_requested)
    return [folder / relative for relative in new]


def _manifest(folder: Path) -> dict[Path, str]:
    """The files an earlier cad2sim run of this user's wrote into ``folder``, with the SHA-256
    each had then: none when there is no manifest, it cannot be read, or its signature is not
    this user's key's (a manifest that came with a folder from elsewhere decides nothing)."""
    path = folder / MANIFEST
    try:
        data = json.loads(files.read_text(path, limit=1 << 20))
        listed, signature = data["files"], data["signature"]
    except (OSError, ValueError, KeyError, TypeError, RecursionError):  # nested: a bomb
        return {}
    if not (
        isinstance(listed, dict)
        and all(isinstance(k, str) and isinstance(v, str) for k, v in listed.items())
    ):
        return {}
    if not isinstance(signature, str) or not hmac.compare_digest(
        signature.encode("utf-8", "surrogateescape"), _sign(listed).encode()
    ):
        return {}
    out = {}
    for item, digest in listed.items():
        relative = Path(item)
        if not relative.is_absolute() and ".." not in relative.parts:  # only inside the folder
            out[relative] = digest
    return out


def _changed(folder: Path, relative: Path, digest: str) -> bool:
    """Whether a file cad2sim wrote has been changed since (then it is the user's too)."""
    target = folder / relative
    if target.is_symlink() or not target.is_file():
        return False
    return _digest(target) != digest


def _digest(path: Path) -> str:
    with open(path, "rb") as handle:
        return hashlib.file_digest(handle, "sha256").hexdigest()


def _reachable(folder: Path, relative: Path) -> bool:
    """Whether ``folder / relative`` is a file (or a symlink, which is moved, never followed)
    reached through real folders only: a listed ``esc/notes.txt`` under a planted symlink
    ``esc -> ../victim`` is not."""
    if relative.is_absolute() or ".." in relative.parts:
        return False
    for parent in [*reversed(relative.parents[:-1])]:
        if (folder / parent).is_symlink() or not (folder / parent).is_dir():
            return False
    target = folder / relative
    return target.is_symlink() or target.is_file()


def _sign(listed: dict[str, str]) -> str:
    message = json.dumps(listed, separators=(",", ":"), sort_keys=True).encode()
    return hmac.new(secret_key(), message, hashlib.sha256).hexdigest()


def _write_manifest(folder: Path, written: list[Path]) -> None:
    listed = {p.as_posix(): _digest(folder / p) for p in written}
    handle, tmp = tempfile.mkstemp(dir=folder, prefix=".cad2sim-manifest-")
    with os.fdopen(handle, "w") as stream:
        json.dump({"written by": "cad2sim", "files": listed, "signature": _sign(listed)}, stream)
    os.replace(tmp, folder / MANIFEST)
