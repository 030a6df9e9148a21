"""Replicas: independent realisations of one state point combined into one point
(docs/calibration.md#replicas).

A sweep may run a state point more than once from independent packings (``[sweep] replicas``,
seeds seed, seed + 1, ...). The campaign table keeps a row per run; a calibration takes one
point per state point, because the realisations of one point measure the same quantity and
their disagreement is information about the error, not a second point of the law.

For a measure x with realisations x_i and block-averaged standard errors s_i, i = 1..n:

    x      = (1/n) sum_i x_i                                  (equal weights: equal windows)
    s_stat = sqrt(sum_i s_i^2) / n                            (the errors, propagated)
    chi2   = sum_i (x_i - x)^2 / s_i^2
    s      = s_stat * sqrt(max(1, chi2 / (n - 1)))            (scaled when they disagree)

The last line is the Birge ratio (the Particle Data Group's scale factor): when the
realisations scatter more than their errors say (a small box is one packing among many), the
error of the mean grows to what the scatter shows; when they agree it stays the propagated one.
Equal weights rather than inverse-variance ones, because with a few dozen blocks the s_i are
themselves uncertain by ~20 %, and weighting by them would favour the realisation whose error
happened to come out small.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from granmix.rheology.quality import reported_unsteady

#: Measures combined, each with its ``<name>_stderr`` column when present.
COMBINED = ("mu", "mu_3d", "tau_over_P", "P", "phi", "I", "Theta", "T", "gammadot")
#: Columns averaged without an error (run diagnostics that have one value per run).
AVERAGED = ("pressure_error", "steady_time", "particle_steps_per_second")
#: Columns summed: what the point sampled [strain] and cost [s] over all its realisations.
SUMMED = ("sampling_strain", "wall_time")


def combine(values, stderrs) -> tuple[float, float]:
    """(mean, standard error) of one measure's realisations (module docstring).

    Non-finite values are left out; with no error given (NaN) the error is the standard error
    of the mean of the values (NaN for one value)."""
    x = np.asarray(values, float)
    s = np.asarray(stderrs, float)
    keep = np.isfinite(x)
    x, s = x[keep], s[keep]
    n = len(x)
    if n == 0:
        return float("nan"), float("nan")
    mean = float(x.mean())
    if n == 1:
        return mean, float(s[0])
    if not np.all(np.isfinite(s) & (s > 0)):
        return mean, float(x.std(ddof=1) / np.sqrt(n))
    chi2 = float(np.sum((x - mean) ** 2 / s**2))
    return mean, float(np.sqrt(np.sum(s**2)) / n * np.sqrt(max(1.0, chi2 / (n - 1))))


def _state_point(table: pd.DataFrame) -> pd.Series:
    """A key naming each row's state point within its sweep: the target inertial number, or
    the top speed for a sweep driven by speed."""
    key = pd.Series([""] * len(table), index=table.index, dtype=object)
    for col, tag in (("top_speed", "V"), ("target_inertial_number", "I")):
        if col in table.columns:
            v = pd.to_numeric(table[col], errors="coerce")
            have = v.notna()
            key[have] = [f"{tag}{x:.12g}" for x in v[have]]
    missing = key == ""
    key[missing] = [f"row{k}" for k in np.flatnonzero(missing.to_numpy())]  # its own point
    return key


def combine_replicas(table: pd.DataFrame) -> pd.DataFrame:
    """One row per (sweep, state point): the realisations of a point combined (module
    docstring), in the order the points first appear.

    Other columns are the first realisation's, but ``job`` (the jobs joined by ``+``),
    ``seed`` (the seeds joined by ``+``), ``steady`` (false when a realisation reports it
    was not steady, :func:`granmix.rheology.quality.reported_unsteady`), ``warnings`` (each distinct
    one once), the run diagnostics in ``AVERAGED`` (their mean) and the cost columns in
    ``SUMMED`` (their sum). A new column ``replicas``
    counts the realisations. A table without repeated points comes back unchanged but for
    that column."""
    if "sweep" not in table.columns or len(table) == 0:
        return table
    out = []
    for _, part in table.groupby([table["sweep"].astype(str), _state_point(table)],
                                 sort=False):
        merged = part.iloc[0].to_dict()
        merged["replicas"] = len(part)
        if len(part) > 1:
            for name in COMBINED:
                if name not in part.columns:
                    continue
                err = (part[f"{name}_stderr"] if f"{name}_stderr" in part.columns
                       else [np.nan] * len(part))
                value, stderr = combine(pd.to_numeric(part[name], errors="coerce"),
                                        pd.to_numeric(pd.Series(err), errors="coerce"))
                merged[name] = value
                if f"{name}_stderr" in part.columns:
                    merged[f"{name}_stderr"] = stderr
            for name in AVERAGED:
                if name in part.columns:
                    merged[name] = float(pd.to_numeric(part[name], errors="coerce").mean())
            for name in SUMMED:  # NaN, not 0, when no realisation recorded it
                if name in part.columns:
                    merged[name] = float(pd.to_numeric(part[name], errors="coerce")
                                         .sum(min_count=1))
            for name in ("job", "seed"):
                if name in part.columns:
                    merged[name] = "+".join(str(v) for v in part[name])
            if "steady" in part.columns:
                merged["steady"] = not any(reported_unsteady(v) for v in part["steady"])
            if "warnings" in part.columns:
                seen = [w for v in part["warnings"] if isinstance(v, str)
                        for w in v.split("; ") if w]
                merged["warnings"] = "; ".join(dict.fromkeys(seen))
        out.append(merged)
    return pd.DataFrame(out, columns=[*table.columns,
                                      *(["replicas"] if "replicas" not in table.columns
                                        else [])])
