"""Sampling to a target error (docs/protocol.md#sampling-to-a-target-error).

The window of the config is the shortest a run samples. With targets set, the protocol then
measures, at every snapshot, the bulk friction mu and solid fraction phi of that snapshot (the
run's ``measure``: the same coarse graining ``granmix cg`` does, on one frame), and when the
window is full asks :func:`sampling_decision` whether the block-averaged standard errors
(:func:`granmix.rheology.statistics.block_average`) of the series are below the targets:

- every targeted series *judged* (:attr:`SeriesError.judged`: its blocking converged, it holds
  at least ``MIN_EFFECTIVE_SAMPLES`` uncorrelated samples' worth, it shows no significant
  drift) and its error's upper confidence bound (:attr:`SeriesError.bound`) at or below its
  target: stop, ``ended_by = "target"``;
- else, if the strain cap is not reached: extend the window by the snapshots the errors ask for
  (errors fall as 1 / sqrt(n): ``n (bound / target)^2``, at least a quarter of the window more,
  at most up to the cap), then ask again;
- at the cap: stop, ``ended_by = "cap"`` (the run says the targets were not met).

Why the stop asks more than "estimate below target": the decision is taken again and again on
a growing series, so a stop on the estimate alone is the first time a noisy estimate dips
under the target, and it comes early where the estimate is low. On correlated noise of known
error (AR(1), correlation 1-10 snapshots, 300 series each) that rule stopped with 95 %
intervals that held the true mean 54-89 % of the time, and with the true error above 1.1 x
target in 36-76 % of the runs; with the conditions above, 89-92 % and 10-14 %
(``benchmarks/stopping_rule.py``; docs/protocol.md#sampling-to-a-target-error, the table).

mu's target is relative (stderr / |mean|), phi's absolute.

Before the errors are taken, a start that still drifts is set aside
(:func:`transient_snapshots`): where a series shows a significant drift over what was sampled,
:func:`granmix.rheology.steady_state.mser_truncation` finds its transient (the larger cut of mu
and phi applies). The steady-state test's window (one strain by default) does not see a slow
drift, such as the dilation of a chained run that stepped down in I and compacted past its
steady density. Only a drifting series is cut: MSER on a stationary one selects a quiet tail and
makes its error look smaller than it is. Errors (and the summary, which leaves the same
snapshots out) come from what follows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granmix.rheology.formulas import friction_2d
from granmix.rheology.statistics import block_average, drift_z, effective_samples
from granmix.rheology.steady_state import mser_truncation

#: An extension adds at least this fraction of the snapshots taken so far.
MIN_EXTENSION = 0.25
#: Aim this much below the target when estimating the snapshots needed (errors scatter).
AIM = 1.1
#: A judged series holds at least this many effective samples, var(x) / stderr(mean)^2. The
#: block estimator's intervals hold from ~20 correlation times, ~10 of these, on a series of
#: fixed length (granmix.rheology.statistics); a decision taken again and again needs more:
#: with 10 the stop's intervals held 80-91 % of the time, with 20 89-92 %.
MIN_EFFECTIVE_SAMPLES = 20.0
#: One-sided normal quantile of the error's upper bound (90 %).
CONFIDENCE_Z = 1.28
#: |drift_z| from which a series counts as drifting (a 2-sigma trend).
DRIFT_Z = 2.0
#: The series the decision measures: mu (error relative to its mean) and phi (absolute).
SERIES = ("mu", "phi")


@dataclass(frozen=True)
class SeriesError:
    """The error of one sampled series and whether it can be trusted.

    Attributes
    ----------
    stderr : block-averaged standard error of the mean (mu: relative to mu) [-]
    converged : the blocking's decorrelation test passed
    n_blocks : blocks of the chosen blocking level
    effective_samples : var(x) / stderr^2 (absolute stderr), the uncorrelated samples' worth
    drift : :func:`granmix.rheology.statistics.drift_z` of the series
    """

    stderr: float
    converged: bool
    n_blocks: int
    effective_samples: float
    drift: float

    @property
    def bound(self) -> float:
        """Upper confidence bound of the error: stderr (1 + CONFIDENCE_Z / sqrt(2 (n_blocks -
        1))), the spread of an error estimated from n_blocks independent block means."""
        return self.stderr * (1.0 + CONFIDENCE_Z / math.sqrt(2.0 * max(self.n_blocks - 1, 1)))

    @property
    def reliable(self) -> bool:
        """The error bar can be trusted: converged, at least MIN_EFFECTIVE_SAMPLES."""
        return self.converged and self.effective_samples >= MIN_EFFECTIVE_SAMPLES

    @property
    def judged(self) -> bool:
        """Reliable, and no drift (|drift| < DRIFT_Z): what a stop needs."""
        return self.reliable and abs(self.drift) < DRIFT_Z


@dataclass(frozen=True)
class SamplingDecision:
    """What :func:`sampling_decision` found.

    Attributes
    ----------
    extra : snapshots to add (0: stop)
    ended_by : ``"target"``, ``"cap"``, or None while extending
    errors : per series (``"mu"``, ``"phi"``) the :class:`SeriesError` of the kept snapshots
    transient : leading snapshots set aside as transient (:func:`transient_snapshots`)
    """

    extra: int
    ended_by: str | None
    errors: dict[str, SeriesError]
    transient: int = 0

    @property
    def mu_rel_stderr(self) -> float:
        """stderr(mu) / mu now (NaN: not enough samples)."""
        return self.errors["mu"].stderr

    @property
    def phi_stderr(self) -> float:
        """stderr(phi) now (NaN: not enough samples)."""
        return self.errors["phi"].stderr

    @property
    def converged(self) -> bool:
        """Both block averages converged."""
        return all(e.converged for e in self.errors.values())

    def report(self) -> dict:
        """The decision as run.json's ``sampling_errors`` (JSON-able)."""
        out = {"mu_rel_stderr": self.mu_rel_stderr, "phi_stderr": self.phi_stderr,
               "converged": self.converged, "transient_snapshots": self.transient}
        for key, e in self.errors.items():
            out[f"{key}_effective_samples"] = e.effective_samples
            out[f"{key}_drift_z"] = e.drift
        return out


def _series(measures: list[dict], key: str) -> np.ndarray:
    return np.array([m[key] for m in measures], dtype=float)


def transient_snapshots(measures: list[dict], errors: dict[str, SeriesError] | None = None) -> int:
    """Leading snapshots of ``measures`` that belong to the transient: over the mu and phi
    series that drift (|drift_z| >= DRIFT_Z), the larger MSER truncation; 0 when neither
    does. ``errors``: :func:`series_errors` of ``measures`` when already computed."""
    errors = series_errors(measures) if errors is None else errors
    return max((mser_truncation(_series(measures, key)) for key in SERIES
                if abs(errors[key].drift) >= DRIFT_Z), default=0)


def _series_error(x: np.ndarray, scale: float) -> SeriesError:
    """The :class:`SeriesError` of one series, its error divided by ``scale``."""
    b = block_average(x)
    return SeriesError(b.stderr / scale, b.converged, b.n_blocks,
                       effective_samples(x, b.stderr), float(drift_z(x)))


def series_errors(measures: list[dict]) -> dict[str, SeriesError]:
    """Per series (``"mu"``, ``"phi"``) the :class:`SeriesError` of per-snapshot measures.

    mu's error divides by mu as the summary reports it, the friction of the mean bulk stress,
    when every snapshot carries its ``stress`` [Pa]; else by the mean of the snapshots' mu,
    which differs from it by about the covariance of shear stress and pressure (~1 % at
    I = 0.5: enough to put an error just under a 2 % target by one and just over by the
    other). Fewer than 2 snapshots: NaN errors, not converged."""
    if len(measures) < 2:
        empty = SeriesError(math.nan, False, len(measures), 0.0, 0.0)
        return {key: empty for key in SERIES}
    mu = _series(measures, "mu")
    stresses = [m.get("stress") for m in measures]
    value = (float(friction_2d(np.mean(np.array(stresses, float), axis=0)))
             if all(s is not None for s in stresses) else float(mu.mean()))
    return {"mu": _series_error(mu, abs(value) if value != 0 else math.inf),
            "phi": _series_error(_series(measures, "phi"), 1.0)}


def sampling_decision(measures: list[dict], n_snap: int, max_snap: int,
                      target_mu: float | None, target_phi: float | None) -> SamplingDecision:
    """Stop or extend a full sampling window of ``n_snap`` snapshots (module docstring).

    ``measures``: one {"mu", "phi"} per snapshot so far; ``max_snap``: the snapshots of the
    strain cap; ``target_mu`` relative, ``target_phi`` absolute (None: no target on it). The
    errors are those of the snapshots after the transient ones; the extension asks for what
    the kept ones need.
    """
    whole = series_errors(measures)
    transient = transient_snapshots(measures, whole)
    errors = series_errors(measures[transient:]) if transient else whole
    targeted = [(errors[key], target) for key, target in (("mu", target_mu), ("phi", target_phi))
                if target is not None]
    converged = all(e.converged for e in errors.values())
    ratios = [e.bound / target for e, target in targeted]
    worst = max(ratios) if ratios else 0.0
    if all(e.judged for e, _ in targeted) and worst <= 1.0:
        return SamplingDecision(0, "target", errors, transient)
    if n_snap >= max_snap:
        return SamplingDecision(0, "cap", errors, transient)
    kept = n_snap - transient
    wanted = kept * (worst * AIM) ** 2 if converged and math.isfinite(worst) else 0.0
    for e, _ in targeted:  # too few uncorrelated samples to trust the error yet
        if e.converged and 0 < e.effective_samples < MIN_EFFECTIVE_SAMPLES:
            wanted = max(wanted, kept * MIN_EFFECTIVE_SAMPLES / e.effective_samples)
    extra = max(int(math.ceil(wanted)) - kept, int(math.ceil(MIN_EXTENSION * n_snap)), 1)
    return SamplingDecision(min(extra, max_snap - n_snap), None, errors, transient)
