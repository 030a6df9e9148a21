"""Reader and writer of LAMMPS data files (atom style sphere)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from granmix.core import InputError
from granmix.setup.lammps_data import (
    LammpsData,
    read_lammps_data,
    replicate,
    write_lammps_data,
)


def _shared_dir() -> Path:
    env = os.environ.get("GRANMIX_SHARED")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / ".." / "shared"


SHARED_STATE = _shared_dir() / "bench" / "shear-le-4000.data"


def _random_state(n: int, seed: int) -> LammpsData:
    rng = np.random.default_rng(seed)
    lo = rng.uniform(-1.0, 0.0, 3)
    hi = lo + rng.uniform(0.5, 2.0, 3)
    return LammpsData(
        ids=np.arange(1, n + 1, dtype=np.int64) * 3,
        types=rng.integers(1, 4, n).astype(np.int32),
        diameter=rng.uniform(1e-3, 5e-3, n),
        density=rng.uniform(500.0, 2500.0, n),
        position=lo + rng.random((n, 3)) * (hi - lo),
        image=rng.integers(-2, 3, (n, 3)),
        velocity=rng.normal(size=(n, 3)),
        omega=rng.normal(scale=1e3, size=(n, 3)),
        lo=lo, hi=hi, tilt=np.array([0.3, 0.0, 0.0]), n_types=3, comment="test state",
    )


def _assert_same(a: LammpsData, b: LammpsData):
    for name in ("ids", "types", "diameter", "density", "position", "image", "velocity",
                 "omega", "lo", "hi", "tilt"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype.kind == y.dtype.kind, name
        np.testing.assert_array_equal(x, y, err_msg=name)
    assert a.n_types == b.n_types


def test_round_trip_is_bit_identical(tmp_path):
    state = _random_state(200, seed=1)
    path = tmp_path / "state.data"
    write_lammps_data(path, state)
    _assert_same(state, read_lammps_data(path))


def test_reader_sorts_rows_by_atom_id(tmp_path):
    state = _random_state(50, seed=2)
    perm = np.random.default_rng(3).permutation(50)
    shuffled = LammpsData(**{**state.__dict__, **{
        k: getattr(state, k)[perm] for k in ("ids", "types", "diameter", "density", "position",
                                             "image", "velocity", "omega")}})
    path = tmp_path / "shuffled.data"
    write_lammps_data(path, shuffled)
    _assert_same(state, read_lammps_data(path))


@pytest.mark.skipif(not SHARED_STATE.exists(), reason=f"shared state {SHARED_STATE} not present")
def test_shared_shear_state():
    data = read_lammps_data(SHARED_STATE)
    assert len(data) == 4000
    np.testing.assert_array_equal(data.ids, np.arange(1, 4001))
    # the canonical state: monodisperse d = 5 mm, rho = 1050, phi = 0.58 (the box is
    # sized for it; 3 decimals is the precision the issue states)
    assert np.all(data.diameter == 0.005) and np.all(data.density == 1050.0)
    assert data.volume_fraction == pytest.approx(0.58, abs=5e-4)
    assert data.tilt[0] != 0.0 and data.tilt[1] == data.tilt[2] == 0.0
    # sheared state: mean vx grows linearly with y; slope near gammadot = I sqrt(P/rho)/d
    pos = data.wrapped_position()
    assert np.all(pos >= data.lo) and np.all(pos < data.hi)
    slope = np.polyfit(pos[:, 1], data.velocity[:, 0], 1)[0]
    gammadot = 0.01 * np.sqrt(2000.0 / 1050.0) / 0.005
    assert slope == pytest.approx(gammadot, rel=0.1)  # steady state: fluctuations of ~10 %
    particles = data.particles()
    assert len(particles) == 4000 and not particles.frozen.any()
    box = data.box(shear_velocity=gammadot * data.lengths[1])
    assert box.xy_offset == data.tilt[0] and all(box.periodic)


def test_wrap_applies_the_sheared_image_rule():
    state = _random_state(1, seed=4)
    length = state.lengths
    inside = state.lo + 0.25 * length
    # the same particle one period up in y sits one tilt further in x, then one period in x
    moved = inside + np.array([state.tilt[0] + length[0], length[1], -length[2]])
    state = LammpsData(**{**state.__dict__, "position": moved[None, :]})
    np.testing.assert_allclose(state.wrapped_position()[0], inside, rtol=0, atol=1e-12)


def test_replicate_keeps_phi_strain_and_shear_profile():
    rng = np.random.default_rng(5)
    n, gammadot = 300, 3.0
    lo, hi = np.zeros(3), np.array([1.0, 1.2, 0.8])
    pos = rng.random((n, 3)) * hi
    pos[:, 0] += 0.4 * pos[:, 1] / hi[1]  # inside the tilted box
    vel = np.zeros((n, 3))
    vel[:, 0] = gammadot * (pos[:, 1] - 0.6)
    state = LammpsData(ids=np.arange(1, n + 1), types=np.ones(n, np.int32),
                       diameter=np.full(n, 0.05), density=np.full(n, 1000.0), position=pos,
                       image=np.zeros((n, 3), np.int64), velocity=vel, omega=np.zeros((n, 3)),
                       lo=lo, hi=hi, tilt=np.array([0.4, 0.0, 0.0]))
    big = replicate(state, (2, 2, 2), shear_rate=gammadot)
    assert len(big) == 8 * n and len(np.unique(big.ids)) == 8 * n
    assert big.volume_fraction == pytest.approx(state.volume_fraction, rel=1e-12)
    assert big.tilt[0] / big.lengths[1] == pytest.approx(state.tilt[0] / state.lengths[1])
    # an exactly linear profile stays exactly linear (no saw-tooth), zero mean
    coef = np.polyfit(big.position[:, 1], big.velocity[:, 0], 1)
    assert coef[0] == pytest.approx(gammadot, rel=1e-10)
    assert big.velocity[:, 0].mean() == pytest.approx(0.0, abs=1e-12)
    w = big.wrapped_position()
    assert np.all(w >= big.lo) and np.all(w < big.hi)


_GOOD = """LAMMPS data file
2 atoms
1 atom types
0 1 xlo xhi
0 1 ylo yhi
0 1 zlo zhi

Atoms # sphere

1 1 0.1 1000 0.5 0.5 0.5
2 1 0.1 1000 0.2 0.5 0.5

Velocities

1 0 0 0 0 0 0
2 0 0 0 0 0 0
"""


@pytest.mark.parametrize(
    ("old", "new", "line", "problem"),
    [
        ("2 1 0.1 1000 0.2 0.5 0.5\n", "2 1 0.1 1000 0.2 0.5\n", 11, "7 or 10 numbers"),
        ("2 1 0.1 1000 0.2", "2 1 0.1 1000 abc", 11, "7 or 10 numbers"),
        ("2 1 0.1 1000 0.2", "1 1 0.1 1000 0.2", 11, "unique atom IDs"),
        ("2 1 0.1 1000 0.2", "2 2 0.1 1000 0.2", 11, "atom type in 1..1"),
        ("2 1 0.1 1000 0.2", "2 1 -0.1 1000 0.2", 11, "diameter > 0"),
        ("Atoms # sphere", "Atoms # atomic", 8, "atom style sphere"),
        ("2 0 0 0 0 0 0", "3 0 0 0 0 0 0", 16, "each atom ID"),
        ("2 0 0 0 0 0 0", "2 0 0 0 0 0", 16, "7 numbers"),
        ("0 1 zlo zhi", "0 1 zlo zhi\n4 bonds", 7, "0 bonds"),
        ("Velocities", "Bonds", 13, "a section of atom style sphere"),
        ("2 atoms", "3 atoms", 13, "3 data lines before the next section"),
    ],
)
def test_malformed_file_names_line_and_problem(tmp_path, old, new, line, problem):
    path = tmp_path / "bad.data"
    assert old in _GOOD
    path.write_text(_GOOD.replace(old, new, 1))
    with pytest.raises(InputError) as err:
        read_lammps_data(path)
    assert err.value.field == f"{path} line {line}"
    assert problem in err.value.allowed


def test_good_file_parses(tmp_path):
    path = tmp_path / "good.data"
    path.write_text(_GOOD)
    data = read_lammps_data(path)
    np.testing.assert_array_equal(data.position[:, 0], [0.5, 0.2])
    assert data.volume_fraction == pytest.approx(2 * np.pi * 0.1**3 / 6)
