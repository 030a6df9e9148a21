"""The Lucy kernel, its x-z marginal and its line integrals against independent quadrature."""

import numpy as np
import pytest
from scipy import integrate

from granmix.cg.kernels import (
    SHORT_BRANCH,
    kernel_std,
    lucy_line,
    lucy_marginal,
    lucy_marginal_cdf,
    lucy_marginal_line,
    lucy_psi,
)

C = 0.013  # a cutoff that is not 1, so that missing powers of c would show


def test_kernel_integrates_to_one_in_3d():
    total, _ = integrate.quad(lambda r: 4 * np.pi * r * r * lucy_psi(r, C), 0, 1.5 * C,
                              points=[C], epsabs=1e-14)
    assert total == pytest.approx(1.0, abs=1e-12)


def test_kernel_vanishes_beyond_cutoff():
    assert lucy_psi(np.array([C, 1.2 * C]), C).tolist() == [0.0, 0.0]
    assert lucy_marginal(np.array([-C, 2 * C]), C).tolist() == [0.0, 0.0]


def test_marginal_integrates_to_one_in_1d():
    total, _ = integrate.quad(lambda y: lucy_marginal(y, C), -C, C, points=[0.0], epsabs=1e-14)
    assert total == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("y", [0.0, 0.21 * C, 0.5 * C, 0.93 * C])
def test_marginal_is_the_xz_integral_of_the_kernel(y):
    # direct 2D integral over the x-z plane, in polar coordinates (rho, angle), no r-substitution
    reach = np.sqrt(max(C * C - y * y, 0.0))
    ref, _ = integrate.quad(lambda s: 2 * np.pi * s * lucy_psi(np.hypot(s, y), C), 0, reach,
                            epsabs=1e-14, epsrel=1e-12)
    assert lucy_marginal(y, C) == pytest.approx(ref, rel=1e-10, abs=1e-10 / C)


def test_marginal_cdf_is_its_integral():
    for y in np.linspace(-1.1 * C, 1.1 * C, 13):
        ref, _ = integrate.quad(lambda u: lucy_marginal(u, C), -C, min(y, C), epsabs=1e-14,
                                epsrel=1e-13)
        assert lucy_marginal_cdf(y, C) == pytest.approx(ref if y > -C else 0.0, abs=1e-12)


def test_kernel_std_is_c_over_sqrt12():
    var, _ = integrate.quad(lambda y: y * y * lucy_marginal(y, C), -C, C, epsabs=1e-18)
    assert np.sqrt(var) == pytest.approx(kernel_std(C), rel=1e-10)


def test_line_integral_matches_fine_quadrature():
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(150):
        p = rng.normal(size=3) * 0.7 * C
        b = rng.normal(size=3) * rng.choice([0.05, 0.5, 1.5]) * C
        ref, _ = integrate.quad(lambda s, p=p, b=b: lucy_psi(np.linalg.norm(p - s * b), C), 0, 1,
                                epsabs=1e-13 / C**3, epsrel=1e-12, limit=400)
        worst = max(worst, abs(lucy_line(p, b, C) - ref))
    # A quadrature must err below 1e-6 relative to the kernel's peak; the closed form does better
    assert worst < 1e-9 * lucy_psi(0.0, C)


def test_line_integral_of_zero_length_is_the_kernel_and_short_branches_are_continuous():
    p = np.array([0.3, -0.2, 0.4]) * C
    assert lucy_line(p, np.zeros(3), C) == pytest.approx(lucy_psi(np.linalg.norm(p), C), rel=1e-14)
    b_dir = np.array([0.6, 0.0, 0.8])
    for factor in (0.99, 1.01):  # either side of the switch to the midpoint rule
        b = factor * SHORT_BRANCH * C * b_dir
        ref, _ = integrate.quad(lambda s, b=b: lucy_psi(np.linalg.norm(p - s * b), C), 0, 1,
                                epsabs=0, epsrel=1e-13)
        assert lucy_line(p, b, C) == pytest.approx(ref, rel=1e-9)


def test_marginal_line_integral_matches_quadrature():
    rng = np.random.default_rng(4)
    for _ in range(60):
        u = rng.uniform(-1.5, 1.5) * C
        l = rng.normal() * C
        ref, _ = integrate.quad(lambda s, u=u, l=l: lucy_marginal(u - s * l, C), 0, 1,
                                epsabs=1e-13 / C, epsrel=1e-13, limit=200)
        assert lucy_marginal_line(u, l, C) == pytest.approx(ref, abs=1e-10 / C)


def test_marginal_line_integral_is_the_xz_integral_of_the_3d_line_integral():
    # the planar contact-stress weight is the x-z integral of the 3D one
    p_y, b = 0.2 * C, np.array([0.4, 0.7, -0.3]) * C
    n = 161
    xs = np.linspace(-2.5 * C, 2.5 * C, n)
    X, Z = np.meshgrid(xs, xs, indexing="ij")
    pts = np.stack([X, np.full_like(X, p_y), Z], -1)
    h = xs[1] - xs[0]
    integral = lucy_line(pts, b, C).sum() * h * h
    # trapezoid rule on a C2 function: error ~ h^2, here < 1e-4 relative (checked at n = 81, 161)
    assert integral == pytest.approx(lucy_marginal_line(p_y, b[1], C), rel=2e-4)
