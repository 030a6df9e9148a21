"""Conservation laws, determinism, restart and the neighbour list against brute force."""

from __future__ import annotations

import numpy as np
import pytest

from granmix.engine import threading_layer


def _energy(sim, k_n):
    fr = sim.frame()
    p = fr.particles
    kinetic = 0.5 * np.sum(p.mass * np.sum(p.velocity**2, axis=1))
    kinetic += 0.5 * np.sum(0.4 * p.mass * p.radius**2 * np.sum(p.omega**2, axis=1))
    c = fr.contacts
    gap = np.linalg.norm(c.branch, axis=1)
    overlap = p.radius[c.i] + p.radius[c.j] - gap
    return kinetic + 0.5 * k_n * np.sum(overlap**2)


def _elastic_gas(kit, dt_factor, n_side=4, phi=0.45, seed=3):
    mix = kit.mono(e=1.0, mu=0.0)
    law = kit.law_for(mix, 1e5, tangential="none")
    state, box = kit.lattice_gas(n_side, phi, seed=seed, speed=1.0)
    probe = kit.Simulation(state, box, law, integrator="verlet", threads=1)
    return kit.Simulation(state, box, law, dt=probe.t_c / dt_factor, integrator="verlet",
                          threads=1), law


@pytest.mark.parametrize(("dt_factor", "tolerance"), [(50, 1e-3), (200, 1e-4)])
def test_energy_conserved_elastic_frictionless_gas(kit, dt_factor, tolerance):
    """64 spheres at phi = 0.45, e = 1, mu = 0, velocity Verlet, 1e5 steps (~1500 neighbour
    rebuilds, thousands of collisions).

    Velocity Verlet conserves a shadow energy for smooth forces; the Hooke force has a kink at
    contact onset, so each collision adds an O((omega dt)^2) error of random sign and the total
    random-walks. Measured: 1.2e-4 to 6.4e-4 at dt = t_c/50 (seeds and N = 64 / 216), 4.5e-5
    at t_c/200, hence the tolerances: the 1e-4 of the issue needs dt <= t_c/200.
    """
    sim, law = _elastic_gas(kit, dt_factor)
    e0 = _energy(sim, law.k_n)
    energies = []
    sim.run(100_000, callback=lambda s: energies.append(_energy(s, law.k_n)), every=5000)
    drift = np.abs(np.array(energies) / e0 - 1).max()
    assert drift < tolerance
    assert sim.timings["rebuilds"] > 10  # the gas moved: contacts formed and broke many times


def test_momentum_conserved_to_round_off(kit):
    mix = kit.mono(e=0.6, mu=0.5)
    law = kit.law_for(mix, 1e5)
    state, box = kit.lattice_gas(5, 0.5, seed=4, speed=1.0)
    sim = kit.Simulation(state, box, law, threads=1)
    p0 = (state.mass[:, None] * state.velocity).sum(axis=0)
    scale = np.sum(state.mass * np.linalg.norm(state.velocity, axis=1))
    sim.run(10_000)
    p = sim.frame().particles
    p1 = (p.mass[:, None] * p.velocity).sum(axis=0)
    # 1e4 steps of sums of ~1e2 terms: round-off ~ 1e4 * 1e2 * 1e-16 relative.
    assert np.abs(p1 - p0).max() < 1e-11 * scale
    assert sim.mean_contact_number() >= 0.0


def test_same_seed_same_threads_bit_identical(kit):
    mix = kit.mono()
    law = kit.law_for(mix, 1e5)
    runs = []
    for _ in range(2):
        state, box = kit.lattice_gas(5, 0.55, seed=7, speed=1.0)
        sim = kit.Simulation(state, box, law, threads=2)
        sim.run(1500)
        runs.append(sim.frame())
    a, b = runs
    assert np.array_equal(a.particles.position, b.particles.position)
    assert np.array_equal(a.particles.omega, b.particles.omega)
    assert np.array_equal(a.contacts.force, b.contacts.force)


def test_restart_continues_bit_identically(kit):
    mix = kit.mono()
    law = kit.law_for(mix, 1e5)
    state, box = kit.lattice_gas(5, 0.55, seed=8, speed=1.0, y="lees_edwards",
                                 shear_rate=50.0)
    ref = kit.Simulation(state, box, law, threads=2)
    ref.run(1500)
    state, box = kit.lattice_gas(5, 0.55, seed=8, speed=1.0, y="lees_edwards",
                                 shear_rate=50.0)
    first = kit.Simulation(state, box, law, threads=2)
    first.run(600)
    saved = first.export_state()
    assert np.count_nonzero(saved["xi"]) > 0  # springs travel with the restart
    box2 = kit.Boundary(box.lo, box.hi, y="lees_edwards", shear_rate=50.0)
    second = kit.Simulation.from_state(saved, box2, law, threads=2)
    second.run(900)
    a, b = ref.frame(), second.frame()
    assert second.time == pytest.approx(ref.time, rel=1e-12)
    assert np.array_equal(a.particles.position, b.particles.position)
    assert np.array_equal(a.particles.velocity, b.particles.velocity)
    assert a.box.xy_offset == b.box.xy_offset


@pytest.mark.parametrize("y, length, n", [("lees_edwards", 0.06, 300),
                                           ("lees_edwards", 0.0135, 40),
                                           ("periodic", 0.02, 80),
                                           ("bounded", 0.06, 300)])
def test_half_list_matches_brute_force_polydisperse_le(kit, y, length, n):
    """Size ratio 3, Lees-Edwards with an offset (also a box only two cells wide, where the
    stencil visits a cell twice, and plain periodic / bounded y): every pair within
    R_i + R_j + skin (images resolved) is in the half list exactly once, and nothing else is."""
    rng = np.random.default_rng(11)
    radius = rng.choice([0.001, 0.003], n)
    pos = rng.uniform(0, length, (n, 3))
    state = kit.State.from_arrays(pos, radius, density=1000.0)
    sheared = y == "lees_edwards"
    box = kit.Boundary([0, 0, 0], [length] * 3, y=y, shear_rate=1.0 if sheared else 0.0,
                       xy_offset=0.37 * length if sheared else 0.0)
    mix = kit.mono()
    sim = kit.Simulation(state, box, kit.law_for(mix, 1e5), dt=1e-7, skin=0.0005,
                         max_overlap_fraction=0.99)
    found = set()
    for i in range(n):
        for k in range(sim.offsets[i], sim.offsets[i + 1]):
            pair = (int(sim.id[i]), int(sim.id[sim.nbr[k]]))
            key = tuple(sorted(pair))
            assert key not in found
            found.add(key)
    p = sim.frame().particles
    d = p.position[None, :, :] - p.position[:, None, :]
    d, _ = box.minimum_image(d.reshape(-1, 3))
    dist = np.linalg.norm(d, axis=1).reshape(n, n)
    cut = p.radius[:, None] + p.radius[None, :] + sim.skin
    ii, jj = np.nonzero(np.triu(dist < cut, k=1))
    expected = {tuple(sorted((int(p.id[a]), int(p.id[b])))) for a, b in zip(ii, jj, strict=True)}
    assert found == expected
    assert len(expected) > n // 6


def test_openmp_threading_layer_selected():
    assert threading_layer() == "omp"


def test_neighbour_list_overflow_regrows(kit):
    """A skin of one diameter puts ~18 pairs per particle in the list, over the initial
    capacity of 8 per particle: the build detects the overflow, grows and redoes it."""
    mix = kit.mono()
    state, box = kit.lattice_gas(6, 0.55, seed=9)
    d = 0.005
    sim = kit.Simulation(state, box, kit.law_for(mix, 1e5), skin=d, threads=1)
    p = sim.frame().particles
    delta, _ = box.minimum_image((p.position[None] - p.position[:, None]).reshape(-1, 3))
    dist = np.linalg.norm(delta, axis=1).reshape(len(p), len(p))
    expected = np.count_nonzero(np.triu(dist < 2 * d, k=1))
    assert expected > 8 * len(p)
    assert sim.n_pairs == expected
    sim.run(200)  # and runs


def test_chunk_count_changes_round_off_only_and_threads_change_nothing(kit):
    """Force chunks split the pair list with private buffers; the rows a chunk's pairs spill
    into other chunks are handed over by the integrator. A sheared dense Lees-Edwards gas of
    216 grains, 400 steps: 1, 2, 3 and 5 chunks agree to
    round-off (a lost or doubled spill would shift forces by O(1)), and 3 chunks on 1 or 2
    threads are bit-identical."""
    mix = kit.mono()
    law = kit.law_for(mix, 1e5)
    frames = {}
    for chunks, threads in ((1, 1), (2, 2), (3, 1), (3, 2), (5, 2)):
        state, box = kit.lattice_gas(6, 0.55, seed=9, speed=0.5, y="lees_edwards",
                                     shear_rate=30.0)
        sim = kit.Simulation(state, box, law, threads=threads, chunks=chunks)
        sim.run(400)
        assert sim.mean_contact_number() > 1.0  # contacts carry the test, not free flight
        frames[chunks, threads] = sim.frame()
    ref = frames[1, 1].particles
    scale = np.abs(ref.velocity).max()
    for key, fr in frames.items():
        # 400 steps of a chaotic gas amplify 1e-16 differences to ~1e-13 relative at most
        np.testing.assert_allclose(fr.particles.velocity, ref.velocity, rtol=0,
                                   atol=1e-9 * scale, err_msg=str(key))
    a, b = frames[3, 1].particles, frames[3, 2].particles
    assert np.array_equal(a.position, b.position) and np.array_equal(a.omega, b.omega)
