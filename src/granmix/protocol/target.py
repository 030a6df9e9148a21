"""Sampling to a target error (docs/protocol.md#sampling-to-a-target-error).

The window of the config is the shortest a run samples. With targets set, the protocol then
measures, at every snapshot, the bulk friction mu and solid fraction phi of that snapshot (the
run's ``measure``: the same coarse graining ``granmix cg`` does, on one frame), and when the
window is full asks :func:`sampling_decision` whether the block-averaged standard errors
(:func:`granmix.rheology.statistics.block_average`) of the series are below the targets:

- both below (and the blocking converged): stop, ``ended_by = "target"``;
- else, if the strain cap is not reached: extend the window by the snapshots the errors ask for
  (errors fall as 1 / sqrt(n): ``n (err / target)^2``, at least a quarter of the window more,
  at most up to the cap), then ask again;
- at the cap: stop, ``ended_by = "cap"`` (the run says the targets were not met).

mu's target is relative (stderr / |mean|), phi's absolute. A series whose block averaging did
not converge has no trustworthy error yet: it counts as above target.

Before the errors are taken, the leading snapshots that still belong to the transient are set
aside (:func:`granmix.rheology.steady_state.mser_truncation` on mu and on phi, the larger of
the two): the steady-state test's window (one strain by default) does not see a slow drift,
such as the dilation of a chained run that stepped down in I and compacted past its steady
density. Errors (and the summary, which leaves the same snapshots out) come from what follows.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granmix.rheology.formulas import friction_2d
from granmix.rheology.statistics import block_average
from granmix.rheology.steady_state import mser_truncation

#: An extension adds at least this fraction of the snapshots taken so far.
MIN_EXTENSION = 0.25
#: Aim this much below the target when estimating the snapshots needed (errors scatter).
AIM = 1.1


@dataclass(frozen=True)
class SamplingDecision:
    """What :func:`sampling_decision` found.

    Attributes
    ----------
    extra : snapshots to add (0: stop)
    ended_by : ``"target"``, ``"cap"``, or None while extending
    mu_rel_stderr, phi_stderr : the errors now (NaN: not enough samples)
    converged : both block averages converged
    transient : leading snapshots set aside as transient (:func:`transient_snapshots`)
    """

    extra: int
    ended_by: str | None
    mu_rel_stderr: float
    phi_stderr: float
    converged: bool
    transient: int = 0


def transient_snapshots(measures: list[dict]) -> int:
    """Leading snapshots of ``measures`` that belong to the transient: the larger MSER
    truncation of the mu and the phi series."""
    return max(mser_truncation(np.array([m[key] for m in measures])) for key in ("mu", "phi"))


def series_errors(measures: list[dict]) -> tuple[float, float, bool]:
    """(stderr(mu) / |mu|, stderr(phi), converged) of per-snapshot measures.

    The relative error divides by mu as the summary reports it, the friction of the mean bulk
    stress, when every snapshot carries its ``stress`` [Pa]; else by the mean of the snapshots'
    mu, which differs from it by about the covariance of shear stress and pressure (~1 % at
    I = 0.5: enough to put an error just under a 2 % target by one and just over by the
    other)."""
    if len(measures) < 2:
        return math.nan, math.nan, False
    mu = block_average(np.array([m["mu"] for m in measures]))
    phi = block_average(np.array([m["phi"] for m in measures]))
    stresses = [m.get("stress") for m in measures]
    value = (float(friction_2d(np.mean(np.array(stresses, float), axis=0)))
             if all(s is not None for s in stresses) else mu.mean)
    mu_rel = mu.stderr / abs(value) if value != 0 else math.inf
    return float(mu_rel), float(phi.stderr), bool(mu.converged and phi.converged)


def sampling_decision(measures: list[dict], n_snap: int, max_snap: int,
                      target_mu: float | None, target_phi: float | None) -> SamplingDecision:
    """Stop or extend a full sampling window of ``n_snap`` snapshots (module docstring).

    ``measures``: one {"mu", "phi"} per snapshot so far; ``max_snap``: the snapshots of the
    strain cap; ``target_mu`` relative, ``target_phi`` absolute (None: no target on it). The
    errors are those of the snapshots after the transient ones; the extension asks for what
    the kept ones need.
    """
    transient = transient_snapshots(measures)
    mu_rel, phi_err, converged = series_errors(measures[transient:])
    ratios = []
    if target_mu is not None:
        ratios.append(mu_rel / target_mu)
    if target_phi is not None:
        ratios.append(phi_err / target_phi)
    worst = max(ratios) if ratios else 0.0
    if converged and worst <= 1.0:
        return SamplingDecision(0, "target", mu_rel, phi_err, converged, transient)
    if n_snap >= max_snap:
        return SamplingDecision(0, "cap", mu_rel, phi_err, converged, transient)
    kept = n_snap - transient
    wanted = kept * (worst * AIM) ** 2 if converged and math.isfinite(worst) else 0.0
    extra = max(int(math.ceil(wanted)) - kept, int(math.ceil(MIN_EXTENSION * n_snap)), 1)
    return SamplingDecision(min(extra, max_snap - n_snap), None, mu_rel, phi_err, converged,
                            transient)
