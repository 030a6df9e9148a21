"""Oblique and spin impacts on a flat wall (Chung & Ooi 2011 tests 4 and 6) and MFIX DEM04.

All three are checked against rigid-body impulse theory (Coulomb sliding through the contact),
which any contact law with a Coulomb cap must reproduce in the gross-sliding regime.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

R4, RHO4, MU4, E4, V4 = 2.5e-3, 4000.0, 0.092, 0.98, 3.9  # C&O test 4 (alumina sphere)


def _wall_impact(kit, velocity, omega, *, mu, e, radius, rho, k_n, n_steps=400, clamp=False):
    mix = kit.mono(d=2 * radius, rho=rho, mu=mu, e=e)
    law = kit.law_for(mix, k_n, clamp_normal=clamp)
    wall = kit.PlanarWall(0.0, "bottom", friction=mu, restitution=e)
    st = kit.State.from_mixture([[0.0, radius, 0.0]], [0], mix, velocity=[velocity],
                                omega=[omega])
    box = kit.Boundary([-0.05, -0.01, -0.05], [0.05, 0.05, 0.05], walls=[wall])
    sim = kit.Simulation(st, box, law)
    sim.run(n_steps)  # 400 steps = 8 t_c (grain-grain t_c, the dt rule): the contact is over
    assert sim.wall_force("bottom_wall")[1] == 0.0
    p = sim.frame().particles
    return p.velocity[0], p.omega[0]


@pytest.mark.parametrize("theta_deg", [40.0, 50.0, 60.0, 70.0, 80.0])
def test_chung_ooi_test4_gross_sliding(kit, theta_deg):
    th = math.radians(theta_deg)
    vt, vn = V4 * math.sin(th), V4 * math.cos(th)
    assert math.tan(th) > 3.5 * MU4 * (1 + E4)  # gross sliding regime (theta > 32.5 deg)
    v1, w1 = _wall_impact(kit, [vt, -vn, 0.0], [0, 0, 0], mu=MU4, e=E4, radius=R4, rho=RHO4,
                          k_n=1e6)
    e_t = v1[0] / vt
    assert e_t == pytest.approx(1 - MU4 * (1 + E4) / math.tan(th), rel=0.02)
    # Rolling to +x on a floor below means w_z < 0; magnitude (5/2) mu (1+e) v_n / R.
    assert -w1[2] == pytest.approx(2.5 * MU4 * (1 + E4) * vn / R4, rel=0.02)


def test_chung_ooi_test4_below_sliding_is_bounded_by_theory(kit):
    """Below 32.5 deg the contact sticks for part of the impact: the tangential spring stores
    energy and gives it back, so e_t departs from the sliding line (it can reverse at small
    angles, as C&O report for every spring model). Two bounds hold for any Coulomb law: the
    tangential impulse is at most mu times the normal one (e_t >= the sliding formula) and
    kinetic energy (translation + rotation) does not grow."""
    mass = RHO4 * 4 / 3 * math.pi * R4**3
    inertia = 0.4 * mass * R4**2
    for theta_deg in (5.0, 15.0, 25.0):
        th = math.radians(theta_deg)
        vt, vn = V4 * math.sin(th), V4 * math.cos(th)
        v1, w1 = _wall_impact(kit, [vt, -vn, 0.0], [0, 0, 0], mu=MU4, e=E4, radius=R4,
                              rho=RHO4, k_n=1e6)
        e_t = v1[0] / vt
        # 1e-3: the sliding bound uses the input e, the run returns e + O(dt/t_c).
        assert e_t > 1 - MU4 * (1 + E4) / math.tan(th) - 1e-3
        energy = 0.5 * mass * np.dot(v1, v1) + 0.5 * inertia * np.dot(w1, w1)
        assert energy <= 0.5 * mass * V4**2


@pytest.mark.parametrize("chi", [0.2, 0.5, 0.8])
def test_chung_ooi_test6_spin_impact(kit, chi):
    """Normal velocity v_n and spin only: with chi = 7 mu J_n / (2 m |v_c0|) < 1 the contact
    slides throughout and beta = -v_c1/v_c0 = chi - 1 (J_n = m (1 + e) v_n).

    Run with ``clamp_normal``: unclamped (MFIX), the tensile end of a strongly damped contact
    (e = 0.5) adds to mu |F_n| without adding to J_n, so the friction impulse exceeds
    mu J_n (by 7 % at chi = 0.5: beta = -0.465). J_n is taken from the measured rebound.
    """
    mu, e, radius, rho, vn = 0.4, 0.5, R4, RHO4, 0.2
    # Contact point (bottom of the sphere) velocity v_c = v_x + w_z R.
    wz = 7 * mu * (1 + e) * vn / (2 * chi * radius)
    v1, w1 = _wall_impact(kit, [0.0, -vn, 0.0], [0, 0, wz], mu=mu, e=e, radius=radius,
                          rho=rho, k_n=1e6, clamp=True)
    vc0 = wz * radius
    vc1 = v1[0] + w1[2] * radius
    chi_run = 7 * mu * (vn + v1[1]) / (2 * vc0)
    assert chi_run == pytest.approx(chi, rel=0.1)  # the clamp changes e by a few per cent
    assert -vc1 / vc0 == pytest.approx(chi_run - 1, rel=0.01)


@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0])
def test_mfix_dem04_slip_then_roll(kit, mu):
    """MFIX DEM04: a sphere launched along a floor slides until t_s = 2 u0/(7 mu g), then
    rolls with v = w R = 5/7 u0."""
    d, rho, u0, g = 1e-3, 1e4, 0.1, 9.81
    radius = d / 2
    k_n = 1e3  # static overlap m g / k_n = 5e-8 m = 5e-5 d
    mix = kit.mono(d=d, rho=rho, mu=mu, e=0.6)
    law = kit.law_for(mix, k_n)
    mass = rho * math.pi * d**3 / 6
    wall = kit.PlanarWall(0.0, "bottom", friction=mu, restitution=0.6)
    st = kit.State.from_mixture([[0.0, radius - mass * g / k_n, 0.0]], [0], mix,
                                velocity=[[u0, 0, 0]])
    box = kit.Boundary([-0.05, -0.01, -0.05], [0.05, 0.05, 0.05], walls=[wall])
    sim = kit.Simulation(st, box, law, gravity=(0.0, -g, 0.0))
    t_s = 2 * u0 / (7 * mu * g)
    slip = []

    def cb(s):
        p = s.frame().particles
        slip.append((s.time, p.velocity[0, 0] + p.omega[0, 2] * radius))

    every = max(1, int(0.002 * t_s / sim.dt))  # sample slip velocity at 0.2 % of t_s
    sim.run(int(2.0 * t_s / sim.dt), callback=cb, every=every)
    t, vc = np.array(slip).T
    # Slip decays linearly (Coulomb friction); its zero crossing, from a fit to the sliding
    # part, is t_s. A threshold test instead (vc < 1 % u0) would read 0.99 t_s by design.
    sliding = vc > 0.05 * u0
    fit = np.polyfit(t[sliding], vc[sliding], 1)
    assert -fit[1] / fit[0] == pytest.approx(t_s, rel=0.01)
    assert abs(vc[-1]) < 1e-3 * u0  # then it rolls (the stick-spring ringing has decayed)
    p = sim.frame().particles
    assert p.velocity[0, 0] / u0 == pytest.approx(5 / 7, rel=0.01)
    assert -p.omega[0, 2] * radius / u0 == pytest.approx(5 / 7, rel=0.01)


@pytest.mark.parametrize("law_kwargs", [
    dict(history="projected"),
    dict(normal="hertz", tangential="mindlin", youngs_modulus=3.8e11, poisson_ratio=0.23),
])
def test_gross_sliding_holds_for_other_sub_models(kit, law_kwargs):
    """The sliding formulas do not depend on the springs: LAMMPS-style projected history and
    Hertz-Mindlin (C&O test 4's alumina) give them too; e from the measured normal rebound
    (Hertz with coeff_restitution damping does not return the input e exactly)."""
    th = math.radians(60.0)
    vt, vn = V4 * math.sin(th), V4 * math.cos(th)
    mix = kit.mono(d=2 * R4, rho=RHO4, mu=MU4, e=E4)
    law = kit.law_for(mix, 1e6, **law_kwargs)
    wall = kit.PlanarWall(0.0, "bottom", friction=MU4, restitution=E4)
    st = kit.State.from_mixture([[0.0, R4, 0.0]], [0], mix, velocity=[[vt, -vn, 0.0]])
    box = kit.Boundary([-0.05, -0.01, -0.05], [0.05, 0.05, 0.05], walls=[wall])
    dt = 1e-8 if law_kwargs.get("normal") == "hertz" else None  # Hertz t_c ~ 1.2e-6 s here
    sim = kit.Simulation(st, box, law, dt=dt)
    sim.run(400 if dt is None else 1000)
    assert sim.wall_force("bottom_wall")[1] == 0.0
    p = sim.frame().particles
    e_run = p.velocity[0, 1] / vn
    assert 0.9 < e_run < 1.0
    assert p.velocity[0, 0] / vt == pytest.approx(1 - MU4 * (1 + e_run) / math.tan(th), rel=0.02)
    assert -p.omega[0, 2] == pytest.approx(2.5 * MU4 * (1 + e_run) * vn / R4, rel=0.02)


def test_mfix_rolling_resistance_decelerates_rolling_sphere(kit):
    """MEW_R torque -mew_r F_n w/|w| on a sphere rolling without slip: dv/dt = -5 mew_r g/(7R)."""
    d, rho, g, mew_r, k_n, v0 = 1e-3, 1e4, 9.81, 1e-5, 1e3, 0.05
    radius = d / 2
    mix = kit.mono(d=d, rho=rho, mu=0.5, e=0.6)
    law = kit.law_for(mix, k_n, rolling="mfix", mew_r=mew_r)
    mass = rho * math.pi * d**3 / 6
    wall = kit.PlanarWall(0.0, "bottom", friction=0.5, restitution=0.6)
    st = kit.State.from_mixture([[0.0, radius - mass * g / k_n, 0.0]], [0], mix,
                                velocity=[[v0, 0, 0]], omega=[[0, 0, -v0 / radius]])
    box = kit.Boundary([-0.05, -0.01, -0.05], [0.05, 0.05, 0.05], walls=[wall])
    sim = kit.Simulation(st, box, law, gravity=(0.0, -g, 0.0))
    t, v = [], []
    sim.run(int(0.02 / sim.dt), every=int(0.001 / sim.dt),
            callback=lambda s: (t.append(s.time), v.append(s.frame().particles.velocity[0, 0])))
    slope = np.polyfit(t, v, 1)[0]
    assert slope == pytest.approx(-5 * mew_r * g / (7 * radius), rel=0.02)
