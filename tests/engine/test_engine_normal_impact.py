"""Normal impacts (Chung & Ooi 2011 tests 1-3 style): restitution and contact duration.

Linear spring-dashpot: e is exact in continuous time (no clamp, MFIX); symplectic Euler returns
e + O(dt/t_c) (measured 0.608 for e = 0.6 at the default dt = t_c/50, first order: 4x smaller at
t_c/200), so the 1e-3 check runs at dt = t_c/1000, where the O(dt) term is ~4e-4.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from granmix.engine import contact_duration, hertz_contact_duration
from granmix.materials import damping_ratio

RESTITUTIONS = (0.2, 0.4, 0.6, 0.8, 1.0)
FINE = 1000  # dt = t_c / FINE


def _two_spheres(kit, e, fac, v=1.0, d=0.005):
    mix = kit.mono(d=d, e=e, mu=0.5)
    law = kit.law_for(mix, 1e5)
    # Touching exactly at t = 0 so that the contact starts on a step boundary.
    st = kit.State.from_mixture([[0.02, 0.02, 0.02], [0.02 + d, 0.02, 0.02]], [0, 0], mix,
                                velocity=[[v, 0, 0], [-v, 0, 0]])
    box = kit.Boundary([0, 0, 0], [0.05] * 3, y="periodic")
    probe = kit.Simulation(st, box, law)
    return kit.Simulation(st, box, law, dt=probe.t_c / fac), st


def _measure(sim, n_steps):
    touching = []
    sim.run(n_steps, callback=lambda s: touching.append(s.mean_contact_number() > 0), every=1)
    return sum(touching) * sim.dt


@pytest.mark.parametrize("e", RESTITUTIONS)
def test_two_sphere_restitution_and_duration(kit, e):
    sim, st = _two_spheres(kit, e, FINE)
    duration = _measure(sim, 3 * FINE)
    fr = sim.frame()
    e_measured = kit.relative_normal_speed(fr) / 2.0
    m_eff = st.mass[0] / 2
    t_c = contact_duration(1e5, m_eff, damping_ratio(e))
    assert abs(e_measured - e) < 1e-3
    assert abs(duration / t_c - 1) < 0.01


def test_restitution_error_is_first_order_in_dt(kit):
    # The O(dt) error of the scheme: four times smaller at a four times smaller step.
    errs = []
    for fac in (50, 200):
        sim, _ = _two_spheres(kit, 0.6, fac)
        sim.run(3 * fac)
        errs.append(kit.relative_normal_speed(sim.frame()) / 2.0 - 0.6)
    assert 0 < errs[0] < 0.01
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.05)


@pytest.mark.parametrize("e", RESTITUTIONS)
def test_sphere_wall_restitution_and_duration(kit, e):
    d = 0.005
    mix = kit.mono(d=d, e=e)
    law = kit.law_for(mix, 1e5)
    wall = kit.PlanarWall(0.0, "bottom", friction=0.3, restitution=e)
    st = kit.State.from_mixture([[0.01, d / 2, 0.01]], [0], mix, velocity=[[0, -1.0, 0]])
    box = kit.Boundary([0, -0.01, 0], [0.03, 0.03, 0.03], walls=[wall])
    probe = kit.Simulation(st, box, law)
    sim = kit.Simulation(st, box, law, dt=probe.t_c / FINE)
    touching = []

    def cb(s):
        touching.append(s.wall_force("bottom_wall")[1] != 0.0)

    sim.run(3 * FINE, callback=cb, every=1)
    t_c = contact_duration(1e5, st.mass[0], damping_ratio(e))
    assert abs(sim.frame().particles.velocity[0, 1] - e) < 1e-3
    assert abs(sum(touching) * sim.dt / t_c - 1) < 0.01
    # The dt rule takes the minimum over pairs: grain-grain (m* = m/2) beats grain-wall (m* = m).
    assert probe.t_c == pytest.approx(t_c / math.sqrt(2), rel=1e-12)


def test_hertz_chung_ooi_test1(kit):
    """C&O test 1: glass spheres R = 10 mm approaching at 10 m/s each, elastic Hertz contact."""
    young, nu, rho, radius, v = 4.8e10, 0.20, 2800.0, 0.010, 10.0
    mix = kit.mono(d=2 * radius, rho=rho, e=1.0, mu=0.0)
    law = kit.law_for(mix, 1.0, normal="hertz", tangential="none", youngs_modulus=young,
                      poisson_ratio=nu)
    st = kit.State.from_mixture([[0.1, 0.1, 0.1], [0.1 + 2 * radius, 0.1, 0.1]], [0, 0], mix,
                                velocity=[[v, 0, 0], [-v, 0, 0]])
    m_eff, r_eff = st.mass[0] / 2, radius / 2
    e_star = young / (2 * (1 - nu**2))
    v_rel = 2 * v
    delta_max = (15 * m_eff * v_rel**2 / (16 * e_star * math.sqrt(r_eff))) ** 0.4
    f_max = 4 / 3 * e_star * math.sqrt(r_eff) * delta_max**1.5
    t_c = hertz_contact_duration(m_eff, r_eff, e_star, v_rel)
    box = kit.Boundary([0, 0, 0], [0.2] * 3, y="periodic")
    sim = kit.Simulation(st, box, law, dt=t_c / 2000, max_overlap_fraction=0.5)
    peak_f = peak_delta = 0.0
    steps = 0

    def cb(s):
        nonlocal peak_f, peak_delta, steps
        fr = s.frame()
        if len(fr.contacts):
            steps += 1
            peak_f = max(peak_f, float(np.linalg.norm(fr.contacts.force[0])))
            gap = np.linalg.norm(fr.particles.position[1] - fr.particles.position[0])
            peak_delta = max(peak_delta, 2 * radius - gap)

    sim.run(3000, callback=cb, every=1)
    assert peak_delta == pytest.approx(delta_max, rel=0.01)
    assert peak_f == pytest.approx(f_max, rel=0.01)
    assert steps * sim.dt == pytest.approx(t_c, rel=0.01)
    assert kit.relative_normal_speed(sim.frame()) == pytest.approx(v_rel, rel=1e-3)


@pytest.mark.parametrize("e", [0.5, 0.8])
def test_hertz_coeff_restitution_damping_returns_e(kit, e):
    """LAMMPS ``damping coeff_restitution`` for Hertz, eta_n = sqrt(5) beta sqrt(m* k_hz
    sqrt(delta)), returns the input e (C&O test 1 spheres at 20 m/s)."""
    mix = kit.mono(d=0.02, rho=2800.0, e=e, mu=0.0)
    law = kit.law_for(mix, 1.0, normal="hertz", tangential="none", youngs_modulus=4.8e10,
                      poisson_ratio=0.2)
    st = kit.State.from_mixture([[0.1, 0.1, 0.1], [0.12, 0.1, 0.1]], [0, 0], mix,
                                velocity=[[10.0, 0, 0], [-10.0, 0, 0]])
    box = kit.Boundary([0, 0, 0], [0.2] * 3, y="periodic")
    sim = kit.Simulation(st, box, law, dt=4e-8, max_overlap_fraction=0.5)  # t_c ~ 7.6e-5 s
    sim.run(3000)
    assert kit.relative_normal_speed(sim.frame()) / 20.0 == pytest.approx(e, abs=1e-3)
