"""Steady-state criterion on synthetic relaxations with noise."""

import numpy as np
import pytest

from granmix.core.errors import InputError
from granmix.rheology.steady_state import half_window_drift, steady_start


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
