"""Per-pair periodic images fixed at the neighbour build (granmix.engine.images)."""

from __future__ import annotations

import numpy as np
import pytest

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
    rebuilds; no grain is ever more than half the skin outside the box in y and z (the rebuild
    bound; in x the mean shear flow may carry it further: engine/skin.py). Whether a grain of this
    gas happens to leave the box between two builds depends on the trajectory (on the processor's
    rounding); the case is constructed in the next test."""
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
    assert worst_outside <= 0.5 * sim.skin
    p = sim.frame().particles
    assert np.all(p.position >= sim.boundary.lo) and np.all(p.position < sim.boundary.hi)


def test_a_grain_outside_the_box_between_builds_keeps_its_image_pairs(kit):
    """Constructed case: grain 0 sits just under the top of a Lees-Edwards box moving up, grain 1
    rides above the bottom at the same velocity, 1.02 d away through the sheared y image. Within
    a few steps grain 0 crosses y = hi, too little motion for a rebuild: its position is left
    outside the box, the listed pair keeps the separation of the minimum image of the current
    positions (offset included), and the frame wraps the copy into the box."""
    d = 0.005
    mix = kit.mono(d=d, e=0.6, mu=0.5)
    law = kit.law_for(mix, 1e4)
    side = 8 * d
    pos = np.array([[0.5 * side, side - 0.01 * d, 0.5 * side],
                    [0.5 * side + 0.3 * d, 1.01 * d, 0.5 * side]])
    speed = 0.02 * d / (200 * 1e-6)  # 0.02 d in 200 steps of ~1 us: far below the skin
    vel = np.array([[0.0, speed, 0.0], [0.0, speed, 0.0]])
    state = kit.State.from_arrays(pos, d / 2, density=1050.0, velocity=vel)
    box = kit.Boundary([0, 0, 0], [side] * 3, y="lees_edwards", shear_rate=1.0)
    sim = kit.Simulation(state, box, law, dt=1e-6, threads=1)
    builds = sim.timings["rebuilds"]
    sim.run(200)
    assert sim.timings["rebuilds"] == builds  # no build since the start: nothing was wrapped
    top, bottom = (int(np.flatnonzero(sim.id == k)[0]) for k in (0, 1))  # rows are cell-sorted
    assert sim.x[top, 1] > sim.boundary.hi[1]  # the grain is outside the box
    sep, i, j = _engine_separations(sim)
    listed = list(zip(i.tolist(), j.tolist(), strict=True))
    pair = (top, bottom) if (top, bottom) in listed else (bottom, top)
    assert pair in listed
    ref, _ = sim.boundary.minimum_image(sim.x[j] - sim.x[i])
    assert np.abs(sep - ref).max() < 1e-12 * side
    k = listed.index(pair)
    assert abs(sep[k, 1]) == pytest.approx(1.02 * d, rel=1e-9)  # through the y image
    frame_y = sim.frame().particles.position[:, 1]
    assert np.all((frame_y >= sim.boundary.lo[1]) & (frame_y < sim.boundary.hi[1]))
