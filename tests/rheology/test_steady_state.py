"""Steady-state criterion on synthetic relaxations with noise."""

import numpy as np
import pytest

from granmix.core.errors import InputError
from granmix.rheology.steady_state import half_window_drift, mser_truncation, steady_start


def test_relaxing_series_becomes_steady_after_the_transient():
    rng = np.random.default_rng(3)
    t = np.arange(2000)
    tau = 150.0
    force = 10.0 * (1 + 2.0 * np.exp(-t / tau)) + rng.normal(0, 1.0, t.size)  # 10 % noise
    height = 0.1 * (1 - 0.2 * np.exp(-t / tau)) + rng.normal(0, 1e-4, t.size)
    k = steady_start({"force": force, "height": height}, window=200, rel_tol=0.02)
    assert k is not None
    # The exponential term must have decayed: its half-window difference is then below 2 %.
    # 2 exp(-t/tau) (1 - exp(-100/tau)) < 0.02  =>  t > tau ln(100 (1 - e^{-2/3})) ~ 4.0 tau.
    assert 3.0 * tau < k < 7.0 * tau


def test_drifting_series_never_steady():
    # Slope 2 per unit t: the halves of a 0.1-long window differ by 0.1, i.e. by >= 3.4 % of
    # the mean (<= 3) everywhere, above the 2 % tolerance.
    t = np.linspace(0, 1, 1000)
    assert steady_start({"h": 1 + 2.0 * t}, window=100, rel_tol=0.02) is None


def test_stationary_noise_is_steady_at_the_first_full_window():
    rng = np.random.default_rng(0)
    x = 5 + rng.normal(0, 0.1, 500)
    assert steady_start({"x": x}, window=100, rel_tol=0.02) == 99
    assert half_window_drift(np.zeros(10)) == np.inf


def test_bad_arguments():
    with pytest.raises(InputError, match="window"):
        steady_start({"x": np.ones(10)}, window=2)
    with pytest.raises(InputError, match="equal lengths"):
        steady_start({"x": np.ones(10), "y": np.ones(9)}, window=4)


def _ar1(n, tau, rng):
    """Unit-variance AR(1) noise with correlation time ``tau`` samples."""
    a = np.exp(-1.0 / tau)
    e = rng.standard_normal(n) * np.sqrt(1.0 - a * a)
    x = np.empty(n)
    x[0] = rng.standard_normal()
    for i in range(1, n):
        x[i] = a * x[i - 1] + e[i]
    return x


def test_mser_keeps_nearly_all_of_a_stationary_series():
    """100 correlated stationary series (400 samples, correlation 3): measured, 1.8 % cut on
    average and at most 20 %. The maximum is these seeds': 100 others (test_statistics' ar1,
    other draws) gave 3.6 % and 43 %, so only the mean bound is a property of the rule; the
    maximum guards these seeds against a rule that eats series."""
    cut = [mser_truncation(_ar1(400, 3.0, np.random.default_rng(s))) / 400 for s in range(100)]
    assert np.mean(cut) < 0.05
    assert max(cut) <= 0.25


def test_mser_removes_a_decaying_start_and_the_bias_with_it():
    """A start 10 sigma high decaying over 50 samples (800 samples, correlation 3): the rule
    cuts 75-215 samples (measured over 100 seeds; the start is below 1 sigma after 115) and the
    kept mean's bias, 0.63 sigma untruncated, falls to 0.05 +- 0.10 (scatter over seeds)."""
    t = np.arange(800)
    full, kept, cuts = [], [], []
    for s in range(100):
        x = 10.0 * np.exp(-t / 50.0) + _ar1(800, 3.0, np.random.default_rng(s))
        d = mser_truncation(x)
        cuts.append(d)
        full.append(x.mean())
        kept.append(x[d:].mean())
    assert 50 <= min(cuts) and max(cuts) <= 300
    assert np.mean(full) > 0.5
    assert abs(np.mean(kept)) < 0.15


def test_mser_never_cuts_more_than_half():
    """A series drifting from end to end (40 sigma) asks for more: it loses exactly its first
    half, the rule's bound."""
    x = np.linspace(40.0, 0.0, 400) + _ar1(400, 3.0, np.random.default_rng(0))
    assert mser_truncation(x) == 200
    assert mser_truncation(np.ones(19)) == 0  # fewer than 4 batches: nothing to judge
