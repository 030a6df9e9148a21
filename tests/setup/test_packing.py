"""Loose packings: no overlaps (seams included), the mixture's volume fractions, seeds, errors."""

from __future__ import annotations

import numpy as np
import pytest

from granmix.core import Box, InputError
from granmix.materials import Mixture, Phase
from granmix.setup import (
    InsertionError,
    counts_for_number,
    counts_for_volume,
    random_loose_packing,
)
from granmix.setup.packing import insert_spheres
from granmix.setup.sizes import largest_remainder

MONO = Mixture.monodisperse()
BI = Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5))
TRI = Mixture((Phase(2e-3), Phase(3e-3, density=2500.0), Phase(5e-3)), (0.2, 0.3, 0.5))


def _one_grain_tolerance(mixture, packing):
    """Allocation error bound: each phase is off by less than one grain of its own volume,
    so its fraction by less than v_i / V_solid (plus the others' rounding)."""
    v = np.pi * mixture.diameters**3 / 6.0
    return float(v.max() / np.sum((4 / 3) * np.pi * packing.radius**3))


@pytest.mark.parametrize("mixture", [MONO, BI, TRI], ids=["mono", "bi", "tri"])
@pytest.mark.parametrize("periodic", [(True, False, True), (True, True, True)],
                         ids=["walls-y", "periodic"])
def test_no_overlaps_inside_region_and_fractions(mixture, periodic, checks):
    D = mixture.D43
    lengths = np.array([6 * D, 8 * D, 6 * D])
    p = random_loose_packing(mixture, lengths, solid_fraction=0.3, seed=11, periodic=periodic)
    assert checks.min_gap(p.position, p.radius, lengths, periodic) >= 0.0
    assert np.all(p.position >= 0) and np.all(p.position < lengths)
    if not periodic[1]:  # walled direction: grains wholly inside
        assert np.all(p.position[:, 1] - p.radius >= 0)
        assert np.all(p.position[:, 1] + p.radius <= lengths[1])
    tol = _one_grain_tolerance(mixture, p)
    np.testing.assert_allclose(p.volume_fractions(mixture), mixture.volume_fractions, atol=tol)
    assert p.solid_fraction == pytest.approx(0.3, abs=tol * 0.3)
    # masses follow the phase densities
    rho = np.array([ph.density for ph in mixture.phases])[p.phase]
    np.testing.assert_allclose(p.mass, rho * (4 / 3) * np.pi * p.radius**3, rtol=1e-14)


def test_grains_use_the_periodic_seam(checks):
    """Grains close across x = 0 / x = Lx exist (they were placed with minimum-image
    distances) and none overlaps there; positions are uniform in x (a seam would thin them)."""
    D = MONO.D43
    lengths = np.array([8 * D, 8 * D, 8 * D])
    p = random_loose_packing(MONO, lengths, solid_fraction=0.33, seed=5)
    x = p.position[:, 0]
    near_lo, near_hi = np.flatnonzero(x < D), np.flatnonzero(x > lengths[0] - D)
    dx = x[near_hi][:, None] - lengths[0] - x[near_lo][None, :]
    rest = p.position[near_hi][:, None, 1:] - p.position[near_lo][None, :, 1:]
    rest[..., 1] -= lengths[2] * np.rint(rest[..., 1] / lengths[2])
    dist = np.sqrt(dx**2 + np.sum(rest**2, axis=-1))
    assert np.sum(dist < 1.2 * D) > 5  # near neighbours across the seam
    assert dist.min() >= D
    # binomial: in each half along x, N/2 +- 4 sqrt(N/4) grains
    n = len(x)
    assert abs(np.sum(x < lengths[0] / 2) - n / 2) < 4 * np.sqrt(n / 4)


def test_same_seed_same_packing_other_seed_other():
    D = BI.D43
    region = Box(lo=[0, 1.0, 0], hi=[5 * D, 1.0 + 6 * D, 5 * D])
    a = random_loose_packing(BI, region, solid_fraction=0.25, seed=3)
    b = random_loose_packing(BI, region, solid_fraction=0.25, seed=3)
    c = random_loose_packing(BI, region, solid_fraction=0.25, seed=4)
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(a.position, c.position)
    assert np.all(a.position[:, 1] >= 1.0)  # the region's lower corner is honoured


def test_n_particles_uses_number_fractions():
    counts = counts_for_number(BI, 1000)
    assert counts.sum() == 1000
    # 50/50 by volume with d 2 and 5 mm: (5/2)^3 = 15.625 small grains per large one
    assert counts[0] / counts[1] == pytest.approx(15.625, rel=0.05)
    D = BI.D43
    p = random_loose_packing(BI, (10 * D, 10 * D, 10 * D), n_particles=1000, seed=1)
    assert len(p) == 1000 and np.bincount(p.phase).tolist() == counts.tolist()


def test_counts_reproduce_the_volume_to_one_grain():
    v = np.pi * TRI.diameters**3 / 6
    counts = counts_for_volume(TRI, 1e-3)
    eps = counts * v / np.sum(counts * v)
    assert np.all(np.abs(counts * v - TRI.volume_fractions * 1e-3) < v)
    np.testing.assert_allclose(eps, TRI.volume_fractions, atol=v.max() / 1e-3)
    assert largest_remainder(np.array([0.4, 0.4, 0.2]), 1).tolist() == [1, 0, 0]
    assert largest_remainder(np.array([2.6, 1.6, 0.8]), 5).sum() == 5


@pytest.mark.parametrize("phi, match", [
    (0.5, "random insertion.*engine compact"), (0.8, "close packing"), (0.0, r"\(0, 0.35\]"),
    (float("nan"), r"\(0, 0.35\]"), ("dense", "a number"),
])
def test_unreachable_solid_fraction_is_refused(phi, match):
    D = MONO.D43
    with pytest.raises(InputError, match=match):
        random_loose_packing(MONO, (5 * D, 5 * D, 5 * D), solid_fraction=phi, seed=0)


def test_bad_arguments():
    D = MONO.D43
    with pytest.raises(InputError, match="exactly one"):
        random_loose_packing(MONO, (5 * D,) * 3, seed=0)
    with pytest.raises(InputError, match="exactly one"):
        random_loose_packing(MONO, (5 * D,) * 3, n_particles=10, solid_fraction=0.1, seed=0)
    with pytest.raises(InputError, match="implied by n_particles"):
        random_loose_packing(MONO, (5 * D,) * 3, n_particles=200, seed=0)  # phi = 0.84
    with pytest.raises(InputError, match="region"):
        random_loose_packing(MONO, (5 * D, -1.0, 5 * D), n_particles=2, seed=0)
    with pytest.raises(InputError, match="seed"):
        random_loose_packing(MONO, (5 * D,) * 3, n_particles=2, seed=-1)
    with pytest.raises(InputError, match="edges longer than a grain"):
        random_loose_packing(MONO, (5 * D, 0.9 * D, 5 * D), n_particles=1, seed=0)


def test_stalled_insertion_says_so():
    D = MONO.D43
    radius = np.full(120, D / 2)  # phi = 0.5 in a 5 D cube: impossible by insertion
    with pytest.raises(InsertionError, match="stalled"):
        insert_spheres(radius, np.zeros(3), np.full(3, 5 * D), (True, True, True),
                       np.random.default_rng(0), max_candidates_per_grain=50)
