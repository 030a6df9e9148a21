"""Fits of mu(I) and phi(I) (granmix.rheology.fits): exact recovery, interval coverage, inputs.

Coverage threshold (used by every seeded-trial test here): if a 95 % interval is right, the
number of trials out of 200 whose interval holds the true value is Binomial(200, 0.95): mean 190,
sd 3.1. The threshold 180 (90 %) is 3.2 sd below the mean: a correct interval fails it with
probability P(X < 180) = 0.2 %, while an interval too narrow by a factor 1.5 (true coverage
about 0.79) fails it almost surely. The seeds are fixed, so the test is deterministic; the
binomial argument says the pass is not luck of the seed. Where the covariance is scaled by the
residuals (an estimate, hence the t quantile) we also bound coverage from above by 99 % (198 of
200): P(X > 198 | 0.95) = 0.04 %, while intervals twice too wide (coverage > 99.9 %) fail.
"""

import dataclasses

import numpy as np
import pytest

from granmix.core.errors import InputError
from granmix.rheology.fits import (
    MU_NAMES,
    PHI_NAMES,
    fit_mu_of_I,
    fit_phi_of_I,
    law_curve,
    mu_start,
    phi_start,
)
from granmix.rheology.model import MONODISPERSE, RheologyParams
from granmix.rheology.parity_line import fit_line

TRIALS = 200
MIN_COVERED = 180  # 90 % of 200, see the module docstring
MAX_COVERED = 198  # 99 % of 200, for residual-scaled intervals
TRUE = MONODISPERSE
# The paper's span of inertial numbers (22 speeds 1e-4..32 m/s give I about 1e-3..3).
I_PAPER = np.logspace(-3.0, np.log10(3.0), 16)
# The validation sweep: 8 points from 3e-3 to 0.5 (I0 = 0.63 lies beyond the data).
I_SHORT = np.logspace(np.log10(3e-3), np.log10(0.5), 8)


def coverage(I, *, mu_sigma, phi_sigma, weighted, I_rel=0.0, use_I_err=True, error_scale=1.0,
             inflate=True, seed=0, trials=TRIALS):
    """Number of trials (of ``trials``) whose 95 % interval holds the true value, per parameter.

    mu_sigma, phi_sigma: true noise sd per point; the fit is told ``error_scale`` times them.
    I_rel: relative noise of the observed I (the fit is told it when use_I_err).
    """
    rng = np.random.default_rng(seed)
    covered = dict.fromkeys(MU_NAMES + PHI_NAMES, 0)
    for _ in range(trials):
        I_obs = I * (1.0 + I_rel * rng.standard_normal(I.size)) if I_rel else I
        I_err = I_rel * I_obs if (I_rel and use_I_err) else None
        mu = TRUE.mu(I) + mu_sigma * rng.standard_normal(I.size)
        phi = TRUE.phi(I) + phi_sigma * rng.standard_normal(I.size)
        fits = (
            fit_mu_of_I(I_obs, mu, error_scale * mu_sigma if weighted else None, I_err,
                        inflate=inflate),
            fit_phi_of_I(I_obs, phi, error_scale * phi_sigma if weighted else None, I_err,
                         inflate=inflate),
        )
        for fit in fits:
            for name in fit.names:
                covered[name] += fit.contains(name, getattr(TRUE, name))
    return covered


# ----------------------------------------------------------------------------- exact recovery
@pytest.mark.parametrize("I", [I_PAPER, I_SHORT], ids=["paper-range", "short-range"])
def test_exact_recovery_without_noise(I):
    # Noise-free data: the optimum is the truth; 1e-7 relative leaves room for the solver's
    # stopping tolerance (1e-14 in cost) on parameters as ill-determined as I0 on I <= 0.5.
    mu_fit = fit_mu_of_I(I, TRUE.mu(I))
    phi_fit = fit_phi_of_I(I, TRUE.phi(I))
    for fit in (mu_fit, phi_fit):
        for name in fit.names:
            assert fit[name] == pytest.approx(getattr(TRUE, name), rel=1e-7)
        assert np.max(np.abs(fit.residuals)) < 1e-10
        assert fit.at_bound == ()


def test_recovery_of_other_parameters_from_poor_start():
    # Friction-law-like parameters far from the paper's, started from the paper's values:
    # the fit must not depend on a start near the answer.
    other = RheologyParams(mu1=0.25, mu2=0.9, I0=0.15, phic=0.63, a=0.3, gamma=0.5)
    I = I_PAPER
    mu_fit = fit_mu_of_I(I, other.mu(I), p0=(0.4607, 1.1223, 0.6253))
    phi_fit = fit_phi_of_I(I, other.phi(I), p0=(0.5858, 0.0939, 0.818))
    for fit in (mu_fit, phi_fit):
        for name in fit.names:
            assert fit[name] == pytest.approx(getattr(other, name), rel=1e-7)


def test_starting_values_come_from_the_data():
    # The variable-projection start lands near the truth on its own (within 10 %; the
    # grid of I0 has 40 points per decade, of gamma a step of 0.025).
    I = I_PAPER
    for got, name in zip(mu_start(I, TRUE.mu(I)), MU_NAMES, strict=True):
        assert got == pytest.approx(getattr(TRUE, name), rel=0.1)
    for got, name in zip(phi_start(I, TRUE.phi(I)), PHI_NAMES, strict=True):
        assert got == pytest.approx(getattr(TRUE, name), rel=0.1)


# ----------------------------------------------------------------------------- coverage
@pytest.mark.parametrize("I", [I_PAPER, I_SHORT], ids=["paper-range", "short-range"])
def test_unweighted_intervals_cover_the_truth(I):
    # Homoscedastic noise, no errors given: covariance scaled by the residual variance.
    covered = coverage(I, mu_sigma=0.01, phi_sigma=0.002, weighted=False, seed=1)
    for name, k in covered.items():
        assert MIN_COVERED <= k <= MAX_COVERED, (name, k)


def test_weighted_intervals_cover_the_truth_with_relative_noise():
    # 2 % relative noise on mu (bigger at high I), absolute errors given.
    I = I_PAPER
    covered = coverage(I, mu_sigma=0.02 * TRUE.mu(I), phi_sigma=np.full(I.size, 0.002),
                       weighted=True, seed=2)
    for name, k in covered.items():
        assert k >= MIN_COVERED, (name, k)


def test_errors_in_I_need_the_effective_variance():
    # 10 % relative noise on the observed I. With the effective variance the intervals hold;
    # ignoring I_err, phi's exponent gamma is covered far less often (about 60 %).
    I = I_PAPER
    kw = dict(mu_sigma=0.01 * TRUE.mu(I), phi_sigma=np.full(I.size, 0.001), weighted=True,
              I_rel=0.1, seed=3, trials=100)
    with_I = coverage(I, **kw)
    without_I = coverage(I, use_I_err=False, **kw)
    for name, k in with_I.items():
        assert k >= 90, (name, k)  # 90 of 100: Binomial(100, 0.95) sd 2.2, 2.3 sd below 95
    assert without_I["gamma"] < 80


def test_understated_errors_are_caught_by_the_birge_inflation():
    # The fit is told errors 3x smaller than the true scatter: chi2/dof about 9 and the
    # inflated covariance restores the intervals; without inflation they are 3x too narrow.
    I = I_PAPER
    kw = dict(mu_sigma=0.01 * TRUE.mu(I), phi_sigma=np.full(I.size, 0.002), weighted=True,
              error_scale=1.0 / 3.0, seed=4, trials=100)
    inflated = coverage(I, **kw)
    raw = coverage(I, inflate=False, **kw)
    for name in inflated:
        assert inflated[name] >= 90, (name, inflated[name])
        assert raw[name] < 70, (name, raw[name])  # about 50 % coverage for a 3x narrow CI


def test_interval_is_t_quantile_times_standard_error():
    rng = np.random.default_rng(5)
    I = I_SHORT
    fit = fit_mu_of_I(I, TRUE.mu(I) + 0.01 * rng.standard_normal(I.size))
    from scipy.stats import t

    for name in fit.names:
        lo, hi = fit.ci95[name]
        half = t.ppf(0.975, I.size - 3) * np.sqrt(fit.covariance[fit.names.index(name)] @
                                                   np.eye(3)[fit.names.index(name)])
        assert (hi - lo) / 2 == pytest.approx(half, rel=1e-12)
        assert fit.stderr[name] ** 2 == pytest.approx(
            fit.covariance[fit.names.index(name), fit.names.index(name)], rel=1e-12)
    assert fit.dof == I.size - 3
    # Residual-scaled covariance: chi2/dof with sigma = 1 is the residual variance.
    assert fit.chi2_dof == pytest.approx(np.sum(fit.residuals**2) / fit.dof)


def test_bounds_hold_on_flat_data():
    # mu independent of I: the law degenerates (mu2 -> mu1); the fit must still return
    # mu2 >= mu1 > 0, I0 > 0, and say which parameter hit a bound.
    rng = np.random.default_rng(6)
    I = I_PAPER
    fit = fit_mu_of_I(I, 0.5 - 0.02 * I + 0.002 * rng.standard_normal(I.size))
    assert fit["mu2"] >= fit["mu1"] > 0 and fit["I0"] > 0
    phi_fit = fit_phi_of_I(I, np.full(I.size, 0.8) + 0.001 * rng.standard_normal(I.size))
    assert 0 < phi_fit["phic"] <= 0.74 and phi_fit["a"] >= 0
    assert "phic" in phi_fit.at_bound
    # phi rising with I (no phi(I) law): gamma would run off to infinity without its bound
    rising = fit_phi_of_I(I, 0.5 + 0.01 * np.log10(I) + 0.001 * rng.standard_normal(I.size))
    assert rising.at_bound and 0 < rising["gamma"] <= 10 and rising["a"] >= 0
    for name in rising.at_bound:  # no interval on a bound
        assert np.all(np.isnan(rising.ci95[name]))


# ----------------------------------------------------------------------------- result object
def test_fit_result_is_frozen_and_serialises():
    data = TRUE.phi(I_PAPER) + 1e-3 * np.sin(np.arange(16))
    fit = fit_phi_of_I(I_PAPER, data)
    d = fit.to_dict()
    assert list(d) == list(PHI_NAMES)
    for name in PHI_NAMES:
        assert d[name]["value"] == fit[name]
        lo, hi = d[name]["ci95"]
        assert lo < d[name]["value"] < hi
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.n = 3
    with pytest.raises(ValueError):
        fit.covariance[0, 0] = 1.0
    # residuals are data - fitted curve
    np.testing.assert_allclose(law_curve(fit)(I_PAPER) + fit.residuals, data, atol=1e-15)


# ----------------------------------------------------------------------------- parity line
def test_parity_band_covers_the_true_line():
    # y = 0.9 x + 0.05 + noise; the 95 % band of the mean line at three x must hold the
    # true line in >= 90 % of 200 trials (same binomial threshold).
    rng = np.random.default_rng(7)
    x = np.linspace(0.4, 1.1, 12)
    x_eval = np.array([0.4, 0.75, 1.1])
    hits = np.zeros(3, int)
    for _ in range(TRIALS):
        line = fit_line(x, 0.9 * x + 0.05 + 0.02 * rng.standard_normal(x.size))
        lo, hi = line.band(x_eval)
        truth = 0.9 * x_eval + 0.05
        hits += (lo <= truth) & (truth <= hi)
    assert np.all(hits >= MIN_COVERED) and np.all(hits <= MAX_COVERED), hits


def test_parity_line_is_exact_on_a_line():
    x = np.array([0.1, 0.2, 0.4, 0.8])
    line = fit_line(x, 2 * x - 0.1)
    assert line.slope == pytest.approx(2.0) and line.intercept == pytest.approx(-0.1)
    assert line.r2 == pytest.approx(1.0)
    lo, hi = line.band(x)
    np.testing.assert_allclose(hi - lo, 0.0, atol=1e-12)


# ----------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("call, field", [
    (lambda: fit_mu_of_I([0.01, 0.1, 1.0], [0.5, 0.6, 0.8]), "mu(I): number of points"),
    (lambda: fit_phi_of_I([0.01, 0.1, 1.0], [0.58, 0.57, 0.5]), "phi(I): number of points"),
    (lambda: fit_mu_of_I([0.01, 0.1, 0.0, 1.0], [0.5, 0.6, 0.7, 0.8]), "I"),
    (lambda: fit_mu_of_I([0.01, -0.1, 0.5, 1.0], [0.5, 0.6, 0.7, 0.8]), "I"),
    (lambda: fit_mu_of_I([0.01, 0.1, 0.5, 1.0], [0.5, np.nan, 0.7, 0.8]), "mu"),
    (lambda: fit_phi_of_I([0.01, 0.1, 0.5, np.inf], [0.58, 0.57, 0.55, 0.5]), "I"),
    (lambda: fit_mu_of_I([0.01, 0.1, 0.5, 1.0], [0.5, 0.6, 0.7]), "mu"),
    (lambda: fit_mu_of_I([0.01, 0.1, 0.5, 1.0], [0.5, 0.6, 0.7, 0.8], [0.1, 0.1, 0, 0.1]),
     "mu_err"),
    (lambda: fit_mu_of_I([0.01, 0.1, 0.5, 1.0], [0.5, 0.6, 0.7, 0.8], I_err=[0.1] * 4),
     "I_err"),
    (lambda: fit_mu_of_I([0.01, 0.1, 0.5, 1.0], [0.5, 0.6, 0.7, 0.8], p0=(0.9, 0.5, 0.1)),
     "p0"),
    (lambda: fit_phi_of_I([0.01, 0.1, 0.5, 1.0], [0.58, 0.57, 0.55, 0.5], p0=(0.8, 0.1, 1)),
     "p0"),
    (lambda: fit_line([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]), "x"),
    (lambda: fit_mu_of_I(["a", "b", "c", "d"], [0.5, 0.6, 0.7, 0.8]), "I"),
])
def test_bad_input_raises_input_error(call, field):
    with pytest.raises(InputError) as info:
        call()
    assert info.value.field == field
