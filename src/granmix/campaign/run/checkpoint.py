"""Checkpoint files of a run (docs/protocol.md#checkpoints): written atomically, the newest
few kept, read with checks.

A checkpoint ``DIR/checkpoints/ckpt-NNNNNN.h5`` holds everything a run needs to continue
bit-identically (same thread count):

* ``/engine``: the arrays of :meth:`granmix.engine.Simulation.export_state` (particles in the
  engine's internal order, neighbour list with every pair's tangential spring, wall springs,
  rigid-group table with the servo state and force accumulators, boundary parameters with the
  Lees-Edwards offset and box height), its scalars (time, step count, dt, ...) as attributes;
* root attributes: ``format = "granmix-checkpoint"``, ``version``, ``sequence``, ``protocol``
  (JSON: phase, chunks done, strain, drive V, gap, the transient history, snapshots written,
  ...), ``config`` (JSON, the resolved run config) and ``sha256``, a digest of all of it.

A chained sweep keeps each finished run's state in the same format, ``DIR/final_state.h5``
(:func:`write_final_state`), for the next state point to start from.

There is no random-number state to save: the only randomness of a run is the seeded initial
packing, and the checkpoint holds the packing itself.

Writing: a temporary file in the same folder, flushed and ``fsync``-ed, then renamed over the
final name (:func:`os.replace`, atomic), then older checkpoints beyond ``keep`` are deleted.
A kill at any moment leaves either the previous set or the new one, never a file under a
checkpoint name that is incomplete; a full disk or a read-only folder raises
:class:`~granmix.snapshots.OutputPathError` and removes the temporary file. Reading re-computes
the digest, so truncation or bit damage from outside is detected
(:class:`CheckpointFormatError`) and :func:`newest_valid_checkpoint` falls back to the previous
one with a warning.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import h5py
import numpy as np

from granmix import __version__
from granmix.core.errors import InputError
from granmix.snapshots import OutputPathError
from granmix.snapshots.atomic import describe_os_error, free_bytes, fsync_dir

FORMAT_NAME = "granmix-checkpoint"
FORMAT_VERSION = 2  # 2: per-pair image codes in the engine state (granmix.engine.images)
FOLDER = "checkpoints"
FINAL_STATE = "final_state.h5"  # a finished run's state, kept in a chained sweep
_NAME = re.compile(r"^ckpt-(\d{6,})\.h5$")
#: Free space required beyond twice the checkpoint's array bytes [bytes] (HDF5 metadata, and
#: room for the snapshot file to keep growing).
DISK_RESERVE_BYTES = 4 << 20
_SCALARS = {"time": float, "step_count": int, "dt": float,
            "skin": float, "integrator": str, "threads": int, "chunks": int}


class CheckpointFormatError(InputError):
    """A file cannot be read as a granmix checkpoint: names the file and what is wrong."""

    def __init__(self, path, problem: str):
        super().__init__("checkpoint_file", str(path), "a complete granmix checkpoint")
        self.problem = problem
        self.args = (f"{path}: {problem}",)

    def __str__(self) -> str:
        return self.args[0]


@dataclass
class Checkpoint:
    """A checkpoint read back: ``engine`` for :meth:`Simulation.from_state`, ``protocol`` and
    ``config`` as the run stored them."""

    path: Path
    sequence: int
    engine: dict
    protocol: dict
    config: dict
    version: str = "unknown"  # of granmix that wrote it


def _digest(engine: dict, protocol_json: str, config_json: str) -> str:
    h = hashlib.sha256()
    for name in sorted(engine):
        value = engine[name]
        if name in _SCALARS:
            h.update(f"{name}={value!r};".encode())
        else:
            a = np.ascontiguousarray(value)
            h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
            h.update(a.tobytes())
    h.update(protocol_json.encode())
    h.update(config_json.encode())
    return h.hexdigest()


def _normalise(engine: dict) -> dict:
    out = {}
    for name, value in engine.items():
        out[name] = _SCALARS[name](value) if name in _SCALARS else np.asarray(value)
    return out


def checkpoint_paths(folder) -> list[tuple[int, Path]]:
    """(sequence, path) of the checkpoint files in ``folder``, oldest first."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    found = []
    for p in folder.iterdir():
        m = _NAME.match(p.name)
        if m:
            found.append((int(m.group(1)), p))
    return sorted(found)


def _check_space(folder: Path, engine: dict) -> None:
    size = sum(np.asarray(v).nbytes for k, v in engine.items() if k not in _SCALARS)
    need = 2 * size + DISK_RESERVE_BYTES
    try:
        free = free_bytes(folder)
    except OSError:
        return  # no statvfs here: rely on the write's own error
    if free < need:
        raise OutputPathError(folder, f"checkpoint not written: the disk is nearly full "
                                      f"({free / 1e6:.1f} MB free, {need / 1e6:.1f} MB needed)")


def write_checkpoint(folder, sequence: int, engine: dict, protocol: dict, config: dict, *,
                     keep: int = 2) -> Path:
    """Write checkpoint ``sequence`` atomically into ``folder``; delete all but the newest
    ``keep``. Returns its path.

    Raises
    ------
    OutputPathError
        The folder cannot be written (read-only, missing) or the disk is (nearly) full; no
        file is left behind and the older checkpoints are untouched.
    """
    folder = Path(folder)
    final = folder / f"ckpt-{sequence:06d}.h5"
    _write_state_file(final, sequence, engine, protocol, config)
    for _, old in checkpoint_paths(folder)[:-keep]:
        try:
            old.unlink()
        except OSError:
            pass
    return final


def write_final_state(job_dir, engine: dict, protocol: dict, config: dict) -> Path:
    """Write a finished run's final state, ``job_dir/final_state.h5`` (the checkpoint format,
    atomically): what the next run of a chained sweep starts from
    (docs/protocol.md#chained-sweeps); :func:`read_checkpoint` reads it back."""
    final = Path(job_dir) / FINAL_STATE
    _write_state_file(final, 0, engine, protocol, config)
    return final


def _write_state_file(final: Path, sequence: int, engine: dict, protocol: dict,
                      config: dict) -> None:
    """The engine state, protocol progress and config into ``final``, atomically."""
    folder = final.parent
    engine = _normalise(engine)
    protocol_json = json.dumps(protocol, sort_keys=True)
    config_json = json.dumps(config, sort_keys=True)
    tmp = folder / f".{final.name}.tmp"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        _check_space(folder, engine)
        with h5py.File(tmp, "w") as fh:
            group = fh.create_group("engine")
            for name, value in engine.items():
                if name in _SCALARS:
                    group.attrs[name] = value
                else:
                    group.create_dataset(name, data=value)
            fh.attrs["format"] = FORMAT_NAME
            fh.attrs["version"] = FORMAT_VERSION
            fh.attrs["sequence"] = np.int64(sequence)
            fh.attrs["granmix_version"] = __version__
            fh.attrs["protocol"] = protocol_json
            fh.attrs["config"] = config_json
            fh.attrs["sha256"] = _digest(engine, protocol_json, config_json)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, final)
    except OutputPathError:
        raise
    except (OSError, RuntimeError) as exc:
        reason = describe_os_error(exc) if isinstance(exc, OSError) and exc.errno else str(exc)
        raise OutputPathError(final, f"checkpoint not written: {reason.splitlines()[0]}") from None
    finally:
        # any failure, a KeyboardInterrupt included: leave no temporary file behind
        if tmp.exists():
            try:
                tmp.unlink()
            except OSError:
                pass
    fsync_dir(folder)


def discard_temporaries(folder) -> list[Path]:
    """Remove the temporary files a killed checkpoint write left in ``folder``; returns them.
    (They never look like checkpoints: :func:`checkpoint_paths` ignores them anyway.)"""
    folder = Path(folder)
    found = sorted(folder.glob(".ckpt-*.h5.tmp")) if folder.is_dir() else []
    for p in found:
        p.unlink(missing_ok=True)
    return found


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def read_checkpoint(path) -> Checkpoint:
    """Read and verify one checkpoint.

    Raises
    ------
    CheckpointFormatError
        Missing, empty, truncated or damaged (its digest does not match), not HDF5, HDF5 of
        another program, or of a newer format version.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointFormatError(path, "does not exist")
    if path.stat().st_size == 0:
        raise CheckpointFormatError(path, "is empty")
    try:
        fh = h5py.File(path, "r")
    except (OSError, RuntimeError) as exc:
        problem = ("is truncated" if "truncated" in str(exc) else "is not a readable HDF5 file")
        raise CheckpointFormatError(path, f"{problem} ({str(exc).splitlines()[0]})") from None
    try:
        with fh:
            fmt = _text(fh.attrs.get("format", ""))
            if fmt != FORMAT_NAME:
                raise CheckpointFormatError(path, f"is HDF5 but not a granmix checkpoint "
                                                  f"(format {fmt!r})")
            version = int(fh.attrs["version"])
            if version != FORMAT_VERSION:
                age = "newer" if version > FORMAT_VERSION else "older"
                raise CheckpointFormatError(path, f"has format version {version}, {age} than "
                                                  f"the one this granmix reads ({FORMAT_VERSION})")
            group = fh["engine"]
            engine = {name: group[name][()] for name in group}
            for name, kind in _SCALARS.items():
                value = group.attrs[name]
                engine[name] = kind(_text(value) if kind is str else value)
            protocol_json = _text(fh.attrs["protocol"])
            config_json = _text(fh.attrs["config"])
            stored = _text(fh.attrs["sha256"])
            sequence = int(fh.attrs["sequence"])
            written_by = _text(fh.attrs.get("granmix_version", "unknown"))
    except CheckpointFormatError:
        raise
    except (KeyError, ValueError, TypeError, OSError, RuntimeError) as exc:
        raise CheckpointFormatError(path, f"is damaged ({str(exc).splitlines()[0]})") from None
    if _digest(engine, protocol_json, config_json) != stored:
        raise CheckpointFormatError(path, "is damaged (its content does not match its digest)")
    return Checkpoint(path, sequence, engine, json.loads(protocol_json), json.loads(config_json),
                      written_by)


def newest_valid_checkpoint(folder, accept=None) -> Checkpoint:
    """The newest checkpoint in ``folder`` that reads back intact (and that ``accept(ckpt)``
    does not refuse by raising :class:`InputError`); each one skipped is warned about.

    Raises
    ------
    InputError
        ``folder`` holds no usable checkpoint.
    """
    folder = Path(folder)
    problems = []
    for _, path in reversed(checkpoint_paths(folder)):
        try:
            ckpt = read_checkpoint(path)
            if accept is not None:
                accept(ckpt)
            return ckpt
        except InputError as exc:
            problems.append(str(exc))
            warnings.warn(f"skipping checkpoint: {exc}; trying the previous one", RuntimeWarning,
                          stacklevel=2)
    detail = f" ({'; '.join(problems)})" if problems else ""
    raise InputError("--resume", str(folder), f"a folder with a valid checkpoint; found none"
                                              f"{detail}")


# ---------------------------------------------------------------------- when to checkpoint
class CheckpointSchedule:
    """Due every ``every_steps`` time steps or ``every_minutes`` of wall time (either None)."""

    def __init__(self, every_steps: int | None, every_minutes: float | None, step_count: int):
        self.every_steps, self.every_minutes = every_steps, every_minutes
        self.mark(step_count)

    def mark(self, step_count: int) -> None:
        self._steps, self._t = step_count, time.monotonic()

    def due(self, step_count: int) -> bool:
        if self.every_steps is not None and step_count - self._steps >= self.every_steps:
            return True
        return (self.every_minutes is not None
                and time.monotonic() - self._t >= 60.0 * self.every_minutes)
