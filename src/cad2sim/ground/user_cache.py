"""The user's cache folder, and the private folders in it that cad2sim trusts.

The cache (``$CAD2SIM_CACHE_DIR``, else the platform's, e.g. ``~/.cache/cad2sim``) holds
tessellated shapes, compiled kernels and the key that signs output manifests.  A cache folder may
be shared or planted (a world-writable ``CAD2SIM_CACHE_DIR``, a ``kernels`` symlink another user
made), so what can run code or decide what to delete is kept only in a *private* folder: one
this user owns, that nobody else can write, and that is not a symlink.
"""

from __future__ import annotations

import contextlib
import functools
import os
import secrets
import stat
from pathlib import Path


class UntrustedFolderError(OSError):
    """A private folder that cannot be made, or that another user could have written."""


def cache_folder() -> Path:
    override = os.environ.get("CAD2SIM_CACHE_DIR")
    if override:
        return Path(override)
    import platformdirs

    return platformdirs.user_cache_path("cad2sim")


def private_folder(name: str) -> Path:
    """``cache_folder() / name``, made (mode 700) when missing.

    Raises:
        UntrustedFolderError: it cannot be made, is a symlink or no folder, belongs to another
            user, or others may write it.
    """
    folder = cache_folder() / name
    try:
        folder.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
        with contextlib.suppress(FileExistsError):
            folder.mkdir(mode=0o700)
        status = os.lstat(folder)
    except OSError as error:
        raise UntrustedFolderError(
            f"cannot make the folder {folder}: {error.strerror or error}"
        ) from None
    refusal = _refusal(status)
    if refusal is not None:
        raise UntrustedFolderError(
            f"the folder {folder} {refusal} (remove it, or set CAD2SIM_CACHE_DIR to a folder of "
            f"your own)"
        )
    return folder


def owned_file(path: Path) -> bool:
    """Whether ``path`` is a regular file (not a symlink) of this user's that nobody else may
    write."""
    try:
        status = os.lstat(path)
    except OSError:
        return False
    return stat.S_ISREG(status.st_mode) and _refusal(status, folder=False) is None


def secret_key() -> bytes:
    """This user's key for signing what cad2sim writes (output manifests), made once; a key
    for this process alone when the cache cannot hold one."""
    try:
        path = private_folder("keys") / "manifest.key"
        if not owned_file(path):
            descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
            with os.fdopen(descriptor, "wb") as handle:
                handle.write(secrets.token_bytes(32))
        key = path.read_bytes()
        if len(key) == 32:
            return key
    except OSError:
        pass
    return _process_key()


@functools.cache
def _process_key() -> bytes:
    return secrets.token_bytes(32)


def _refusal(status: os.stat_result, folder: bool = True) -> str | None:
    if stat.S_ISLNK(status.st_mode):
        return "is a symlink, which is not followed"
    if folder and not stat.S_ISDIR(status.st_mode):
        return "is not a folder"
    if status.st_uid != os.getuid():
        return f"belongs to another user (uid {status.st_uid})"
    if status.st_mode & 0o022:
        return "is writable by other users"
    return None
