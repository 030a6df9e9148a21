"""The rebuild criterion against a reference shear flow (granmix.engine.skin)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from granmix.engine.skin import reference_flow


def _touching_pairs(sim):
    """Brute force: touching grain pairs of the current state (ids), images resolved."""
    p = sim.frame().particles
    n = len(p.id)
    i, j = np.triu_indices(n, 1)
    d, _ = sim.boundary.minimum_image(p.position[j] - p.position[i])
    touch = np.einsum("ij,ij->i", d, d) < (p.radius[i] + p.radius[j]) ** 2
    return {(int(p.id[a]), int(p.id[b])) for a, b in zip(i[touch], j[touch], strict=True)}


def _listed_contacts(sim):
    fr = sim.frame()
    ids = fr.particles.id
    return {tuple(sorted((int(ids[a]), int(ids[b])))) for a, b in zip(fr.contacts.i,
                                                                       fr.contacts.j,
                                                                       strict=True)}


def _sheared_gas(kit, reference=None, seed=4):
    mix = kit.mono()
    law = kit.law_for(mix, 1e5)
    state, box = kit.lattice_gas(6, 0.55, seed=seed, speed=0.3, y="lees_edwards",
                                 shear_rate=60.0)
    sim = kit.Simulation(state, box, law, threads=1)
    if reference is not None:
        sim._reference_flow = lambda: reference
        sim._rebuild()
    return sim


@pytest.mark.parametrize("reference", [None, (0.0, 0.0, 0.0), (3.0, -200.0, 0.0)])
def test_no_contact_is_missed_whatever_the_reference(kit, reference):
    """Dense Lees-Edwards shear, 216 grains, 3000 steps checked every 40: every touching pair
    (brute force over all pairs) is in the neighbour list, with the fitted reference (None),
    none (the classic test) and a deliberately wrong one (opposite shear and a drift): the
    criterion is a bound, so a bad reference only costs rebuilds."""
    sim = _sheared_gas(kit, reference)
    checked = 0
    for _ in range(75):
        sim.run(40)
        touching = _touching_pairs(sim)
        assert touching == _listed_contacts(sim)
        checked += len(touching)
    assert checked > 75 * 100  # a dense flow, not a gas
    assert sim.timings["rebuilds"] > 3


def test_fitted_reference_makes_builds_rarer():
    """In a steady dense shear the mean flow carries much of the displacement, the more the
    taller the box: on the 500-grain benchmark state (I = 0.01, box ~8 d tall, 30000 steps) the
    fitted line makes rebuilds rarer than the classic test (measured 14 against 23; ~3.5x rarer
    at N = 4000, 16 d tall: one build per ~3000 steps instead of ~880)."""
    from granmix.campaign.bench.problem import ShearLE, make_simulation
    from granmix.setup.lammps_data import read_lammps_data

    data = read_lammps_data(Path(__file__).parents[2] / "benchmarks/data/shear-le-500.data")
    builds = []
    for reference in (None, (0.0, 0.0, 0.0)):
        sim = make_simulation(data, ShearLE(), threads=1)
        if reference is not None:
            sim._reference_flow = lambda reference=reference: reference
            sim._rebuild()
        sim.timings["rebuilds"] = 0
        sim.run(30_000)
        builds.append(sim.timings["rebuilds"])
    fitted, classic = builds
    assert classic > 10
    assert 4 * fitted <= 3 * classic


def test_reference_line_is_the_least_squares_fit():
    rng = np.random.default_rng(2)
    y = rng.uniform(0.0, 0.1, 500)
    vx = 0.3 + 12.0 * (y - 0.05) + rng.normal(0.0, 0.01, 500)
    u0, rate, y0 = reference_flow(y, vx)
    slope, intercept = np.polyfit(y, vx, 1)
    assert rate == pytest.approx(slope, rel=1e-12)
    assert u0 + rate * (0.0 - y0) == pytest.approx(intercept, rel=1e-9)
    assert reference_flow(np.zeros(3), np.ones(3)) == (0.0, 0.0, 0.0)  # no spread in y
    assert reference_flow(np.zeros(1), np.ones(1)) == (0.0, 0.0, 0.0)
