"""Doubtful runs of a results table (docs/batch.md, "Warnings"): what makes a point suspect.

A point is flagged when

- its run never passed the steady-state test (``steady`` is false: the transient hit
  ``max_transient_strain`` and sampling started anyway);
- its measured (coarse-grained) inertial number is more than ``I_TOLERANCE`` (20 %) away from
  the target the run was driven at, |I - I_target| / I_target > 0.2 (the plate gap, hence the
  shear rate, drifted, or the flow localised);
- the mean normal stress on the top plate missed the imposed pressure by more than
  ``PRESSURE_TOLERANCE`` (1 %) over the sampling window (the servo had not settled);
- it sampled to a target error and reached its strain cap first (``sampling_ended_by`` is
  ``"cap"``: its error bars are larger than asked for);
- its time-averaged bulk velocity profile is not one straight line: ``profile_r2`` (R^2 of
  the line through the analysed bins, simple shear and Lees-Edwards runs) below
  ``LINEAR_PROFILE_R2`` = 0.98. The 156 Lees-Edwards runs of the reduced campaign measure
  0.987-0.99998 (its one-size runs >= 0.996); 6 x 6 D43 wall cells below I ~ 0.05 measure
  0.54-0.986, their shear localised near one plate or both over a creeping centre: such a point
  is an average over inertial numbers 10-50x apart, not a state of homogeneous shear
  (docs/cells.md#wall-cell-against-lees-edwards);
- its analysed bulk is ordered: the mean averaged bond order ``q6_bar`` of its grains
  (granmix.cg.order) exceeds ``ORDERED_Q6`` = 0.23. Amorphous sheared beds of one size measure
  0.202-0.218 (standard deviation 0.003 over the 132 one-size Lees-Edwards runs of the reduced
  campaign, I = 3e-3 to 0.5), size mixtures 0.151-0.183; a bed that has formed close-packed
  layers is weaker and denser than the rheology it is meant to sample
  (docs/cells.md#ordering-next-to-the-plates).

Flagged points are shown in the sweep summary, drawn hollow in the figures and left out of the
fits unless asked for (``granmix fit --include-unsteady``).

Apart from the warnings, :func:`short_error_bars` names the measures whose error bar comes from
fewer than ``RELIABLE_EFFECTIVE_SAMPLES`` (10) effective samples (``mu_effective_samples``,
``phi_effective_samples`` of the results table): the block estimator's intervals hold from
about 20 correlation times, 10 effective samples, and below that the error is an underestimate
(docs/measures.md#errors). Such a point's value is as good as any; only its error bar is short,
so it stays in the fits and the sweep summary counts it.
"""

from __future__ import annotations

import math

I_TOLERANCE = 0.20  # [-] relative distance of measured I from its target
PRESSURE_TOLERANCE = 0.01  # [-] relative error of the plate's normal stress
ORDERED_Q6 = 0.23  # [-] bulk mean q6-bar above which the bed counts as ordered
LINEAR_PROFILE_R2 = 0.98  # [-] R^2 of the bulk velocity profile's line below which it is not
RELIABLE_EFFECTIVE_SAMPLES = 10.0  # [-] effective samples from which a block error holds


def _number(value) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def reported_unsteady(value) -> bool:
    """Whether a run's ``steady`` entry says it never reached steady state: False, 0 or the
    text "false" (a table read back from CSV); None or NaN (not recorded) does not."""
    return value is False or value == 0 or str(value).lower() == "false"


def run_warnings(row) -> list[str]:
    """The warnings of one results row (a dict or a pandas row); empty when the point is fine."""
    get = row.get
    out = []
    if reported_unsteady(get("steady")):
        out.append("not steady")
    I, target = _number(get("I")), _number(get("target_inertial_number"))
    if I is not None and target:
        off = abs(I - target) / target
        if off > I_TOLERANCE:
            out.append(f"I {I:.3g} is {off:.0%} from its target {target:.3g}")
    perr = _number(get("pressure_error"))
    if perr is not None and perr > PRESSURE_TOLERANCE:
        out.append(f"pressure error {perr:.1%} > {PRESSURE_TOLERANCE:.0%}")
    if get("sampling_ended_by") == "cap":
        out.append("sampling reached max_window_strain before the target errors")
    r2 = _number(get("profile_r2"))
    if r2 is not None and r2 < LINEAR_PROFILE_R2:
        out.append(f"velocity profile not linear: R^2 {r2:.3f} < {LINEAR_PROFILE_R2} "
                   "(shear localised)")
    q6 = _number(get("q6_bar"))
    if q6 is not None and q6 > ORDERED_Q6:
        out.append(f"bulk ordered: q6_bar {q6:.3f} > {ORDERED_Q6} (amorphous: ~0.21)")
    return out


def short_error_bars(row) -> list[str]:
    """The measures (``mu``, ``phi``) of one results row whose error comes from fewer than
    RELIABLE_EFFECTIVE_SAMPLES effective samples; rows without the columns name none."""
    out = []
    for key in ("mu", "phi"):
        n_eff = _number(row.get(f"{key}_effective_samples"))
        if n_eff is not None and n_eff < RELIABLE_EFFECTIVE_SAMPLES:
            out.append(key)
    return out


def flagged(table):
    """Boolean numpy array: which rows of a results table have warnings."""
    import numpy as np

    return np.array([bool(run_warnings(row)) for _, row in table.iterrows()], dtype=bool)
