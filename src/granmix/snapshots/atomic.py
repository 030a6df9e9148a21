"""Atomic file writes: a reader sees either the old complete file or the new complete file.

A write goes to a temporary file in the destination's folder (same file system, so the rename is
atomic), is flushed and ``fsync``-ed, then moved over the destination with :func:`os.replace`;
the folder is ``fsync``-ed so the rename itself survives a power cut (POSIX). On any failure
(disk full, ``ENOSPC``; read-only folder, ``EROFS`` / ``EACCES``) the temporary file is removed and
an :class:`~granmix.snapshots.errors.OutputPathError` names the path and the reason, so no partial
file is left that a later step could mistake for a complete one.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
from pathlib import Path

from granmix.snapshots.errors import OutputPathError

_REASONS = {
    errno.ENOSPC: "no space left on the device (disk full)",
    errno.EDQUOT: "disk quota exceeded",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied (the folder is not writable)",
    errno.EPERM: "operation not permitted (the folder is not writable)",
    errno.ENOTDIR: "a path component is a file, not a folder",
    errno.EEXIST: "a file is in the way",
    errno.ENOENT: "the folder does not exist",
}


def _umask() -> int:
    """The process's umask (read by setting it and putting it back: there is no getter)."""
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


# mkstemp creates its file with mode 0600; the final file gets the mode open() would give it.
_FILE_MODE = 0o666 & ~_umask()


def describe_os_error(exc: OSError) -> str:
    """A one-line reason for an OSError (``"no space left on the device (disk full)"``)."""
    reason = _REASONS.get(exc.errno, exc.strerror or str(exc))
    return f"{reason} [{errno.errorcode.get(exc.errno, exc.errno)}]" if exc.errno else reason


def fsync_dir(folder: Path) -> None:
    """fsync a folder so that a rename in it is durable (best effort)."""
    # Not every platform or file system allows opening a folder.
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_open(path, mode: str = "w", encoding: str | None = "utf-8"):
    """Open a temporary file next to ``path``; on normal exit fsync it and move it over ``path``.

    If the block raises (including an ``OSError`` such as ``ENOSPC`` while writing), the
    temporary file is removed and ``path`` is left as it was. ``mode`` is ``"w"`` or ``"wb"``.

    Raises
    ------
    OutputPathError
        The folder is missing or read-only, or the disk is full.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open mode must be 'w' or 'wb', got {mode!r}")
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    tmp_name = None
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
        os.fchmod(fd, _FILE_MODE)
        kwargs = {"encoding": encoding} if mode == "w" else {}
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp_name, path)
        tmp_name = None
    except OSError as exc:
        raise OutputPathError(path, f"cannot write: {describe_os_error(exc)}") from exc
    finally:
        if tmp_name is not None:
            try:
                os.unlink(tmp_name)
            except OSError:
                pass
    fsync_dir(folder)


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file + fsync + os.replace); returns the path.

    Raises
    ------
    OutputPathError
        The folder is missing or read-only, or the disk is full; no file is left behind
        (neither a partial destination nor the temporary file).
    """
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


def atomic_write_text(path, text: str, encoding: str = "utf-8") -> Path:
    """Write ``text`` to ``path`` atomically (see :func:`atomic_write_bytes`)."""
    return atomic_write_bytes(path, text.encode(encoding))


def atomic_write_json(path, obj, *, indent: int = 2, sort_keys: bool = True) -> Path:
    """Serialise ``obj`` as JSON (strict: no NaN/Infinity) and write it atomically.

    The object is serialised before anything touches the disk, so a non-JSON-able object
    raises ``TypeError``/``ValueError`` without creating a file.
    """
    text = json.dumps(obj, indent=indent, sort_keys=sort_keys, allow_nan=False) + "\n"
    return atomic_write_text(path, text)


def read_json_object(path) -> dict | None:
    """The JSON object in ``path``, or None when the file is missing, unreadable, not JSON or
    not an object (a run folder's files are read this way: a missing one means unfinished)."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def free_bytes(folder) -> int:
    """Bytes available to this (unprivileged) user on the file system holding ``folder``."""
    st = os.statvfs(folder)
    return int(st.f_bavail) * int(st.f_frsize)


def ensure_writable_dir(folder, *, create: bool = True, min_free_bytes: int = 0) -> Path:
    """Check that ``folder`` is (or can be made) a folder we can create files in.

    Creates it (with parents) when ``create``; then creates and removes a probe file, which is
    the only test that also catches read-only mounts and ACLs (``os.access`` does not, and it
    says yes to root everywhere).

    ``min_free_bytes``: also refuse when less space than this is free (a run's expected output).

    Raises
    ------
    OutputPathError
        ``folder`` is a file, cannot be created, is read-only, or the disk is full.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise OutputPathError(folder, "is a file, not a folder")
    try:
        if create:
            folder.mkdir(parents=True, exist_ok=True)
        elif not folder.is_dir():
            raise OutputPathError(folder, "the folder does not exist")
        fd, probe = tempfile.mkstemp(prefix=".granmix-write-test.", dir=folder)
    except OSError as exc:
        raise OutputPathError(folder, f"cannot write here: {describe_os_error(exc)}") from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(b"x")
            fh.flush()
            os.fsync(fh.fileno())
    except OSError as exc:
        raise OutputPathError(folder, f"cannot write here: {describe_os_error(exc)}") from exc
    finally:
        try:
            os.unlink(probe)
        except OSError:
            pass
    if min_free_bytes:
        free = free_bytes(folder)
        if free < min_free_bytes:
            raise OutputPathError(folder, f"only {free / 1e6:.1f} MB free, "
                                          f"{min_free_bytes / 1e6:.1f} MB needed")
    return folder
