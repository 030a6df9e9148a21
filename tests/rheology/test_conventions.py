"""Candidate conventions for |sigma^D|, P and Theta against analytic cases."""

from __future__ import annotations

import numpy as np
import pytest

from granmix.core.frame import Box, Contacts, Frame, Particles
from granmix.rheology import conventions as cv
from granmix.rheology.convention_study import convention_rows, frame_series
from granmix.rheology.formulas import friction_2d, friction_3d

D = 0.005


def _stress(p, a, tau, n1=0.0):
    """sxx = p + a + n1, syy = p + a - n1, szz = p - 2a (tr/3 = p), sxy = tau."""
    return np.array([[p + a + n1, tau, 0.0], [tau, p + a - n1, 0.0], [0.0, 0.0, p - 2 * a]])


def test_deviator_norms_of_a_known_tensor():
    p, a, tau, n1 = 2000.0, 150.0, 700.0, 80.0
    s = _stress(p, a, tau, n1)
    assert cv.pressure_trace3(s) == pytest.approx(p)
    assert cv.pressure_in_plane(s) == pytest.approx(p + a)
    assert cv.pressure_normal(s) == pytest.approx(p + a - n1)
    # Mohr radius of the x-y block: sqrt(n1^2 + tau^2), whatever the out-of-plane stress
    assert cv.deviator_2d(s) == pytest.approx(np.hypot(n1, tau))
    assert cv.deviator_2d_full_norm(s) == pytest.approx(np.sqrt(2) * np.hypot(n1, tau))
    # block minus tr/3: the in-plane normal stresses depart by a +- n1
    assert cv.deviator_2d_about_p3(s) == pytest.approx(np.sqrt(a**2 + n1**2 + tau**2))
    # 3D deviator: diag (a + n1, a - n1, -2a), off-diagonal tau twice
    j2 = 0.5 * ((a + n1) ** 2 + (a - n1) ** 2 + 4 * a**2 + 2 * tau**2)
    assert cv.deviator_3d(s) == pytest.approx(np.sqrt(j2))
    assert cv.von_mises(s) == pytest.approx(np.sqrt(3 * j2))
    assert cv.shear_component(s) == pytest.approx(tau)


def test_default_friction_is_the_measures_definition_and_pure_shear_agrees_everywhere():
    rng = np.random.default_rng(3)
    s = rng.normal(size=(20, 3, 3)) * 300 + np.eye(3) * 2000
    np.testing.assert_allclose(cv.friction(s), friction_2d(s), rtol=1e-14)
    np.testing.assert_allclose(cv.friction(s, "dev_3d"), friction_3d(s), rtol=1e-14)
    # isotropic pressure plus simple shear: every reading but the full norms gives tau / P
    shear = _stress(2000.0, 0.0, 740.0)
    for name in ("dev_2d", "dev_2d_about_P3", "dev_3d", "tau_xy"):
        assert cv.friction(shear, name) == pytest.approx(0.37)
    assert cv.friction(shear, "dev_2d_full") == pytest.approx(0.37 * np.sqrt(2))


def test_temperature_components_and_normalisations():
    k = np.diag([3.0, 2.0, 1.0]) * 10.0  # Pa
    rho = 5.0
    assert cv.temperature_trace3(k, rho) == pytest.approx(4.0)
    assert cv.temperature_in_plane(k, rho) == pytest.approx(5.0)
    assert cv.temperature_streamwise(k, rho) == pytest.approx(6.0)
    assert cv.temperature_gradient(k, rho) == pytest.approx(4.0)
    assert cv.dimensionless_temperature(4.0, 2000.0, 1050.0) == pytest.approx(2.1)
    assert np.isnan(cv.dimensionless_temperature(4.0, 0.0, 1050.0))


def test_fitted_shear_flow_and_kinetic_stress_about_it():
    rng = np.random.default_rng(5)
    n = 20000
    x = rng.uniform(0, 0.04, (n, 3))
    v = rng.normal(0, 0.1, (n, 3))
    v[:, 0] += 0.2 + 7.0 * x[:, 1]
    m = np.full(n, 2e-4)
    rate, v0 = cv.fitted_shear_flow(x, v, m)
    # slope error ~ 0.1 / (sqrt(n) * std(y)) = 0.06 1/s
    assert rate == pytest.approx(7.0, abs=0.3)
    ref = np.zeros_like(v)
    ref[:, 0] = v0 + rate * x[:, 1]
    k = cv.kinetic_stress_about(m, v, ref, 0.04**3)
    rho = m.sum() / 0.04**3
    # covariance sampling noise ~ sqrt(2 / n) = 1 %
    np.testing.assert_allclose(np.diag(k) / rho, 0.01, rtol=0.05)


def _sheared_gas(n=40000, seed=7, rate=300.0, s=1.0):
    """Uniform ideal gas in a Lees-Edwards box: v = rate (y - L/2) e_x + N(0, s^2) per axis."""
    rng = np.random.default_rng(seed)
    L = 8 * D
    box = Box((0, 0, 0), (L, L, L), periodic=(True, True, True), xy_offset=0.0,
              shear_velocity=rate * L)
    pos = rng.uniform(0, L, (n, 3))
    vel = rng.normal(0, s, (n, 3))
    vel[:, 0] += rate * (pos[:, 1] - L / 2)
    r = np.full(n, 1e-4)
    mass = 1000.0 * 4 / 3 * np.pi * r**3
    parts = Particles(np.arange(n), np.zeros(n, np.int32), r, mass, pos, vel, np.zeros((n, 3)),
                      np.zeros(n, bool))
    return Frame(0.0, box, parts)


def test_kernel_shear_enters_the_slab_and_local_temperatures_but_not_the_affine_one():
    # sigma^k about the CG velocity at the field point counts the mean shear across the kernel:
    # k_xx / rho = s^2 + rate^2 c^2 / 12 (Lucy's variance per axis), k_yy / rho = s^2; about the
    # line at each grain's own position only s^2. rate c = 3 m/s: the kernel term is 0.75 s^2.
    frame = _sheared_gas()
    series = frame_series([frame], {"D43": D, "rho_s": 1000.0}, cells_per_d43=1.0)
    rho = series["rho"][0]
    kernel_term = (300.0 * 2 * D) ** 2 / 12
    # covariance noise ~ sqrt(2 / n) = 0.7 % (slab) to a few % (local, per point); 4 % margin
    assert series["kin_slab"][0, 0, 0] / rho == pytest.approx(1 + kernel_term, rel=0.04)
    assert series["kin_slab"][0, 1, 1] / rho == pytest.approx(1.0, rel=0.04)
    assert series["kin_aff"][0, 0, 0] / rho == pytest.approx(1.0, rel=0.04)
    assert series["kin_aff"][0, 1, 1] / rho == pytest.approx(1.0, rel=0.04)
    lrho = series["local_rho"][0]
    assert series["local_kin"][0, 0, 0] / lrho == pytest.approx(1 + kernel_term, rel=0.04)
    assert series["local_kin"][0, 2, 2] / lrho == pytest.approx(1.0, rel=0.04)
    # Theta rows: the gas has P = rho (3 s^2 + kernel term) / 3 (slab): rho_s T / P = 1 / phi
    rows = {r["name"]: r for r in convention_rows(series, {"D43": D, "rho_s": 1000.0})}
    phi = series["phi"][0]
    assert rows["T_tr3/P_tr3 slab"]["value"] == pytest.approx(1 / phi, rel=1e-9)
    expected_aff = 3.0 / (3.0 + kernel_term) / phi
    assert rows["T_tr3/P_tr3 affine"]["value"] == pytest.approx(expected_aff, rel=0.04)


def _random_contacts_frame(seed=4, n=150):
    """Grains at rest in a Lees-Edwards box with random pair forces (not a physical state)."""
    rng = np.random.default_rng(seed)
    L = np.array([6.0, 6.0, 6.0]) * D
    offset = 0.37 * D
    box = Box((0, 0, 0), L, periodic=(True, True, True), xy_offset=offset, shear_velocity=0.0)
    pos = rng.uniform(0, 1, (n, 3)) * L
    d = pos[None] - pos[:, None]
    wrap_y = np.round(d[..., 1] / L[1])
    d[..., 0] -= wrap_y * offset
    d -= L * np.round(d / L)
    i, j = np.nonzero(np.triu(np.linalg.norm(d, axis=-1) < 1.2 * D, 1))
    b = d[i, j]
    f = rng.normal(size=(len(i), 3))
    r = np.full(n, D / 2)
    mass = np.full(n, 1000.0 * np.pi / 6 * D**3)
    parts = Particles(np.arange(n), np.zeros(n, np.int32), r, mass, pos, np.zeros((n, 3)),
                      np.zeros((n, 3)), np.zeros(n, bool))
    return Frame(0.0, box, parts, Contacts(i, j, f, b, pos[i] + 0.5 * b))


def test_point_averaged_local_stress_is_the_virial_and_local_mean_norm_exceeds_it():
    # the 3D grid over one Lees-Edwards period samples each kernel line integral (which
    # integrates to 1) by a midpoint rule: the point mean of sigma^c is the virial
    frame = _random_contacts_frame()
    c = frame.contacts
    virial = -(c.force[:, :, None] * c.branch[:, None, :]).sum(0) / frame.box.volume
    series = frame_series([frame], {"D43": D, "rho_s": 1000.0}, cells_per_d43=2.0)
    # midpoint rule, 8 points per kernel width of a smooth kernel: 1e-3 of the largest
    # component covers the measured error (2e-5 to 5e-5 over 3 seeds; the slab 1e-8)
    np.testing.assert_allclose(series["local_sig"][0], virial, rtol=0,
                               atol=1e-3 * np.abs(virial).max())
    np.testing.assert_allclose(series["con"][0], virial, rtol=0, atol=1e-6 * np.abs(virial).max())
    # |sigma^D| is convex: the mean of the local norms is at least the norm of the mean
    assert series["local_dev_dev_2d"][0] >= cv.deviator_2d(series["local_sig"][0])
