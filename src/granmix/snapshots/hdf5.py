"""A run's snapshots in one HDF5 file: :class:`SnapshotWriter` and :func:`open_snapshots`.

File layout (docs/protocol.md#sampling; the group layout is in :mod:`granmix.snapshots.schema`)::

    /            attrs: format = "granmix-snapshots", schema_version, granmix_version,
                        D43 [m], rho_s [kg/m^3], geometry ("plane_shear" | "lees_edwards"),
                        gravity (3,) [m/s^2], config (JSON text), any extra run metadata
    /snapshots/000000, /snapshots/000001, ...   one group per snapshot

Crash safety: a snapshot is written completely, the file is flushed, and only then is the
group's ``complete`` attribute set and flushed again. A run killed in the middle of a write leaves
an unfinished last group, which the reader skips with a warning and an append (resume) deletes.
A kill while HDF5 writes its own metadata can, rarely, damage the last group beyond opening
(1 in 25 random kills in a test here); readers skip it too, and an append first rewrites the
file without it (:func:`repair_snapshots`).
The file uses HDF5's default (oldest) format version, whose superblock has no "open for writing"
flag, so a killed writer does not lock the file for later readers.
"""

from __future__ import annotations

import json
import os
import re
import warnings
from importlib import metadata
from pathlib import Path

import h5py
import numpy as np

from granmix.core.errors import InputError
from granmix.snapshots import atomic
from granmix.snapshots.atomic import describe_os_error
from granmix.snapshots.errors import OutputPathError, SnapshotFormatError
from granmix.snapshots.metadata import REQUIRED_ATTRS, validate_run_attrs
from granmix.snapshots.schema import COMPLETE_ATTR, COMPRESSIONS, read_frame, write_frame

FORMAT_NAME = "granmix-snapshots"
SCHEMA_VERSION = 1
_GROUP = "snapshots"
#: Free space kept in reserve beyond twice a snapshot's size [bytes]: HDF5 cannot recover
#: from a full disk in the middle of a write (measured: the whole file became unreadable), so a
#: write that might not fit is refused before it starts.
DISK_RESERVE_BYTES = 4 << 20
_METADATA_BYTES = 64 << 10
_NAME_WIDTH = 6


def _granmix_version() -> str:
    try:
        return metadata.version("granmix")
    except metadata.PackageNotFoundError:
        return "unknown"


def _decode_attr(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    return value


def _open_read_only(path: Path) -> h5py.File:
    """Open without taking a file lock, so the finished snapshots of a running job (whose
    writer holds the lock) can be read; if this process itself has the file open for writing,
    HDF5 insists on the writer's locking setting, so try again with it."""
    try:
        return h5py.File(path, "r", locking=False)
    except (OSError, RuntimeError) as first:
        try:
            return h5py.File(path, "r")
        except (OSError, RuntimeError):
            raise first from None


def _check_file(path: Path) -> h5py.File:
    """Open ``path`` read-only and check it is granmix snapshots, or raise SnapshotFormatError."""
    if not path.exists():
        raise SnapshotFormatError(path, "does not exist")
    if path.is_dir():
        raise SnapshotFormatError(path, "is a folder, not a snapshot file")
    if path.stat().st_size == 0:
        raise SnapshotFormatError(path, "is empty (0 bytes): the run wrote nothing")
    try:
        if not h5py.is_hdf5(path):
            raise SnapshotFormatError(path, "is not an HDF5 file")
        fh = _open_read_only(path)
    except SnapshotFormatError:
        raise
    except (OSError, RuntimeError) as exc:
        raise SnapshotFormatError(path, f"is a damaged or truncated HDF5 file ({exc})") from None
    try:
        _check_format(path, fh)
    except BaseException:
        fh.close()
        raise
    return fh


def _check_format(path: Path, fh: h5py.File) -> None:
    fmt = _decode_attr(fh.attrs.get("format"))
    if fmt != FORMAT_NAME:
        found = "no 'format' attribute" if fmt is None else f"format {fmt!r}"
        raise SnapshotFormatError(path, f"is an HDF5 file but not granmix snapshots ({found}; "
                                        f"expected format {FORMAT_NAME!r})")
    version = _decode_attr(fh.attrs.get("schema_version"))
    if not isinstance(version, int) or version < 1:
        raise SnapshotFormatError(path, f"has an invalid schema_version {version!r}")
    if version > SCHEMA_VERSION:
        raise SnapshotFormatError(path, f"was written with schema version {version}, newer than "
                                        f"this granmix reads ({SCHEMA_VERSION}); upgrade granmix")
    if _GROUP not in fh or not isinstance(fh[_GROUP], h5py.Group):
        raise SnapshotFormatError(path, f"has no '/{_GROUP}' group")


def _survey(path: Path, fh: h5py.File, *, warn: bool = True):
    """Snapshot group names in index order: (complete, incomplete, unreadable).

    Incomplete: readable but never marked complete (a write was interrupted). Unreadable: the
    group's object header is damaged (a kill while HDF5 wrote its metadata; HDF5 can then
    neither open nor delete the group). Both are skipped, with one warning.
    """
    complete, incomplete, unreadable = [], [], []
    for name in sorted(fh[_GROUP].keys()):
        if not name.isdigit():
            raise SnapshotFormatError(path, f"has an unexpected entry '/{_GROUP}/{name}'")
        try:
            done = bool(fh[_GROUP][name].attrs.get(COMPLETE_ATTR, False))
        except (KeyError, OSError, RuntimeError, ValueError):
            unreadable.append(name)
            continue
        (complete if done else incomplete).append(name)
    skipped = sorted(incomplete + unreadable)
    if skipped and warn:
        trailing = not complete or all(n > complete[-1] for n in skipped)
        where = "trailing " if trailing else ""
        damaged = f", {len(unreadable)} of them damaged" if unreadable else ""
        warnings.warn(f"{path}: ignoring {len(skipped)} incomplete {where}snapshot group(s) "
                      f"{skipped} (an interrupted write{damaged})", RuntimeWarning, stacklevel=3)
    return complete, incomplete, unreadable


def repair_snapshots(path) -> int:
    """Rewrite ``path`` with only its complete snapshots, numbered as before; returns how many.

    Needed when a kill left a damaged group (HDF5 cannot delete it). The complete groups are
    copied object by object (bit-identical, filters kept) into a temporary file beside the
    original, which then atomically replaces it.
    """
    path = Path(path)
    with _check_file(path) as src:
        complete, _, _ = _survey(path, src, warn=False)
        tmp = path.with_name(f".{path.name}.repair.tmp")
        try:
            with h5py.File(tmp, "w") as dst:
                for key, value in src.attrs.items():
                    dst.attrs[key] = value
                group = dst.create_group(_GROUP)
                for name in complete:
                    src.copy(src[_GROUP][name], group, name=name)
            with open(tmp, "rb") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except (OSError, RuntimeError) as exc:
            raise OutputPathError(path, f"cannot repair: {_reason(exc)}") from None
        finally:
            if tmp.exists():
                tmp.unlink()
    return len(complete)


class SnapshotWriter:
    """Writes a run's frames to one HDF5 file, one complete group per :meth:`write`.

    Parameters
    ----------
    path : str or Path
        The ``.h5`` file.
    attrs : dict or None
        Run metadata (see :func:`validate_run_attrs`): ``D43`` [m], ``rho_s`` [kg/m^3],
        ``geometry``, ``gravity`` (3,) [m/s^2], optional ``config`` (JSON-able dict) and extra
        scalars. May be None only when appending to an existing file.
    mode : {"x", "w", "a"}
        ``"x"`` create, refuse an existing file (default: never destroy finished work);
        ``"w"`` create or overwrite; ``"a"`` append to an existing file (resume: numbering goes
        on after the last complete snapshot, unfinished groups are deleted) or create one.
        When appending, the required attrs given must equal the stored ones.
    compression : {"gzip", "lzf", None}
        Lossless filter for the arrays (with byte shuffle).

    Use as a context manager; ``write`` returns the index of the snapshot written.
    """

    def __init__(self, path, attrs: dict | None, mode: str = "x", *,
                 compression: str | None = "gzip"):
        if mode not in ("x", "w", "a"):
            raise InputError("snapshot mode", mode, "'x' (new file), 'w' (overwrite), 'a' (append)")
        if compression not in COMPRESSIONS:
            raise InputError("snapshot compression", compression, f"one of {COMPRESSIONS}")
        self.path = Path(path)
        self.compression = compression
        appending = mode == "a" and self.path.exists()
        if appending:
            self._file = self._open_append(attrs)
        else:
            if attrs is None:
                raise InputError("snapshot attrs", None, "run metadata for a new snapshot file")
            stored = validate_run_attrs(attrs)
            if mode == "x" and self.path.exists():
                raise OutputPathError(self.path, "exists already; overwrite it explicitly "
                                                 "(mode 'w', --force) or append (mode 'a')")
            self._file = None
            try:
                self._file = h5py.File(self.path, "w")
                for key, value in stored.items():
                    self._file.attrs[key] = value
                self._file.attrs["format"] = FORMAT_NAME
                self._file.attrs["schema_version"] = SCHEMA_VERSION
                self._file.attrs["granmix_version"] = _granmix_version()
                self._file.create_group(_GROUP)
                self._file.flush()
            except (OSError, RuntimeError) as exc:
                self._discard_new_file()
                raise OutputPathError(self.path, f"cannot create: {_reason(exc)}") from None
            self._next = 0

    def _discard_handle(self) -> None:
        """Drop the file handle after a failed write: further writes are refused."""
        fh, self._file = self._file, None
        try:
            fh.close()
        except Exception:  # closing writes metadata, which may fail again
            pass

    def _discard_new_file(self) -> None:
        """Remove a file we created but could not finish (no half-made file is left)."""
        if self._file is not None:
            try:
                self._file.close()
            except Exception:  # the disk is full: closing may fail too
                pass
            self._file = None
        try:
            self.path.unlink()
        except OSError:
            pass

    def _open_append(self, attrs: dict | None) -> h5py.File:
        # check before changing anything: a refused append leaves the file as it was
        with _check_file(self.path) as fh:
            if attrs is not None:
                given = validate_run_attrs(attrs)
                for key in REQUIRED_ATTRS:
                    old = _decode_attr(fh.attrs.get(key))
                    if not np.array_equal(np.asarray(old), np.asarray(given[key])):
                        raise InputError(f"snapshot attrs.{key}", given[key],
                                         f"the value stored in {self.path} ({old!r}) when "
                                         "appending to it")
            damaged = bool(_survey(self.path, fh, warn=False)[2])
        if damaged:
            warnings.warn(f"{self.path}: rewriting the file without its damaged last snapshot "
                          "group before appending", RuntimeWarning, stacklevel=3)
            repair_snapshots(self.path)
        try:
            fh = h5py.File(self.path, "a")
        except (OSError, RuntimeError) as exc:
            raise OutputPathError(self.path, f"cannot open for append: {_reason(exc)}") from None
        complete, incomplete, _ = _survey(self.path, fh)
        for name in incomplete:
            del fh[_GROUP][name]
        fh.flush()
        self._next = int(complete[-1]) + 1 if complete else 0
        return fh

    def write(self, frame) -> int:
        """Append ``frame`` (a :class:`granmix.core.Frame`) as the next complete snapshot.

        Raises
        ------
        OutputPathError
            Before writing, when less than twice the snapshot's size plus
            :data:`DISK_RESERVE_BYTES` is free: the file keeps every snapshot written before
            and the writer stays usable. During the write, when the OS refuses (the disk
            filled up meanwhile): the writer is closed and the file may be damaged, since
            HDF5's own metadata may be half-written.
        """
        if self._file is None:
            raise ValueError(f"{self.path}: the snapshot writer is closed")
        index = self._next
        name = f"{index:0{_NAME_WIDTH}d}"
        self._check_space(frame, index)
        try:
            group = self._file[_GROUP].create_group(name)
            group.attrs["index"] = np.int64(index)
            write_frame(group, frame, compression=self.compression)
            self._file.flush()
            group.attrs[COMPLETE_ATTR] = True
            self._file.flush()
        except (OSError, RuntimeError) as exc:
            try:
                if name in self._file[_GROUP]:
                    del self._file[_GROUP][name]
                self._file.flush()
            except Exception:  # best effort: readers skip an unfinished group anyway
                pass
            self._discard_handle()
            raise OutputPathError(self.path, f"snapshot {index} not written: {_reason(exc)}; "
                                             "the file may be damaged (HDF5 does not always "
                                             "recover from a failed write)") from None
        except Exception:
            # not an I/O failure (a malformed frame): drop the unfinished group, keep writing
            if name in self._file[_GROUP]:
                del self._file[_GROUP][name]
            self._file.flush()
            raise
        self._next = index + 1
        return index

    def _check_space(self, frame, index: int) -> None:
        p, c = frame.particles, frame.contacts
        size = sum(np.asarray(getattr(p, n)).nbytes for n in
                   ("id", "phase", "radius", "mass", "position", "velocity", "omega", "frozen"))
        size += sum(np.asarray(getattr(c, n)).nbytes for n in ("i", "j", "force", "branch",
                                                                "point"))
        size += _METADATA_BYTES
        need = 2 * size + DISK_RESERVE_BYTES
        try:
            free = atomic.free_bytes(self.path.parent)
        except OSError:
            return  # no statvfs here: rely on the write's own error
        if free < need:
            raise OutputPathError(self.path, f"snapshot {index} not written: the disk is nearly "
                                             f"full ({free / 1e6:.1f} MB free, {need / 1e6:.1f} "
                                             f"MB needed); the {index} snapshots before it are "
                                             "intact: free space and resume")

    def __len__(self) -> int:
        return self._next

    def close(self) -> None:
        """Close the file; a failure to write HDF5's last metadata (disk full) is reported as
        OutputPathError, after which the complete snapshots written before stay readable."""
        if self._file is not None:
            fh, self._file = self._file, None
            try:
                fh.close()
            except (OSError, RuntimeError) as exc:
                raise OutputPathError(self.path, f"closing failed: {_reason(exc)}") from None

    def __enter__(self) -> SnapshotWriter:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:  # interpreter shutdown
            pass


def _reason(exc: Exception) -> str:
    """One-line reason for an I/O failure; HDF5 reports a failed flush as a RuntimeError whose
    text carries the errno ("errno = 28, error message = 'No space left on device'")."""
    if isinstance(exc, OSError) and exc.errno:
        return describe_os_error(exc)
    found = re.search(r"errno = (\d+)", str(exc))
    if found:
        code = int(found.group(1))
        return describe_os_error(OSError(code, os.strerror(code)))
    return str(exc).splitlines()[0]


class SnapshotReader:
    """Read access to a snapshot file: a sequence of :class:`granmix.core.Frame`.

    Attributes
    ----------
    path : Path
    attrs : dict      run metadata; ``config`` decoded from JSON to a dict
    times : ndarray   time of each complete snapshot [s]
    indices : ndarray the snapshot numbers (group names) of the complete snapshots
    """

    def __init__(self, path):
        self.path = Path(path)
        self._file = _check_file(self.path)
        try:
            self._names, _, _ = _survey(self.path, self._file)
            attrs = {k: _decode_attr(v) for k, v in self._file.attrs.items()}
            if "config" in attrs:
                attrs["config"] = json.loads(attrs["config"])
            self.attrs = attrs
            group = self._file[_GROUP]
            self.times = np.array([group[n].attrs["time"] for n in self._names], dtype=np.float64)
            self.indices = np.array([int(n) for n in self._names], dtype=np.int64)
        except (KeyError, ValueError, OSError, RuntimeError) as exc:
            self._file.close()
            raise SnapshotFormatError(self.path, f"has damaged metadata ({exc})") from None

    def __len__(self) -> int:
        return len(self._names)

    def __getitem__(self, k):
        if isinstance(k, slice):
            return [self[i] for i in range(*k.indices(len(self)))]
        k = int(k)
        if not -len(self) <= k < len(self):
            raise IndexError(f"snapshot {k} out of range ({len(self)} snapshots in {self.path})")
        name = self._names[k]
        if self._file is None:
            raise ValueError(f"{self.path}: the snapshot file is closed")
        try:
            return read_frame(self._file[_GROUP][name])
        except (KeyError, ValueError, OSError, RuntimeError) as exc:
            raise SnapshotFormatError(self.path, f"snapshot /{_GROUP}/{name} is damaged "
                                                 f"({exc})") from None

    def __iter__(self):
        for k in range(len(self)):
            yield self[k]

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None

    def __enter__(self) -> SnapshotReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def open_snapshots(path) -> SnapshotReader:
    """Open a granmix snapshot file for reading.

    Raises
    ------
    SnapshotFormatError
        The file is missing, empty, not HDF5, truncated/damaged, HDF5 of another program, or of
        a newer schema; the message names the file and the problem.
    """
    return SnapshotReader(os.fspath(path))
