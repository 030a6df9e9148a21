"""Sampling to a target error (granmix.protocol.target): the decision on synthetic series of
known error, and the protocol on a scripted driver whose snapshots measure seeded noise."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from granmix.core.errors import InputError
from granmix.protocol import ProtocolRun
from granmix.protocol.target import (
    MIN_EXTENSION,
    sampling_decision,
    series_errors,
    transient_snapshots,
)

from .test_machine import ScriptedDriver, _spec

MU, SIGMA_MU = 0.4, 0.02  # white noise: stderr(mu) / mu = 0.05 / sqrt(n)
PHI, SIGMA_PHI = 0.58, 0.004  # stderr(phi) = 0.004 / sqrt(n)


def _noise(n, seed):
    rng = np.random.default_rng(seed)
    return [{"mu": MU + SIGMA_MU * a, "phi": PHI + SIGMA_PHI * b}
            for a, b in rng.standard_normal((n, 2))]


def test_errors_of_white_noise_are_sigma_over_root_n():
    """Pooled over seeds, the relative mu error and the phi error of 256 samples are the
    analytic 0.05 / 16 and 0.004 / 16 within 10 % (the scatter of 20 block estimates)."""
    mu, phi = zip(*[(e["mu"].stderr, e["phi"].stderr)
                    for e in map(series_errors, (_noise(256, s) for s in range(20)))],
                  strict=True)
    assert np.mean(mu) == pytest.approx(SIGMA_MU / MU / 16, rel=0.1)
    assert np.mean(phi) == pytest.approx(SIGMA_PHI / 16, rel=0.1)


def test_the_mu_error_is_relative_to_the_friction_of_the_mean_stress():
    """Snapshots whose pressure fluctuates by 30 % while their shear stress does not follow:
    the mean of their mu = tau / P exceeds the friction of their mean stress (what the summary
    reports as mu) by ~var(P) / P^2 ~ 9 %. With each snapshot's stress the relative error
    divides by the latter; without it (snapshots that carry none), by the former."""
    rng = np.random.default_rng(7)
    p = 2000.0 * (1.0 + 0.3 * np.clip(rng.standard_normal(512), -2.5, 2.5))
    tau = 1000.0 + 50.0 * rng.standard_normal(512)
    stresses = [[[pk, tk, 0.0], [tk, pk, 0.0], [0.0, 0.0, pk]] for pk, tk in zip(p, tau,
                                                                                strict=True)]
    snaps = [{"mu": tk / pk, "phi": PHI, "stress": s}
             for pk, tk, s in zip(p, tau, stresses, strict=True)]
    with_stress = series_errors(snaps)["mu"].stderr
    without = series_errors([{k: v for k, v in m.items() if k != "stress"}
                             for m in snaps])["mu"].stderr
    of_mean_stress, mean_of_mu = tau.mean() / p.mean(), np.mean(tau / p)
    assert mean_of_mu / of_mean_stress > 1.05
    assert with_stress / without == pytest.approx(mean_of_mu / of_mean_stress, rel=1e-9)


@pytest.mark.parametrize("seed", range(5))
def test_decision_stops_at_the_target_and_extends_below_it(seed):
    """Target 1 % on mu needs n >= 25 samples of this noise: 256 stop ("target"), 16 extend by
    about what 1 / sqrt(n) asks (16 (0.05 / 4 / 0.01)^2 1.1^2 ~ 30 in all: at least a quarter
    more), and a full cap stops with "cap"."""
    done = sampling_decision(_noise(256, seed), 256, 1000, 0.01, 0.001)
    assert (done.extra, done.ended_by) == (0, "target")
    assert done.mu_rel_stderr <= 0.01 and done.phi_stderr <= 0.001
    short = sampling_decision(_noise(16, seed), 16, 1000, 0.01, None)
    assert short.ended_by is None and short.extra >= math.ceil(MIN_EXTENSION * 16)
    assert 16 + short.extra < 200  # an estimate, not a jump to the cap
    capped = sampling_decision(_noise(16, seed), 16, 16, 0.01, None)
    assert (capped.extra, capped.ended_by) == (0, "cap")


def test_an_unconverged_error_is_never_taken_as_met():
    """A random walk (no plateau of the blocking): its error is not trusted, however small."""
    walk = np.cumsum(np.random.default_rng(1).standard_normal(64)) * 1e-6 + 0.4
    series = [{"mu": float(m), "phi": 0.58} for m in walk]
    d = sampling_decision(series, 64, 1000, 0.5, None)
    assert not d.converged and d.ended_by is None and d.extra > 0


def _stop_on_ar1(a, trials, seed, sd=0.01, target=0.002, window=20, cap=4000):
    """The decisions a run takes, on ``trials`` AR(1) phi series (mu white, untargeted); per
    series (mean of the kept snapshots, reported stderr, exact stderr of that mean)."""
    rng = np.random.default_rng(seed)
    k = np.arange(1, cap)
    out = []
    for _ in range(trials):
        e = rng.standard_normal(cap) * np.sqrt(1 - a * a)
        e[0] = rng.standard_normal()
        phi = sd * lfilter([1.0], [1.0, -a], e)
        mu = MU + SIGMA_MU * rng.standard_normal(cap)
        n = window
        while True:
            series = [{"mu": m, "phi": p} for m, p in zip(mu[:n], phi[:n], strict=True)]
            d = sampling_decision(series, n, cap, None, target)
            if d.extra == 0:
                break
            n += d.extra
        kept = n - d.transient
        j = k[: kept - 1]
        exact = sd * np.sqrt((1 + 2 * np.sum((1 - j / kept) * a**j)) / kept)
        out.append((phi[d.transient:n].mean(), d.phi_stderr, exact))
    return np.array(out)


def test_a_target_stop_reports_an_honest_error():
    """Sampling to a target decides again and again on a growing series, so it stops where
    a noisy error estimate first looks small enough. On 150 AR(1) series (correlation time 5
    snapshots; target 0.002 against noise sd 0.01, the truth needing 251 snapshots), the
    reported 95 % interval must hold the true mean (0) in >= 82 % of the stops and the true
    error may exceed 1.1 x target in <= 25 %. Measured on these 150 series: 0.887 and 0.140
    (benchmarks/stopping_rule.py, 300 others: 0.89 and 0.14); stopping on the first estimate
    under the target, as the rule did before it asked for 20 effective samples, an upper bound
    and no drift: 0.660 and 0.547 here (0.74 and 0.58; at correlation 10, 0.54 and 0.76).
    The bounds sit 2.6 and 3.9 binomial sd from what was measured."""
    r = _stop_on_ar1(np.exp(-1 / 5), 150, seed=11)
    mean, reported, exact = r.T
    assert np.mean(np.abs(mean) <= 1.96 * reported) >= 0.82
    assert np.mean(exact > 1.1 * 0.002) <= 0.25


def _drifting(n, seed, excess=0.011, decay=60.0):
    """The noise above with phi starting ``excess`` too dense and relaxing over ``decay``
    snapshots: a chained run that stepped down in I and compacted past its steady density
    (measured: 0.599 -> 0.588 over ~9 strain, 180 snapshots at 0.05 strain)."""
    return [{**m, "phi": m["phi"] + excess * math.exp(-i / decay)}
            for i, m in enumerate(_noise(n, seed))]


@pytest.mark.parametrize("seed", range(5))
def test_a_drifting_start_is_set_aside_before_the_errors(seed):
    """400 snapshots whose first ~150 still relax (measured: 105-155 set aside): untruncated,
    phi's mean sits ~8 standard errors above the steady value; the decision sets the start
    aside, takes its errors from the rest, and the rest's mean is the steady value within 3 of
    its errors."""
    series = _drifting(400, seed)
    d = sampling_decision(series, 400, 1000, 0.01, 0.001)
    assert 60 <= d.transient <= 200 and d.transient == transient_snapshots(series)
    kept = series_errors(series[d.transient:])
    assert (d.mu_rel_stderr, d.phi_stderr) == (kept["mu"].stderr, kept["phi"].stderr)
    phi = np.array([m["phi"] for m in series])
    stderr = SIGMA_PHI / math.sqrt(400)
    assert phi.mean() - PHI > 5 * stderr
    assert abs(phi[d.transient:].mean() - PHI) < 3 * d.phi_stderr


def test_a_stationary_series_keeps_its_start():
    """White noise of 256 samples: at most a few batches set aside (measured 0, 0, 0, 0, 15
    over the five seeds of the tests above)."""
    assert max(transient_snapshots(_noise(256, s)) for s in range(5)) <= 25


def _targeted_run(target_mu, cap, seed=3, series=None):
    noise = iter(series or _noise(100_000, seed))
    spec = _spec(target_mu_stderr=target_mu, max_window_strain=cap)
    driver = ScriptedDriver()
    run = ProtocolRun(spec, driver, measure=lambda: next(noise))
    return run.run_to_end(), driver, run


def test_protocol_samples_until_the_target_then_stops():
    """Window 1 strain at 0.1 per snapshot (10 snapshots: mu error ~1.6 %); target 0.5 % needs
    ~100 samples: the run extends, stops by "target" with every snapshot measured, and reports
    the errors it stopped on."""
    result, driver, run = _targeted_run(0.005, cap=100.0)
    assert result.sampling_ended_by == "target"
    assert driver.snapshots == list(range(result.n_snapshots))
    assert len(run.sample_measures) == result.n_snapshots
    assert 60 <= result.n_snapshots <= 400
    assert result.sampling_errors["mu_rel_stderr"] <= 0.005
    assert result.to_json()["sampling_ended_by"] == "target"


def test_protocol_reports_the_transient_it_set_aside():
    """A drifting series through the protocol: the snapshots set aside are in the result and
    in run.json's keys (coarse graining then leaves them out)."""
    result, _, run = _targeted_run(0.005, cap=100.0, series=_drifting(100_000, 3))
    transient = transient_snapshots(run.sample_measures)
    assert transient > 0
    assert result.transient_snapshots == transient
    assert result.to_json()["transient_snapshots"] == transient
    assert result.sampling_errors["transient_snapshots"] == transient


def test_protocol_stops_at_the_strain_cap_and_says_so():
    result, _, _ = _targeted_run(1e-5, cap=3.0)
    assert result.sampling_ended_by == "cap"
    assert result.n_snapshots == 30  # 3 strain at 0.1 per snapshot (n = window / interval)
    assert result.sampling_errors["mu_rel_stderr"] > 1e-5


def test_without_targets_the_window_is_fixed():
    result = ProtocolRun(_spec(), ScriptedDriver()).run_to_end()
    assert result.sampling_ended_by == "window" and result.n_snapshots == 10
    assert "sampling_errors" not in result.to_json()


def test_targets_need_a_driver_that_measures():
    with pytest.raises(InputError, match="target_mu_stderr"):
        ProtocolRun(_spec(target_mu_stderr=0.01, max_window_strain=5.0), ScriptedDriver())
