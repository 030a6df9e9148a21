"""Interrupted, damaged and foreign files: readable where possible, a clear error otherwise."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import textwrap
import time
import warnings

import h5py
import numpy as np
import pytest

from granmix.core import GranmixError, InputError
from granmix.snapshots import (
    OutputPathError,
    SnapshotFormatError,
    SnapshotWriter,
    open_snapshots,
)
from granmix.snapshots import hdf5 as hdf5_module


def _write(path, snap, n, **kw):
    with SnapshotWriter(path, snap.run_attrs(), **kw) as w:
        for k in range(n):
            w.write(snap.make_frame(k, time=0.1 * k))


KILLED_WRITER = textwrap.dedent("""
    import os, signal, sys
    from granmix.snapshots import SnapshotWriter, schema
    sys.path.insert(0, sys.argv[2])
    from conftest import make_frame, run_attrs
    w = SnapshotWriter(sys.argv[1], run_attrs())
    for k in range(3):
        w.write(make_frame(k, time=0.1 * k))
    # the 4th snapshot dies after its arrays are on disk but before it is marked complete
    real = schema.write_frame
    def write_then_die(group, frame, **kw):
        real(group, frame, **kw)
        group.file.flush()
        os.kill(os.getpid(), signal.SIGKILL)
    import granmix.snapshots.hdf5 as h
    h.write_frame = write_then_die
    w.write(make_frame(3, time=0.3))
""")


def test_killed_writer_leaves_a_readable_file_and_resume_continues(tmp_path, snap):
    path = tmp_path / "run.h5"
    here = os.path.dirname(__file__)
    proc = subprocess.run([sys.executable, "-c", KILLED_WRITER, str(path), here],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    with pytest.warns(RuntimeWarning, match="incomplete trailing snapshot"):
        reader = open_snapshots(path)
    with reader:
        assert len(reader) == 3
        np.testing.assert_array_equal(reader.times, [0.0, 0.1, 0.2])
        snap.assert_frames_identical(reader[2], snap.make_frame(2, time=0.2))
    # resume: the unfinished group is dropped and numbering goes on at 3
    with pytest.warns(RuntimeWarning, match="incomplete"):
        w = SnapshotWriter(path, snap.run_attrs(), mode="a")
    with w:
        assert len(w) == 3
        assert w.write(snap.make_frame(30, time=0.3)) == 3
        assert w.write(snap.make_frame(40, time=0.4)) == 4
    with open_snapshots(path) as r:
        np.testing.assert_array_equal(r.indices, [0, 1, 2, 3, 4])
        snap.assert_frames_identical(r[3], snap.make_frame(30, time=0.3))


def test_append_to_a_closed_file_continues_numbering(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 2)
    with SnapshotWriter(path, None, mode="a") as w:
        assert w.write(snap.make_frame(9, time=0.9)) == 2
    with open_snapshots(path) as r:
        assert len(r) == 3 and r.times[-1] == 0.9


def test_append_with_different_run_metadata_is_refused(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 1)
    with pytest.raises(InputError, match="D43"):
        SnapshotWriter(path, snap.run_attrs(D43=2e-3), mode="a")


def test_existing_file_is_not_overwritten_by_default(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 2)
    with pytest.raises(OutputPathError, match="exists"):
        SnapshotWriter(path, snap.run_attrs())
    with open_snapshots(path) as r:
        assert len(r) == 2
    _write(path, snap, 1, mode="w")
    with open_snapshots(path) as r:
        assert len(r) == 1


def test_truncated_file_names_the_file(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 4)
    size = path.stat().st_size
    with open(path, "r+b") as fh:
        fh.truncate(size // 2)
    with pytest.raises(SnapshotFormatError, match="run.h5") as info:
        with open_snapshots(path) as r:
            list(r)
    assert "truncated" in str(info.value) or "damaged" in str(info.value)


@pytest.mark.parametrize("content, problem", [
    (b"", "empty"),
    (b"time,x,y\n0,1,2\n", "not an HDF5 file"),
    (b"\x89HDF\r\n\x1a\n" + b"\0" * 40, "not an HDF5 file|damaged"),
])
def test_bad_bytes_give_a_clear_error(tmp_path, content, problem):
    path = tmp_path / "x.h5"
    path.write_bytes(content)
    with pytest.raises(SnapshotFormatError, match=problem) as info:
        open_snapshots(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, GranmixError) and isinstance(info.value, InputError)


def test_foreign_hdf5_file_is_recognised(tmp_path):
    path = tmp_path / "other.h5"
    with h5py.File(path, "w") as fh:
        fh["data"] = np.arange(4)
        fh.attrs["creator"] = "someone else"
    with pytest.raises(SnapshotFormatError, match="not granmix snapshots.*no 'format'"):
        open_snapshots(path)
    with pytest.raises(SnapshotFormatError, match="not granmix"):
        SnapshotWriter(path, None, mode="a")


def test_newer_schema_and_missing_path(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 1)
    with h5py.File(path, "a") as fh:
        fh.attrs["schema_version"] = 99
    with pytest.raises(SnapshotFormatError, match="schema version 99"):
        open_snapshots(path)
    with pytest.raises(SnapshotFormatError, match="does not exist"):
        open_snapshots(tmp_path / "nope.h5")
    with pytest.raises(SnapshotFormatError, match="folder"):
        open_snapshots(tmp_path)


def test_damaged_complete_group_is_reported(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 2)
    with h5py.File(path, "a") as fh:
        del fh["snapshots/000001/particles/mass"]
    with open_snapshots(path) as r:
        r[0]
        with pytest.raises(SnapshotFormatError, match="000001 is damaged"):
            r[1]


def test_disk_full_during_a_write_keeps_earlier_snapshots(tmp_path, snap, monkeypatch):
    """ENOSPC raised while the arrays are written (simulated: h5py reports it as OSError)."""
    path = tmp_path / "run.h5"
    w = SnapshotWriter(path, snap.run_attrs())
    w.write(snap.make_frame(0))
    real = hdf5_module.write_frame

    def fill_disk(group, frame, **kw):
        real(group, frame, **kw)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(hdf5_module, "write_frame", fill_disk)
    with pytest.raises(OutputPathError, match="snapshot 1 not written: no space left"):
        w.write(snap.make_frame(1))
    w.close()
    with open_snapshots(path) as r:
        assert len(r) == 1
        snap.assert_frames_identical(r[0], snap.make_frame(0))


def test_writer_into_a_file_in_place_of_a_folder(tmp_path, snap):
    """As root, chmod cannot make a folder read-only; a file where the folder should be gives
    the same kind of failure (the OS refuses to create the file)."""
    blocker = tmp_path / "out"
    blocker.write_text("not a folder")
    with pytest.raises(OutputPathError, match="cannot create"):
        SnapshotWriter(blocker / "run.h5", snap.run_attrs())


READ_LIVE = textwrap.dedent("""
    import sys
    from granmix.snapshots import open_snapshots
    with open_snapshots(sys.argv[1]) as r:
        print(len(r), r[-1].time)
""")


def test_a_running_run_can_be_inspected(tmp_path, snap):
    """While the writer holds the file (and its lock), readers in this process and in another
    process see the complete snapshots so far."""
    path = tmp_path / "run.h5"
    with SnapshotWriter(path, snap.run_attrs()) as w:
        w.write(snap.make_frame(0, time=0.0))
        w.write(snap.make_frame(1, time=0.5))
        with open_snapshots(path) as r:
            assert len(r) == 2
            snap.assert_frames_identical(r[1], snap.make_frame(1, time=0.5))
        out = subprocess.run([sys.executable, "-c", READ_LIVE, str(path)], capture_output=True,
                             text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        assert out.stdout.split() == ["2", "0.5"]
        w.write(snap.make_frame(2, time=1.0))
    with open_snapshots(path) as r:
        assert len(r) == 3


def _damage_group(path, name):
    """Overwrite the object header of a snapshot group, as a kill during HDF5's metadata write
    can (seen in 1 of 25 random SIGKILLs of a writer)."""
    with h5py.File(path, "r") as fh:
        addr = h5py.h5o.get_info(fh[f"snapshots/{name}"].id).addr
    with open(path, "r+b") as fh:
        fh.seek(addr)
        fh.write(b"\xff" * 32)


def test_damaged_last_group_is_skipped_and_repaired_on_append(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 3)
    _damage_group(path, "000002")
    with pytest.warns(RuntimeWarning, match="1 of them damaged"):
        reader = open_snapshots(path)
    with reader:
        assert len(reader) == 2
        snap.assert_frames_identical(reader[1], snap.make_frame(1, time=0.1))
    with pytest.warns(RuntimeWarning, match="rewriting the file"):
        w = SnapshotWriter(path, snap.run_attrs(), mode="a")
    with w:
        assert w.write(snap.make_frame(7, time=0.7)) == 2
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with open_snapshots(path) as r:
            np.testing.assert_array_equal(r.indices, [0, 1, 2])
            snap.assert_frames_identical(r[0], snap.make_frame(0, time=0.0))
            snap.assert_frames_identical(r[2], snap.make_frame(7, time=0.7))
            assert r.attrs["config"] == snap.run_attrs()["config"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.h5"]


def test_refused_append_leaves_the_file_untouched(tmp_path, snap):
    path = tmp_path / "run.h5"
    _write(path, snap, 2)
    with h5py.File(path, "a") as fh:  # an unfinished third group
        fh["snapshots"].create_group("000002")
    before = path.read_bytes()
    with pytest.raises(InputError, match="geometry"):
        SnapshotWriter(path, snap.run_attrs(geometry="lees_edwards"), mode="a")
    assert path.read_bytes() == before


WRITE_FOREVER = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[2])
    from conftest import make_frame, run_attrs
    from granmix.snapshots import SnapshotWriter
    w = SnapshotWriter(sys.argv[1], run_attrs())
    print("ready", flush=True)
    k = 0
    while True:
        w.write(make_frame(k % 5, n=3000, m=6000, time=float(k)))
        k += 1
        print(k, flush=True)
""")


@pytest.mark.slow
def test_sigkill_at_random_moments_never_loses_a_written_snapshot(tmp_path, snap):
    """20 writers killed with SIGKILL after a seeded random delay: every snapshot whose write()
    had returned is read back, and an append continues the numbering."""
    rng = np.random.default_rng(2024)
    for trial in range(20):
        path = tmp_path / f"run{trial}.h5"
        proc = subprocess.Popen([sys.executable, "-c", WRITE_FOREVER, str(path),
                                 os.path.dirname(__file__)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.1, 1.5))
        proc.send_signal(signal.SIGKILL)
        lines = proc.communicate()[0].split()
        returned = int(lines[-1]) if lines else 0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            with open_snapshots(path) as r:
                assert len(r) >= returned
                np.testing.assert_array_equal(r.times, np.arange(len(r), dtype=float))
                list(r)
            with SnapshotWriter(path, snap.run_attrs(), mode="a") as w:
                assert w.write(snap.make_frame(0, time=-1.0)) == len(r)


def test_nearly_full_disk_is_refused_before_writing(tmp_path, snap, monkeypatch):
    from granmix.snapshots import atomic

    path = tmp_path / "run.h5"
    w = SnapshotWriter(path, snap.run_attrs())
    w.write(snap.make_frame(0))
    monkeypatch.setattr(atomic, "free_bytes", lambda folder: 3 << 20)  # 3 MB left
    with pytest.raises(OutputPathError, match="nearly full.*1 snapshots before it are intact"):
        w.write(snap.make_frame(1))
    monkeypatch.undo()
    assert w.write(snap.make_frame(2)) == 1  # still usable once space is back
    w.close()
    with open_snapshots(path) as r:
        assert len(r) == 2


FILL_DISK = textwrap.dedent("""
    import sys
    sys.path.insert(0, sys.argv[2])
    from conftest import make_frame, run_attrs
    from granmix.snapshots import OutputPathError, SnapshotWriter
    w = SnapshotWriter(sys.argv[1], run_attrs())
    k = 0
    try:
        while True:
            w.write(make_frame(k, n=3000, m=2000))
            k += 1
    except OutputPathError as exc:
        print(k, exc)
    w.close()
""")


@pytest.fixture
def small_tmpfs(mount_tmpfs):
    """A real 8 MB file system (tests/conftest.py; skipped without root and mount rights)."""
    return mount_tmpfs("8m")


def test_real_disk_full_and_read_only_file_system(small_tmpfs, snap):
    from granmix.snapshots import atomic_write_bytes, ensure_writable_dir

    path = small_tmpfs / "run.h5"
    out = subprocess.run([sys.executable, "-c", FILL_DISK, str(path), os.path.dirname(__file__)],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    written, message = out.stdout.split(" ", 1)
    assert "nearly full" in message and int(written) > 3
    with open_snapshots(path) as r:  # refused before writing: the file is whole
        assert len(r) == int(written)
        list(r)
    with pytest.raises(OutputPathError, match="ENOSPC"):
        atomic_write_bytes(small_tmpfs / "big.bin", b"x" * (8 << 20))
    assert sorted(p.name for p in small_tmpfs.iterdir()) == ["run.h5"]
    subprocess.run(["mount", "-o", "remount,ro", str(small_tmpfs)], check=True)
    with pytest.raises(OutputPathError, match="read-only"):
        ensure_writable_dir(small_tmpfs)
    with pytest.raises(OutputPathError, match="read-only"):
        atomic_write_bytes(small_tmpfs / "run.json", b"{}")
    with pytest.raises(OutputPathError, match="cannot create"):
        SnapshotWriter(small_tmpfs / "new.h5", snap.run_attrs())
    with open_snapshots(path) as r:  # still readable on the read-only mount
        assert len(r) == int(written)
