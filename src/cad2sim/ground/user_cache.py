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


KEY_BYTES = 32


def secret_key() -> bytes:
    """This user's key for signing what cad2sim writes (output manifests), made once.

    It is trusted only as the kernel cache is: a regular file of this user's in a private
    folder, readable by nobody else, of the right size.  Any other key (readable by others, so
    anyone could forge a manifest with it; empty; a symlink) is replaced by a new one, and said
    (:class:`~cad2sim.ground.errors.Cad2SimWarning`); where the cache cannot hold a key, one for
    this process alone is used, and said.
    """
    try:
        path = private_folder("keys") / "manifest.key"
    except UntrustedFolderError as error:
        return _process_key(f"no key kept: {error}")
    problem = _key_problem(path)
    if problem is None:
        with contextlib.suppress(OSError):
            return path.read_bytes()
    try:
        _new_key(path)
        key = path.read_bytes()
    except OSError as error:
        return _process_key(f"the key {path} cannot be written: {error.strerror or error}")
    if problem != "missing":
        _say(
            f"the manifest key {path} {problem}: made a new one (outputs signed with the old key "
            "are no longer taken as cad2sim's; re-run with --force to replace them)"
        )
    return key


def _key_problem(path: Path) -> str | None:
    """Why the key at ``path`` is not to be trusted; None for a good key."""
    try:
        status = os.lstat(path)
    except FileNotFoundError:
        return "missing"
    except OSError as error:
        return f"cannot be read ({error.strerror or error})"
    if not stat.S_ISREG(status.st_mode):
        return "is not a regular file"
    refusal = _refusal(status, folder=False)
    if refusal is not None:
        return refusal
    if status.st_mode & 0o077:
        return f"is readable by other users (mode {stat.S_IMODE(status.st_mode):o})"
    if status.st_size != KEY_BYTES:
        return f"holds {status.st_size} bytes, not {KEY_BYTES}"
    return None


def _new_key(path: Path) -> None:
    """A new key written whole beside ``path`` (mode 600), then renamed over it."""
    fresh = path.with_name(f".{path.name}.{os.getpid()}.new")
    with contextlib.suppress(FileNotFoundError):
        os.unlink(fresh)
    descriptor = os.open(fresh, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(descriptor, "wb") as handle:
        handle.write(secrets.token_bytes(KEY_BYTES))
    os.replace(fresh, path)


def _say(message: str) -> None:
    import warnings

    from cad2sim.ground.errors import Cad2SimWarning

    warnings.warn(Cad2SimWarning(message), stacklevel=3)


def _process_key(why: str) -> bytes:
    """The key of this process alone, and why: its outputs are not taken as cad2sim's by a
    later run."""
    _say(f"{why}; outputs are signed for this run alone (a later run asks for --force)")
    return _one_process_key()


@functools.cache
def _one_process_key() -> bytes:
    return secrets.token_bytes(KEY_BYTES)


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
