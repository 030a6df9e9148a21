"""Per-pair periodic images fixed at the neighbour build (granmix.engine.images)."""

from __future__ import annotations

import numpy as np

from granmix.engine.images import (
    CENTRAL,
    IMAGE_MASK,
    N_IMAGES,
    TOUCHED,
    image_code,
    image_components,
    update_image_shifts,
)


def test_image_codes_round_trip():
    codes = set()
    for ix in range(-2, 3):
        for iy in range(-1, 2):
            for iz in range(-1, 2):
                c = int(image_code(ix, iy, iz))
                assert image_components(c) == (ix, iy, iz)
                assert image_components(c | int(TOUCHED)) == (ix, iy, iz)
                codes.add(c)
    assert codes == set(range(N_IMAGES))
    assert int(image_code(0, 0, 0)) == CENTRAL
    assert N_IMAGES - 1 <= int(IMAGE_MASK) < int(TOUCHED)


def _engine_separations(sim):
    """x_j - x_i of every listed pair as the pair kernel sees it."""
    update_image_shifts(sim.boundary.params, sim.shift)
    n = int(sim.offsets[-1])
    i = np.repeat(np.arange(len(sim.x)), np.diff(sim.offsets))
    j = sim.nbr[:n]
    code = sim.image[:n] & IMAGE_MASK
    return sim.x[j] - sim.x[i] + sim.shift[code, :3], i, j


def test_pair_images_follow_a_sheared_box_through_offset_wraps(kit):
    """Lees-Edwards shear fast enough that the image offset wraps (passes Lx/2) twice: at every
    sample, between and right after rebuilds, each listed pair's separation equals the minimum
    image of the current positions (round-off only), although positions are wrapped only at
    rebuilds; no grain is ever more than half the skin outside the box in y and z (in x the mean
    shear flow may carry it further: engine.skin), and frames are wrapped into it."""
    mix = kit.mono(e=0.6, mu=0.5)
    law = kit.law_for(mix, 1e4)
    state, box = kit.lattice_gas(6, 0.5, seed=3, speed=0.05, y="lees_edwards")
    lx, ly = box.lengths[0], box.lengths[1]
    box.shear_rate = 40.0  # U = gammadot Ly ~ 1.2 m/s: offset wraps every ~25 ms
    sim = kit.Simulation(state, box, law, threads=1)
    worst_error, worst_outside, wraps, last = 0.0, 0.0, 0, sim.boundary.xy_offset
    rebuilds_seen = set()
    while sim.boundary.strain_offset < 2.2 * lx:
        sim.run(97)
        sep, i, j = _engine_separations(sim)
        ref, _ = sim.boundary.minimum_image(sim.x[j] - sim.x[i])
        worst_error = max(worst_error, float(np.abs(sep - ref).max()))
        lo, hi = sim.boundary.lo, sim.boundary.hi
        outside = np.maximum(lo - sim.x, sim.x - hi)[:, 1:].max()
        worst_outside = max(worst_outside, float(outside))
        wraps += sim.boundary.xy_offset < last
        last = sim.boundary.xy_offset
        rebuilds_seen.add(sim.timings["rebuilds"])
    assert wraps >= 2
    assert len(rebuilds_seen) > 10
    assert worst_error < 1e-12 * ly
    assert 0.0 < worst_outside <= 0.5 * sim.skin
    p = sim.frame().particles
    assert np.all(p.position >= sim.boundary.lo) and np.all(p.position < sim.boundary.hi)
