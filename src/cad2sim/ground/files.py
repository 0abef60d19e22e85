"""Opening the files a model folder, a CAD document or a command line names: regular files only,
of a bounded size.

A model folder comes from strangers.  A FIFO, a character device (``/dev/zero``) or a symlink to
one would make a reader hang or read forever, so every reader opens files through here: the
resolved path is ``stat``-ed first (no device is ever opened), then opened without blocking and
checked again on the open descriptor (so a file swapped in between cannot slip through).
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path
from typing import BinaryIO

TEXT_LIMIT = 256 << 20  # specs, tables, YAML: far above any real one
FILE_LIMIT = 4 << 30  # CAD documents, STEP files, meshes


def quantity_bytes(size: int) -> str:
    """A size as a person reads it (``1.5 GiB``)."""
    if size < 1024:
        return f"{size} bytes"
    power = min(len(str(size)) // 3, 4)
    while power > 1 and size < 1024**power:
        power -= 1
    return f"{size / 1024**power:.3g} {('KiB', 'MiB', 'GiB', 'TiB')[power - 1]}"


class UnreadableFileError(OSError):
    """A path that is not a regular file cad2sim may read; ``str()`` says why (not the path)."""


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _refusal(status: os.stat_result, limit: int) -> str | None:
    if not stat.S_ISREG(status.st_mode):
        kind = _kind(status.st_mode)
        return f"is {kind}, not a regular file" if kind.startswith("a ") else f"is {kind}"
    if status.st_size > limit:
        return (
            f"is {quantity_bytes(status.st_size)}, more than the {quantity_bytes(limit)} "
            f"cad2sim reads from one file"
        )
    return None


def problem(path: Path, limit: int = FILE_LIMIT, inside: Path | None = None) -> str | None:
    """Why ``path`` cannot be read as a regular file (``None`` when it can); never opens it.
    With ``inside``, the file must also resolve into that folder (a model folder's frames.csv
    that is a symlink to ``~/.ssh/id_rsa`` is refused, not quoted in a message)."""
    if inside is not None:
        try:
            Path(path).resolve().relative_to(Path(inside).resolve())
        except ValueError:
            return "is a symlink to a file outside the model folder: refused"
        except (OSError, RuntimeError):  # a symlink loop
            return "is a symlink that cannot be resolved (a loop?)"
    try:
        status = os.stat(path)  # follows symlinks to what they name, without opening it
    except FileNotFoundError:
        return "not found" if not os.path.islink(path) else "is a symlink to nothing"
    except OSError as error:
        return f"cannot be read: {error.strerror or error}"
    return _refusal(status, limit)


def is_present(path: Path) -> bool:
    """Whether anything is at ``path`` (a FIFO or a dangling symlink too), so a reader reports
    what is there instead of calling a file missing."""
    return os.path.lexists(path)


def open_regular(path: Path, limit: int = FILE_LIMIT, inside: Path | None = None) -> BinaryIO:
    """``path`` opened for reading in binary.

    Raises:
        UnreadableFileError: it is missing, not a regular file, larger than ``limit`` bytes, or
            (with ``inside``) resolves outside that folder.
    """
    reason = problem(path, limit, inside)
    if reason is not None:
        raise UnreadableFileError(reason)
    try:
        descriptor = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as error:
        raise UnreadableFileError(f"cannot be read: {error.strerror or error}") from None
    reason = _refusal(os.fstat(descriptor), limit)  # swapped for a device after the stat?
    if reason is not None:
        os.close(descriptor)
        raise UnreadableFileError(reason)
    os.set_blocking(descriptor, True)
    return os.fdopen(descriptor, "rb")


def read_bytes(path: Path, limit: int = FILE_LIMIT, inside: Path | None = None) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes (it cannot grow past it while
    read)."""
    with open_regular(path, limit, inside) as handle:
        size = os.fstat(handle.fileno()).st_size  # read() reserves what it is asked for
        data = handle.read(min(size, limit) + 1)
        if len(data) > size:  # grew while read: read on, still bounded
            data += handle.read(limit + 1 - len(data))
    if len(data) > limit:
        raise UnreadableFileError(f"grew past {quantity_bytes(limit)} while it was read")
    return data


def read_text(
    path: Path, limit: int = TEXT_LIMIT, encoding: str = "utf-8", inside: Path | None = None
) -> str:
    """The text of a regular file (``UnicodeDecodeError`` when it is not in ``encoding``)."""
    return read_bytes(path, limit, inside).decode(encoding)


def sha256(path: Path, limit: int = FILE_LIMIT) -> str:
    """The SHA-256 of a regular file's bytes (hex), read through the same door as its reader."""
    digest = hashlib.sha256()
    with open_regular(path, limit) as handle:
        while block := handle.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()
