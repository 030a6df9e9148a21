"""Validations at finer steps and longer runs (the long ones run with ``pytest -m slow``)."""

from __future__ import annotations

import math

import numpy as np
import pytest


def test_energy_conserved_larger_gas_long_run(kit):
    """216 spheres, phi = 0.45, e = 1, mu = 0, velocity Verlet at t_c/200 for 2e5 steps."""
    mix = kit.mono(e=1.0, mu=0.0)
    law = kit.law_for(mix, 1e5, tangential="none")
    state, box = kit.lattice_gas(6, 0.45, seed=5, speed=1.0)
    probe = kit.Simulation(state, box, law, integrator="verlet", threads=1)
    sim = kit.Simulation(state, box, law, dt=probe.t_c / 200, integrator="verlet", threads=1)

    def energy(s):
        fr = s.frame()
        p, c = fr.particles, fr.contacts
        overlap = p.radius[c.i] + p.radius[c.j] - np.linalg.norm(c.branch, axis=1)
        return (0.5 * np.sum(p.mass * np.sum(p.velocity**2, axis=1))
                + 0.5 * law.k_n * np.sum(overlap**2))

    e0 = energy(sim)
    values = []
    sim.run(200_000, callback=lambda s: values.append(energy(s)), every=10_000)
    assert np.abs(np.array(values) / e0 - 1).max() < 1e-4


@pytest.mark.parametrize("theta_deg", [35.0, 45.0, 55.0, 65.0, 75.0, 85.0])
def test_chung_ooi_test4_gross_sliding_fine_step(kit, theta_deg):
    """C&O test 4 at dt = t_c/500: the O(dt) restitution error is gone, e_t within 0.5 %."""
    radius, rho, mu, e, speed = 2.5e-3, 4000.0, 0.092, 0.98, 3.9
    th = math.radians(theta_deg)
    vt, vn = speed * math.sin(th), speed * math.cos(th)
    mix = kit.mono(d=2 * radius, rho=rho, mu=mu, e=e)
    law = kit.law_for(mix, 1e6)
    wall = kit.PlanarWall(0.0, "bottom", friction=mu, restitution=e)
    st = kit.State.from_mixture([[0.0, radius, 0.0]], [0], mix, velocity=[[vt, -vn, 0.0]])
    box = kit.Boundary([-0.05, -0.01, -0.05], [0.05, 0.05, 0.05], walls=[wall])
    probe = kit.Simulation(st, box, law)
    sim = kit.Simulation(st, box, law, dt=probe.t_c / 500)
    sim.run(4000)
    v = sim.frame().particles.velocity[0]
    assert v[0] / vt == pytest.approx(1 - mu * (1 + e) / math.tan(th), rel=0.005)
    assert v[1] / vn == pytest.approx(e, abs=2e-3)


@pytest.mark.slow
def test_lees_edwards_profile_long_run_tight(kit):
    """A dissipative (e = 0.8, mu = 0.5) dilute gas sheared for 30 strain units reaches a
    steady temperature (heating balances dissipation); its profile slope is then measured to
    a few per cent: within 5 %. (With e = 1 the gas heats without bound and the thermal
    noise swamps the slope.)"""
    mix = kit.mono(e=0.8, mu=0.5)
    law = kit.law_for(mix, 1e4)
    state, box = kit.lattice_gas(6, 0.1, seed=6, speed=0.2, y="lees_edwards")
    ly = box.lengths[1]
    gammadot = 0.5 / ly
    box.shear_rate = gammadot
    sim = kit.Simulation(state, box, law, threads=1, max_overlap_fraction=0.2)
    t_run = 30.0 / gammadot
    ys, vxs = [], []

    def sample(s):
        if s.time > 5.0 / gammadot:
            p = s.frame().particles
            ys.append(p.position[:, 1] - box.lo[1] - 0.5 * ly)
            vxs.append(p.velocity[:, 0])

    sim.run(int(t_run / sim.dt), callback=sample, every=int(0.1 / gammadot / sim.dt))
    slope = np.polyfit(np.concatenate(ys), np.concatenate(vxs), 1)[0]
    assert slope == pytest.approx(gammadot, rel=0.05)
