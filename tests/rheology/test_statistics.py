"""Block averaging against AR(1) series, whose variance of the mean is known exactly."""

import numpy as np
import pytest
from scipy.signal import lfilter

from granmix.core.errors import InputError
from granmix.rheology.statistics import block_average, block_average_columns, drift_z


def ar1(a: float, n: int, replicas: int, seed: int) -> np.ndarray:
    """x_t = a x_{t-1} + e_t, unit-variance innovations, started in the stationary state."""
    rng = np.random.default_rng(seed)
    e = rng.normal(size=(replicas, n))
    e[:, 0] /= np.sqrt(1.0 - a * a)  # stationary start: var(x_0) = 1 / (1 - a^2)
    return lfilter([1.0], [1.0, -a], e, axis=1)


def ar1_variance_of_mean(a: float, n: int) -> float:
    """Exact Var(mean of n samples) = var_x / n * (1 + 2 sum_k (1 - k/n) a^k)."""
    k = np.arange(1, n)
    return 1.0 / (1.0 - a * a) / n * (1.0 + 2.0 * np.sum((1.0 - k / n) * a**k))


@pytest.mark.parametrize("a", [0.0, 0.5, 0.9, 0.95])
def test_ar1_standard_error_matches_exact_variance_of_the_mean(a):
    n, replicas = 2048, 250
    x = ar1(a, n, replicas, seed=int(100 * a))
    results = [block_average(r) for r in x]
    var_est = np.array([r.stderr**2 for r in results])
    means = np.array([r.mean for r in results])
    exact = ar1_variance_of_mean(a, n)
    # the mean estimate over 250 replicas: measured 0.97-1.15 of exact for these a and n; the
    # naive (uncorrected) plateau would give 0.6-0.75 for a >= 0.9 and fail this bound
    assert np.mean(var_est) / exact == pytest.approx(1.0, abs=0.25)
    # the replicas' means scatter as the exact variance says (sample variance of 250: +-9 %)
    assert np.var(means) / exact == pytest.approx(1.0, abs=0.3)
    # 95 % intervals from the estimate: binomial sd of the coverage over 250 is 1.4 %
    coverage = np.mean(np.abs(means) < 1.96 * np.sqrt(var_est))
    assert 0.89 < coverage < 0.99


def test_white_noise_gives_sigma_over_sqrt_n_at_level_zero():
    x = np.random.default_rng(1).normal(2.0, 3.0, 10000)
    r = block_average(x)
    assert r.converged and r.level <= 1
    assert r.mean == pytest.approx(x.mean())
    assert r.stderr == pytest.approx(3.0 / 100.0, rel=0.1)


def test_degenerate_series():
    assert block_average(np.full(50, 1.5)).stderr == 0.0
    r = block_average([1.0])
    assert r.mean == 1.0 and np.isnan(r.stderr) and not r.converged
    three = block_average([1.0, 2.0, 3.0])
    assert three.stderr == pytest.approx(np.std([1, 2, 3], ddof=1) / np.sqrt(3))
    with pytest.raises(InputError):
        block_average([])
    with pytest.raises(InputError):
        block_average([1.0, np.nan, 2.0])


def test_too_short_series_for_its_correlation_time_is_flagged():
    # a random walk never decorrelates: no level passes the test
    walk = np.cumsum(np.random.default_rng(2).normal(size=512))
    assert not block_average(walk).converged


def test_columns_are_block_averaged_independently():
    x = ar1(0.8, 1024, 3, seed=5).T  # (samples, columns)
    x[:, 2] = np.nan
    mean, err, ok = block_average_columns(x)
    for k in range(2):
        r = block_average(x[:, k])
        assert mean[k] == r.mean and err[k] == r.stderr and ok[k] == r.converged
    assert np.isnan(mean[2]) and np.isnan(err[2]) and not ok[2]


@pytest.mark.parametrize("a", [0.0, 0.5, 0.8])
def test_drift_z_is_standard_normal_on_stationary_noise(a):
    """400 stationary series of 400 samples: measured sd of z 0.98 / 1.02 / 1.13 and
    |z| >= 2 in 3.7 / 5.2 / 7.5 % (a = 0, 0.5, 0.8; at a = 0.9 and 100 samples, ten
    correlation times, sd 1.5: too short for its correlation time). Bounds: mean within 0.15
    (0.05 expected scatter), sd in [0.85, 1.25], at most 12 % beyond 2."""
    z = np.array([drift_z(r) for r in ar1(a, 400, 400, seed=int(10 * a) + 400)])
    assert abs(z.mean()) < 0.15
    assert 0.85 < z.std() < 1.25
    assert np.mean(np.abs(z) >= 2.0) < 0.12


def test_drift_z_sees_a_relaxing_start():
    """A start 2.6 standard deviations high relaxing over 60 of 400 samples (a = 0.5): measured
    |z| >= 2 in 91 % of 200 series (a straight ramp of the same size in every one). The error
    comes from the residuals about the line: the drift itself reads as correlation to the
    blocking of the series (it gave z = -1.5 to -1.7 on five such series of white noise)."""
    t = np.arange(400)
    z = np.array([drift_z(r + 3.0 * np.exp(-t / 60.0)) for r in ar1(0.5, 400, 200, seed=3)])
    assert np.mean(np.abs(z) >= 2.0) > 0.8
    ramp = np.array([drift_z(r + np.linspace(1.0, -1.0, 400)) for r in ar1(0.5, 400, 50, 4)])
    assert np.all(ramp < -2.0)
    assert drift_z(np.ones(10)) == 0.0 and drift_z([1.0, 2.0]) == 0.0
