"""Lees-Edwards boundary: the imposed profile develops, and contacts keep their springs."""

from __future__ import annotations

import numpy as np
import pytest


def test_dilute_sheared_gas_develops_linear_profile(kit):
    """A hot gas with no mean flow in a Lees-Edwards box: momentum enters only through the
    sheared images and collisions, and the x-velocity profile becomes linear with slope
    gammadot.

    phi = 0.1 (mean free path ~ 1.2 d, box ~ 9 d), thermal speed 1 m/s above the velocity jump
    U = 0.5 m/s, so momentum diffuses across the box in a few strain units; e = 1, mu = 0 keep
    the gas hot. Each run samples its 125 grains over the second half of 8 strain units. In so
    small a box the hydrodynamic modes fluctuate slowly: the slope of one run scatters by about
    20 % from seed to seed (measured, seeds 1-8: std 0.16-0.23 gammadot), so six independent
    runs are pooled (standard error ~8 %) and the slope must be within 25 % (3 sigma).
    """
    ys, vxs = [], []
    for seed in range(1, 7):
        mix = kit.mono(e=1.0, mu=0.0)
        law = kit.law_for(mix, 1e4, tangential="none")
        state, box = kit.lattice_gas(5, 0.1, seed=seed, speed=1.0, y="lees_edwards")
        ly = box.lengths[1]
        gammadot = 0.5 / ly
        box.shear_rate = gammadot
        # Soft grains in a hot gas: tail collisions overlap by ~6 % of d, harmless here.
        sim = kit.Simulation(state, box, law, threads=1, max_overlap_fraction=0.2)
        t_run = 8.0 / gammadot

        def sample(s, box=box, ly=ly, t_run=t_run):
            if s.time > 0.5 * t_run:
                p = s.frame().particles
                ys.append(p.position[:, 1] - box.lo[1] - 0.5 * ly)
                vxs.append(p.velocity[:, 0])

        sim.run(int(t_run / sim.dt), callback=sample, every=int(0.1 / gammadot / sim.dt))
    y = np.concatenate(ys)
    vx = np.concatenate(vxs)
    slope, intercept = np.polyfit(y, vx, 1)
    assert slope == pytest.approx(gammadot, rel=0.25)
    assert abs(intercept) < 0.1 * gammadot * ly
    # Linear, not just sheared: binned means follow the line within their noise.
    bins = np.linspace(-0.5 * ly, 0.5 * ly, 5)
    idx = np.digitize(y, bins) - 1
    for b in range(4):
        sel = idx == b
        mid = 0.5 * (bins[b] + bins[b + 1])
        assert vx[sel].mean() == pytest.approx(slope * mid + intercept, abs=0.15 * gammadot * ly)


def _pair_run(kit, lees_edwards, n_steps=4000):
    """A frozen grain i carrying a free grain j pressed onto it by gravity, sliding in x and
    drifting together in +y.

    In the Lees-Edwards run the pair straddles the top/bottom boundary and crosses it (i wraps
    from the top to the bottom face, x and vx shifted); the reference runs the same relative
    motion in the middle of a bounded box. The skin is tiny so the list is rebuilt many times
    during the contact.
    """
    d, g, k_n = 0.005, 100.0, 1e5
    gammadot, offset, length = 40.0, 0.013, 0.04
    mix = kit.mono(d=d, e=0.6, mu=0.5)
    law = kit.law_for(mix, k_n)
    mass = 1050 * np.pi * d**3 / 6
    n = np.array([0.2, 0.98, 0.05])
    n /= np.linalg.norm(n)
    rel = (d - mass * g * n[1] / k_n) * n  # near the static overlap: the contact persists
    vi = np.array([-0.1, 0.05, 0.0])  # i slides under j
    vj = np.array([0.0, 0.05, 0.0])
    if lees_edwards:
        box = kit.Boundary([0, 0, 0], [length] * 3, y="lees_edwards", shear_rate=gammadot,
                           xy_offset=offset)
        xi = np.array([0.02, length - 1e-4, 0.02])
        # j's image above the top face is j at the bottom shifted by (+offset, +Ly), vx + U.
        xj = xi + rel - np.array([offset, length, 0.0])
        vj = vj - np.array([gammadot * length, 0.0, 0.0])
    else:
        box = kit.Boundary([0, 0, 0], [length] * 3, y="bounded")
        xi = np.array([0.02, 0.5 * length, 0.02])
        xj = xi + rel
    st = kit.State.from_mixture([xi, xj], [0, 0], mix, velocity=[vi, vj],
                                frozen=[True, False])
    sim = kit.Simulation(st, box, law, skin=2e-6, threads=1, gravity=(0.0, -g, 0.0))
    sim.run(1000)  # the initial contact settles (one small bounce) before sampling
    forces = []

    def on_free_grain(s):
        c = s.frame().contacts
        # Contact force on the free grain (id 1), whatever the pair's orientation.
        forces.append([f if i == 1 else -f for i, f in zip(c.i, c.force, strict=True)])

    sim.run(n_steps, callback=on_free_grain, every=100)
    return sim, forces


def test_contact_across_lees_edwards_boundary_keeps_history(kit):
    ref, f_ref = _pair_run(kit, False)
    le, f_le = _pair_run(kit, True)
    assert le.timings["rebuilds"] > 20
    assert all(len(f) == 1 for f in f_ref + f_le)  # in contact throughout
    assert le.frame().particles.position[0, 1] < 0.01  # i wrapped to the bottom face
    f_ref = np.concatenate(f_ref)
    f_le = np.concatenate(f_le)
    assert le.step_count * le.dt > 1e-4 / 0.05  # long enough for i to cross
    assert np.abs(f_ref[:, 0]).min() > 0.1 * np.abs(f_ref[:, 1]).max()  # friction is loaded
    # Same forces to round-off (the image arithmetic differs by ~1e-16 m in position).
    np.testing.assert_allclose(f_le, f_ref, rtol=1e-6, atol=1e-9 * np.abs(f_ref).max())


def polydisperse_gas(kit, seed, d, shear_rate, spread=0.15, expand=1.3):
    """216 grains with diameters uniform in d (1 +- spread), from the jittered lattice of
    ``lattice_gas`` at phi = 0.5 expanded by ``expand`` (no initial overlap; phi = 0.23).

    Monodisperse, the same small periodic box crystallises under shear for some seeds (measured,
    seeds 2-5 at I = 0.05: phi 0.59, 0.65, 0.68, 0.67 after 3 strain units); 15 % polydispersity
    keeps it amorphous."""
    lattice, box = kit.lattice_gas(6, 0.5, seed=seed, d=d, speed=0.05, y="lees_edwards",
                                   shear_rate=shear_rate)
    rng = np.random.default_rng(seed)
    radius = 0.5 * d * rng.uniform(1.0 - spread, 1.0 + spread, len(lattice))
    state = kit.State.from_arrays(lattice.position * expand, radius, density=1050.0,
                                  velocity=lattice.velocity)
    return state, kit.Boundary(box.lo, box.lo + expand * box.lengths, y="lees_edwards",
                               shear_rate=shear_rate)


def test_constant_pressure_box_holds_sigma_yy(kit):
    """Lees-Edwards shear at I = 0.05 with the box-height servo: a polydisperse gas compacts,
    then sigma_yy measured independently from frames (kinetic + contact virial) averages to P.
    216 grains fluctuate: window means scatter by ~2 % (measured over 0.3-strain windows),
    hence 5 %."""
    from granmix.engine import BoxServo

    pressure, d = 2000.0, 0.005
    gammadot = 0.05 * np.sqrt(pressure / 1050.0) / d
    mix = kit.mono(d=d, mu=0.5, e=0.6)
    law = kit.law_for(mix, 1e4 * pressure * d)
    state, box = polydisperse_gas(kit, seed=2, d=d, shear_rate=gammadot)
    sim = kit.Simulation(state, box, law, threads=1, box_servo=BoxServo(pressure))
    steps_per_strain = int(1.0 / (gammadot * sim.dt))
    sim.run(int(1.5 * steps_per_strain))
    measured, internal = [], []

    def sample(s):
        fr = s.frame()
        p, c = fr.particles, fr.contacts
        volume = fr.box.volume
        kinetic = np.sum(p.mass * p.velocity[:, 1] ** 2)
        virial = np.sum(c.force[:, 1] * c.branch[:, 1])
        measured.append((kinetic - virial) / volume)
        internal.append(s.sigma_yy)

    sim.run(int(1.5 * steps_per_strain), callback=sample, every=200)
    assert np.mean(measured) == pytest.approx(pressure, rel=0.05)
    assert np.mean(internal) == pytest.approx(pressure, rel=0.05)
    phi = np.sum(4 / 3 * np.pi * state.radius**3) / np.prod(sim.boundary.lengths)
    assert 0.55 < phi < 0.64  # a dense flow, not a gas nor an overcompressed solid
