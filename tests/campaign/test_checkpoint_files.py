"""Checkpoint files: exact round trip, atomic writes keeping the newest two, and every
kind of damaged file detected with a clear error and skipped for the previous checkpoint."""

import errno
import os

import h5py
import numpy as np
import pytest

from granmix.campaign.cells.lees_edwards import build_bulk_cell
from granmix.campaign.run import checkpoint as ck
from granmix.config.run import RunConfig
from granmix.core.errors import InputError
from granmix.snapshots import OutputPathError

TINY_LE = {"seed": 3, "cell": {"kind": "lees_edwards", "length_x": 5.0, "length_z": 5.0,
                               "bed_height": 5.0},
           "state": {"inertial_number": 0.3}}
PROTOCOL = {"phase": "transient", "strain": 0.1 + 0.2, "history": [{"gap": 1e-3 / 3}],
            "stresses": [{"shear_stress": float("nan")}]}


@pytest.fixture(scope="module")
def cell():
    cell = build_bulk_cell(RunConfig.model_validate(TINY_LE), threads=1)
    cell.set_drive(0.05)
    cell.simulation.run(300)  # springs and a Lees-Edwards offset to carry over
    return cell


def _write(folder, cell, seq, keep=2):
    return ck.write_checkpoint(folder, seq, cell.simulation.export_state(), PROTOCOL,
                               {"seed": 3}, keep=keep)


def test_round_trip_is_exact_and_continues_bit_identically(tmp_path, cell):
    sim = cell.simulation
    exported = sim.export_state()
    path = _write(tmp_path, cell, 1)
    back = ck.read_checkpoint(path)
    assert back.sequence == 1 and back.config == {"seed": 3}
    # JSON keeps every float exactly (repr round trip), NaN included
    assert back.protocol["strain"] == PROTOCOL["strain"]
    assert back.protocol["history"] == PROTOCOL["history"]
    assert np.isnan(back.protocol["stresses"][0]["shear_stress"])
    for name, value in exported.items():
        if isinstance(value, np.ndarray):
            assert back.engine[name].dtype == value.dtype, name
            assert np.array_equal(back.engine[name], value), name
        else:
            assert back.engine[name] == value, name
    # The restored system continues exactly as the original one (same thread count).
    twin = build_bulk_cell(RunConfig.model_validate(TINY_LE), threads=1)
    twin.restore_simulation(back.engine, "shear", threads=1)
    for s in (sim, twin.simulation):
        s.run(400)
    assert np.array_equal(sim.x, twin.simulation.x)
    assert np.array_equal(sim.v, twin.simulation.v)
    assert sim.boundary.params.tolist() == twin.simulation.boundary.params.tolist()


def test_run_in_two_parts_equals_run_in_one():
    """The engine's run(n) split anywhere is the same trajectory (why a checkpoint, which only
    reads between two run calls, cannot change a run)."""
    a = build_bulk_cell(RunConfig.model_validate(TINY_LE), threads=1)
    b = build_bulk_cell(RunConfig.model_validate(TINY_LE), threads=1)
    for c in (a, b):
        c.set_drive(0.05)
    a.simulation.run(1000)
    b.simulation.run(437)
    b.simulation.run(563)
    assert np.array_equal(a.simulation.x, b.simulation.x)
    assert np.array_equal(a.simulation.w, b.simulation.w)


def test_keeps_the_newest_two_and_leaves_no_temporary_file(tmp_path, cell):
    for seq in range(1, 5):
        _write(tmp_path, cell, seq)
    assert [p.name for p in sorted(tmp_path.iterdir())] == ["ckpt-000003.h5", "ckpt-000004.h5"]


def _truncate(path):
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _flip_a_byte(path):
    # a byte inside the largest dataset (positions): HDF5 still opens the file
    with h5py.File(path, "r") as fh:
        offset = fh["engine/x"].id.get_offset()
    with open(path, "r+b") as fh:
        fh.seek(offset + 11)
        byte = fh.read(1)
        fh.seek(offset + 11)
        fh.write(bytes([byte[0] ^ 0xFF]))


def _foreign(path):
    path.unlink()
    with h5py.File(path, "w") as fh:
        fh["data"] = np.arange(3)


def _empty(path):
    path.write_bytes(b"")


def _not_hdf5(path):
    path.write_text("step,x\n1,2\n")


@pytest.mark.parametrize("damage, problem", [(_truncate, "truncated"),
                                             (_flip_a_byte, "digest"),
                                             (_foreign, "not a granmix checkpoint"),
                                             (_empty, "empty"),
                                             (_not_hdf5, "not a readable HDF5")])
def test_damaged_newest_is_named_and_skipped_for_the_previous(tmp_path, cell, damage, problem):
    _write(tmp_path, cell, 1)
    newest = _write(tmp_path, cell, 2)
    damage(newest)
    with pytest.raises(ck.CheckpointFormatError, match=problem) as info:
        ck.read_checkpoint(newest)
    assert str(newest) in str(info.value)
    with pytest.warns(RuntimeWarning, match="skipping checkpoint.*ckpt-000002"):
        assert ck.newest_valid_checkpoint(tmp_path).sequence == 1


def test_no_valid_checkpoint_is_a_clear_error(tmp_path, cell):
    with pytest.raises(InputError, match="valid checkpoint; found none"):
        ck.newest_valid_checkpoint(tmp_path)
    _truncate(_write(tmp_path, cell, 1))
    with pytest.warns(RuntimeWarning), pytest.raises(InputError, match="truncated"):
        ck.newest_valid_checkpoint(tmp_path)


def test_disk_full_mid_write_keeps_the_old_checkpoints_and_no_partial_file(tmp_path, cell,
                                                                          monkeypatch):
    _write(tmp_path, cell, 1)
    real_fsync = os.fsync

    def full(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputPathError, match="disk full"):
        _write(tmp_path, cell, 2)
    monkeypatch.setattr(os, "fsync", real_fsync)
    assert [p.name for p in tmp_path.iterdir()] == ["ckpt-000001.h5"]
    assert ck.read_checkpoint(tmp_path / "ckpt-000001.h5").sequence == 1


def test_nearly_full_disk_is_refused_before_writing(tmp_path, cell, monkeypatch):
    monkeypatch.setattr(ck, "free_bytes", lambda folder: 1 << 20)
    with pytest.raises(OutputPathError, match="nearly full"):
        _write(tmp_path, cell, 1)
    assert list(tmp_path.iterdir()) == []
