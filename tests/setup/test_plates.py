"""Rough plates: coverage as requested, no overlaps, no gap at the periodic seam, layers."""

from __future__ import annotations

import numpy as np
import pytest

from granmix.core import InputError
from granmix.materials import Mixture, Phase
from granmix.setup import rough_plate

MONO = Mixture.monodisperse()
BI = Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5))


def _probes(lengths, n=120):
    g = (np.arange(n) + 0.5) / n
    return np.stack(np.meshgrid(g * lengths[0], g * lengths[1], indexing="ij"), -1).reshape(-1, 2)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_monolayer_is_dense_and_seamless(seed, checks):
    D = MONO.D43
    L = np.array([10 * D, 10 * D])
    plate = rough_plate(MONO, L[0], L[1], 0.01, seed=seed, coverage=0.8)
    xz = plate.position[:, [0, 2]]
    assert np.all(plate.position[:, 1] == 0.01) and np.all(plate.layer == 1)
    # coverage reported = disc area / plate area, within one disc of the request
    area = np.sum(np.pi * plate.radius**2) / (L[0] * L[1])
    assert plate.coverage == pytest.approx(area, rel=1e-12)
    assert abs(plate.coverage - 0.8) <= np.pi * D**2 / 4 / (L[0] * L[1])
    gap = checks.min_gap(plate.position, plate.radius, [L[0], 1.0, L[1]], (True, False, True))
    assert gap >= 0.0
    # Largest empty circle: at coverage 0.8 no hole has a radius above 0.4 D anywhere, and the
    # strips within one D of the seams (x = 0 = Lx, z = 0 = Lz) are no exception. A generator
    # blind to periodicity leaves a gap about a disc radius (0.5 D) wide along the seam.
    probes = _probes(L)
    hole = checks.hole_radius(probes, xz, plate.radius, L)
    seam = (np.minimum(probes[:, 0], L[0] - probes[:, 0]) < D) | \
           (np.minimum(probes[:, 1], L[1] - probes[:, 1]) < D)
    assert hole.max() < 0.4 * D
    assert hole[seam].max() < 0.4 * D
    # probe-grid estimate of the covered area agrees with the exact coverage (grid error)
    assert np.mean(hole == 0) == pytest.approx(plate.coverage, abs=0.01)


def test_plate_of_mixture_and_of_d_max():
    D = BI.D43
    mixed = rough_plate(BI, 8 * D, 8 * D, 0.0, seed=4, sizes="mixture")
    v = mixed.radius**3
    eps_small = v[mixed.phase == 0].sum() / v.sum()
    assert eps_small == pytest.approx(0.5, abs=(2.5e-3) ** 3 / v.sum())  # one large grain
    big = rough_plate(BI, 8 * D, 8 * D, 0.0, seed=4, sizes="d_max")
    assert np.all(big.radius == 2.5e-3) and np.all(big.phase == 1)
    # a phase present with fraction 0 is not a plate size
    absent = Mixture((Phase(2e-3), Phase(5e-3), Phase(8e-3)), (0.5, 0.5, 0.0))
    plate = rough_plate(absent, 8 * D, 8 * D, 0.0, seed=4, sizes="d_max")
    assert np.all(plate.phase == 1)
    rho = BI.phases[1].density
    np.testing.assert_allclose(big.mass, rho * np.pi * 5e-3**3 / 6, rtol=1e-14)


@pytest.mark.parametrize("facing", [+1, -1])
def test_second_layer_nests_behind_and_closes_holes(facing, checks):
    D = BI.D43
    L = np.array([8 * D, 8 * D])
    plate = rough_plate(BI, L[0], L[1], 0.05, seed=7, layers=2, facing=facing, coverage=0.75)
    one, two = plate.layer == 1, plate.layer == 2
    assert one.sum() == two.sum()
    assert np.all(facing * (plate.position[two, 1] - 0.05) <= 0)  # behind layer 1
    # every second-layer grain is at most a contact distance behind the plane
    assert np.all(np.abs(plate.position[two, 1] - 0.05) <= 2 * plate.radius.max())
    gap = checks.min_gap(plate.position, plate.radius, [L[0], 1.0, L[1]], (True, False, True))
    assert 0.0 <= gap < 1e-6 * D  # touching (nested), never overlapping
    assert plate.coverage == pytest.approx(0.75, abs=0.01)
    assert plate.projected_coverage > 0.9 > plate.coverage
    # the projected coverage agrees with an independent probe-grid estimate
    probes = _probes(L, 120)
    hole = checks.hole_radius(probes, plate.position[:, [0, 2]], plate.radius, L)
    assert np.mean(hole == 0) == pytest.approx(plate.projected_coverage, abs=0.01)
    # largest hole of the union: both are grid estimates, each low by at most spacing/sqrt(2)
    slack = 2 * (L[0] / 120 + BI.d_min / 10) / np.sqrt(2)
    assert plate.max_hole_diameter == pytest.approx(2 * hole.max(), abs=slack)
    assert plate.max_hole_diameter < BI.d_min  # two layers: no 2 mm grain falls through
    extent = plate.facing_extent
    assert extent == pytest.approx(0.05 + facing * plate.radius[one].max())


def test_reproducible():
    D = MONO.D43
    a = rough_plate(MONO, 6 * D, 6 * D, 0.0, seed=9, layers=2)
    b = rough_plate(MONO, 6 * D, 6 * D, 0.0, seed=9, layers=2)
    np.testing.assert_array_equal(a.position, b.position)


@pytest.mark.parametrize("kwargs, field", [
    ({"coverage": 0.9}, "coverage"), ({"coverage": 0.0}, "coverage"), ({"layers": 3}, "layers"),
    ({"sizes": "d_min"}, "sizes"), ({"facing": 0}, "facing"), ({"Lx": 0.009}, "Lx"),
])
def test_bad_plate_arguments(kwargs, field):
    args = {"Lx": 0.05, "Lz": 0.05, "y": 0.0}
    args.update({k: kwargs.pop(k) for k in ("Lx",) if k in kwargs})
    with pytest.raises(InputError, match=field):
        rough_plate(MONO, args["Lx"], args["Lz"], args["y"], seed=0, **kwargs)
