"""Snapshot files give back exactly the frames written."""

from __future__ import annotations

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from granmix.core import Box, Contacts, Frame, InputError, Particles
from granmix.materials import Mixture, Phase
from granmix.snapshots import (
    FORMAT_NAME,
    SCHEMA_VERSION,
    SnapshotWriter,
    open_snapshots,
    run_attrs,
)


@pytest.mark.parametrize("compression", ["gzip", "lzf", None])
def test_round_trip_is_bit_identical(tmp_path, compression, snap):
    frames = [snap.make_frame(0, time=0.0), snap.make_frame(1, lees_edwards=True, time=0.1),
              snap.make_frame(2, n=5, m=0, time=0.2), snap.make_frame(3, n=0, m=0, time=0.3)]
    path = tmp_path / "s.h5"
    with SnapshotWriter(path, snap.run_attrs(), compression=compression) as w:
        assert [w.write(f) for f in frames] == [0, 1, 2, 3]
        assert len(w) == 4
    with open_snapshots(path) as r:
        assert len(r) == 4
        np.testing.assert_array_equal(r.times, [0.0, 0.1, 0.2, 0.3])
        for a, b in zip(frames, r, strict=True):
            snap.assert_frames_identical(a, b)
        snap.assert_frames_identical(frames[-1], r[-1])
        assert [f.time for f in r[1:3]] == [0.1, 0.2]
        with pytest.raises(IndexError):
            r[4]


def test_empty_contacts_keep_their_shape(tmp_path, snap):
    frame = snap.make_frame(5, m=0)
    assert len(frame.contacts) == 0
    with SnapshotWriter(tmp_path / "s.h5", snap.run_attrs()) as w:
        w.write(frame)
    with open_snapshots(tmp_path / "s.h5") as r:
        back = r[0]
    assert back.contacts.force.shape == (0, 3) and back.contacts.i.dtype == np.int64
    snap.assert_frames_identical(frame, back)


def test_run_metadata_round_trip(tmp_path, snap):
    attrs = snap.run_attrs(P=2000.0, label="mono-5mm", n_threads=2)
    with SnapshotWriter(tmp_path / "s.h5", attrs) as w:
        w.write(snap.make_frame())
    with open_snapshots(tmp_path / "s.h5") as r:
        got = r.attrs
    assert got["format"] == FORMAT_NAME and got["schema_version"] == SCHEMA_VERSION
    assert got["D43"] == 5e-3 and got["rho_s"] == 1050.0 and got["geometry"] == "plane_shear"
    np.testing.assert_array_equal(got["gravity"], [0.0, -9.81, 0.0])
    assert got["config"] == attrs["config"]
    assert got["P"] == 2000.0 and got["label"] == "mono-5mm" and got["n_threads"] == 2


def test_arrays_are_chunked_and_compressed(tmp_path, snap):
    frame = snap.make_frame(0, n=2000, m=3000)
    with SnapshotWriter(tmp_path / "s.h5", snap.run_attrs()) as w:
        w.write(frame)
    with h5py.File(tmp_path / "s.h5", "r") as fh:
        ds = fh["snapshots/000000/particles/position"]
        assert ds.compression == "gzip" and ds.shuffle and ds.chunks is not None
        # constant per-particle data compress well: the ids (a permutation) and the radii
        # (random) do not, but frozen flags (1 bit of entropy per byte) must shrink
        assert fh["snapshots/000000/particles/frozen"].id.get_storage_size() < 2000


@pytest.mark.parametrize("bad, field", [
    ({"D43": -1.0}, "D43"), ({"D43": float("nan")}, "D43"), ({"rho_s": 0}, "rho_s"),
    ({"geometry": "couette"}, "geometry"), ({"gravity": [0, 1]}, "gravity"),
    ({"config": {"x": object()}}, "config"), ({"format": "mine"}, "format"),
    ({"extra": {"a": 1}}, "extra"),
])
def test_bad_run_metadata_is_refused_by_field(tmp_path, bad, field, snap):
    with pytest.raises(InputError, match=field):
        SnapshotWriter(tmp_path / "s.h5", snap.run_attrs(**bad))
    assert not (tmp_path / "s.h5").exists()


def test_run_attrs_from_a_mixture(tmp_path, snap):
    mix = Mixture((Phase(2e-3), Phase(5e-3, density=2500.0)), (0.5, 0.5))
    attrs = run_attrs(mix, "plane_shear", [0, -9.81, 0], {"seed": 1}, P=2000.0)
    assert attrs["D43"] == pytest.approx(3.5e-3) and attrs["rho_s"] == pytest.approx(1775.0)
    with SnapshotWriter(tmp_path / "s.h5", attrs) as w:
        w.write(snap.make_frame())
    with open_snapshots(tmp_path / "s.h5") as r:
        assert r.attrs["delta"] == pytest.approx(mix.polydispersity())
        assert r.attrs["P"] == 2000.0 and r.attrs["config"] == {"seed": 1}
    with pytest.raises(InputError, match="geometry"):
        run_attrs(mix, "couette", [0, 0, 0])


def test_wall_names_that_hdf5_cannot_hold_are_refused(tmp_path, snap):
    f = snap.make_frame()
    bad = Frame(f.time, f.box, f.particles, f.contacts, walls={"top/y": 1.0})
    with SnapshotWriter(tmp_path / "s.h5", snap.run_attrs()) as w:
        with pytest.raises(InputError, match="frame.walls"):
            w.write(bad)
        assert w.write(f) == 0  # the refused frame left nothing behind
    with open_snapshots(tmp_path / "s.h5") as r:
        assert len(r) == 1


def test_missing_required_metadata(tmp_path, snap):
    attrs = snap.run_attrs()
    del attrs["rho_s"]
    with pytest.raises(InputError, match="rho_s"):
        SnapshotWriter(tmp_path / "s.h5", attrs)


# ---------------------------------------------------------------- property-based round trip
_any_float = st.floats(allow_nan=True, allow_infinity=True, allow_subnormal=True, width=64)


@st.composite
def frames(draw):
    n = draw(st.integers(0, 9))
    m = draw(st.integers(0, 6)) if n else 0
    f3 = lambda k: draw(hnp.arrays(np.float64, (k, 3), elements=_any_float))  # noqa: E731
    f1 = lambda k: draw(hnp.arrays(np.float64, (k,), elements=_any_float))  # noqa: E731
    lo = np.array(draw(st.lists(st.floats(-1e3, 1e3), min_size=3, max_size=3)))
    hi = lo + np.array(draw(st.lists(st.floats(1e-6, 1e3), min_size=3, max_size=3)))
    box = Box(lo=lo, hi=hi, periodic=tuple(draw(st.lists(st.booleans(), min_size=3,
                                                         max_size=3))),
              xy_offset=draw(_any_float), shear_velocity=draw(_any_float))
    particles = Particles(
        id=draw(hnp.arrays(np.int64, (n,))), phase=draw(hnp.arrays(np.int32, (n,))),
        radius=f1(n), mass=f1(n), position=f3(n), velocity=f3(n), omega=f3(n),
        frozen=draw(hnp.arrays(np.bool_, (n,))))
    idx = st.integers(0, max(n - 1, 0))
    contacts = Contacts(i=np.array(draw(st.lists(idx, min_size=m, max_size=m)), np.int64),
                        j=np.array(draw(st.lists(idx, min_size=m, max_size=m)), np.int64),
                        force=f3(m), branch=f3(m), point=f3(m))
    walls = draw(st.dictionaries(st.sampled_from(["bottom_y", "top_y", "top_force", "w"]),
                                 hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2,
                                                                          min_side=0),
                                            elements=_any_float), max_size=3))
    return Frame(time=draw(_any_float), box=box, particles=particles, contacts=contacts,
                 walls=walls)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                 HealthCheck.data_too_large])
@given(batch=st.lists(frames(), min_size=1, max_size=3),
       compression=st.sampled_from(["gzip", "lzf", None]))
def test_any_frame_round_trips_bit_identically(tmp_path_factory, batch, compression, snap):
    path = tmp_path_factory.mktemp("h") / "s.h5"
    with SnapshotWriter(path, snap.run_attrs(), compression=compression) as w:
        for f in batch:
            w.write(f)
    with open_snapshots(path) as r:
        assert len(r) == len(batch)
        for a, b in zip(batch, r, strict=True):
            snap.assert_frames_identical(a, b)
