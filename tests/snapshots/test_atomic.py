"""Atomic writes: all or nothing, and clear errors for unwritable folders and full disks.

We run as root, for whom chmod does not make a folder read-only; read-only and disk-full are
simulated by making the OS calls fail with the errno a read-only mount (EROFS) or a full disk
(ENOSPC) gives, and by a file standing where the folder should be (a real OS refusal).
"""

from __future__ import annotations

import errno
import json
import os
import tempfile

import pytest

from granmix.snapshots import (
    OutputPathError,
    atomic_open,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    ensure_writable_dir,
)
from granmix.snapshots import atomic as atomic_module


def _leftovers(folder):
    return sorted(p.name for p in folder.iterdir())


def test_writes_replace_the_whole_file(tmp_path):
    path = tmp_path / "run.json"
    atomic_write_json(path, {"seed": 3, "P": 2000.0})
    assert json.loads(path.read_text()) == {"P": 2000.0, "seed": 3}
    atomic_write_text(path, "short\n")
    assert path.read_text() == "short\n"
    atomic_write_bytes(tmp_path / "b.bin", b"\x00\x01")
    assert (tmp_path / "b.bin").read_bytes() == b"\x00\x01"
    assert _leftovers(tmp_path) == ["b.bin", "run.json"]


def test_disk_full_at_fsync_leaves_old_file_and_no_temp(tmp_path, monkeypatch):
    path = tmp_path / "run.json"
    atomic_write_json(path, {"old": True})

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(atomic_module.os, "fsync", full)
    with pytest.raises(OutputPathError, match="no space left on the device.*ENOSPC"):
        atomic_write_json(path, {"new": True, "big": list(range(1000))})
    monkeypatch.undo()
    assert json.loads(path.read_text()) == {"old": True}
    assert _leftovers(tmp_path) == ["run.json"]


def test_disk_full_while_streaming_leaves_nothing(tmp_path):
    path = tmp_path / "dump.txt"
    with pytest.raises(OutputPathError, match="ENOSPC"):
        with atomic_open(path, "w") as fh:
            fh.write("ITEM: TIMESTEP\n")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert _leftovers(tmp_path) == []


def test_failure_that_is_not_an_os_error_also_cleans_up(tmp_path):
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_open(tmp_path / "x.txt") as fh:
            fh.write("partial")
            raise RuntimeError("boom")
    assert _leftovers(tmp_path) == []


def test_unserialisable_json_creates_no_file(tmp_path):
    with pytest.raises(ValueError):
        atomic_write_json(tmp_path / "r.json", {"x": float("nan")})
    assert _leftovers(tmp_path) == []


def test_read_only_folder_is_a_clear_error(tmp_path, monkeypatch):
    def read_only(*args, **kwargs):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS))

    monkeypatch.setattr(tempfile, "mkstemp", read_only)
    with pytest.raises(OutputPathError, match="read-only") as info:
        ensure_writable_dir(tmp_path)
    assert str(tmp_path) in str(info.value)
    with pytest.raises(OutputPathError, match="read-only"):
        atomic_write_text(tmp_path / "a.txt", "x")


def test_file_in_place_of_the_folder(tmp_path):
    blocker = tmp_path / "out"
    blocker.write_text("I am a file")
    with pytest.raises(OutputPathError, match="is a file, not a folder"):
        ensure_writable_dir(blocker)
    with pytest.raises(OutputPathError, match="cannot create|cannot write"):
        ensure_writable_dir(blocker / "sub")
    with pytest.raises(OutputPathError, match="not a folder|ENOTDIR"):
        atomic_write_text(blocker / "run.json", "{}")
    assert blocker.read_text() == "I am a file"


def test_ensure_writable_dir_creates_and_leaves_no_probe(tmp_path):
    target = tmp_path / "a" / "b"
    assert ensure_writable_dir(target) == target
    assert target.is_dir() and _leftovers(target) == []
    with pytest.raises(OutputPathError, match="does not exist"):
        ensure_writable_dir(tmp_path / "missing", create=False)
