"""Do the points of one sweep lie on another sweep's mu(I), phi(I) curves?
(docs/batch.md#comparing-two-sweeps)

The *reference* sweep's points are fitted with eqs. 8-9 (:func:`granmix.rheology.fits.fit_mu_of_I`,
:func:`~granmix.rheology.fits.fit_phi_of_I`, errors weighted, the covariance scaled by the
fit's Birge factor). Each point k of the *compared* sweep is then set against the curve at its
own measured inertial number I_k, with the combined error

    z_k = (y_k - f(I_k)) / sqrt(b s_k^2 + g_k^T C g_k)

where s_k is the point's standard error (with the error of its I carried through the curve's
slope, s_k^2 = s_y^2 + (f'(I_k) s_I)^2, the effective variance the fits use), b the reference
fit's Birge factor (its chi2/dof when
above 1: the scatter the reference points show beyond their errors is assumed of the compared
points too), C the curve's parameter covariance and g_k the curve's gradient in its parameters
at I_k (:func:`granmix.rheology.calibration_fits.agreement`). The two sweeps *agree* in a
measure when every |z_k| <= ``Z_AGREE`` (2: 95 % two-sided for one point), and the chi2 of all
points (dof = their number) is reported with its p-value beside it.

The comparison is at the measured I, not at the target: a wall cell whose bulk lands 10 % below
its target is still compared on the curve, where its point lies.

When both tables have Theta (with errors), a third measure, ``scaled``, does the same for
ln(mu Theta^(1/6) / phi^2) against the reference's fitted eq. 35 cubic in ln I
(:func:`granmix.rheology.scaling_fits.fit_scaling`): whether the compared points follow the
reference's mu(I, Theta, phi) even where their mu(I) does not, the paper's claim for flows
whose temperature is not the local one (docs/batch.md#comparing-two-sweeps).
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from granmix.core.errors import InputError
from granmix.rheology.calibration_fits import chi2_test, effective_sigma, residual_covariance
from granmix.rheology.fits import FitError, fit_mu_of_I, fit_phi_of_I
from granmix.rheology.model import mu_of_I, phi_of_I
from granmix.rheology.scaling_fits import (
    cubic,
    fit_scaling,
    scaled_relative_error,
    scaled_stress_ratio,
)

Z_AGREE = 2.0
_CURVES = {"mu": (fit_mu_of_I, mu_of_I), "phi": (fit_phi_of_I, phi_of_I)}


def _column(table: pd.DataFrame, name: str, what: str) -> np.ndarray:
    if name not in table.columns:
        raise InputError(f"{what} results table", f"no column {name!r}",
                         "a sweep's results table (granmix sweep)")
    return pd.to_numeric(table[name], errors="coerce").to_numpy(float)


def _usable(table: pd.DataFrame, what: str) -> pd.DataFrame:
    keep = np.ones(len(table), bool)
    for name in ("I", "mu", "phi", "mu_stderr", "phi_stderr"):
        v = _column(table, name, what)
        keep &= np.isfinite(v) & (v > 0)
    return table[keep].reset_index(drop=True)


def curve_agreement(points: pd.DataFrame, reference: pd.DataFrame) -> dict:
    """The points of ``points`` against the curves fitted to ``reference`` (module docstring).

    Both are results tables (columns I, mu, phi with ``_stderr``; ``job`` optional). Returns
    ``{"mu": {...}, "phi": {...}, "points": [...]}``: per measure the reference fit's
    parameters, the chi2 test (n, chi2, p_value, max_abs_z, mean_residual) and ``agree``;
    per point its job, I, the measured and curve values and z of each measure."""
    pts = _usable(points, "compared")
    ref = _usable(reference, "reference")
    if len(pts) == 0:
        raise InputError("compared sweep", "no run with finite I, mu, phi and their errors",
                         "at least one")
    I = pts["I"].to_numpy(float)
    out: dict = {"z_agree": Z_AGREE, "n_reference": len(ref), "n_points": len(pts)}
    rows = [{"job": str(pts["job"].iloc[k]) if "job" in pts.columns else str(k),
             "I": float(I[k])} for k in range(len(pts))]
    # effective variance, as the fits weigh their points (an unknown I error counts 0)
    I_err = np.nan_to_num(pts["I_stderr"].to_numpy(float)) if "I_stderr" in pts.columns else None
    for name, (fitter, curve) in _CURVES.items():
        try:
            fit = fitter(ref["I"].to_numpy(float), ref[name].to_numpy(float),
                         ref[f"{name}_stderr"].to_numpy(float),
                         ref["I_stderr"].to_numpy(float) if "I_stderr" in ref.columns else None)
        except (FitError, ValueError) as exc:
            raise InputError("reference sweep", f"its {name}(I) cannot be fitted ({exc})",
                             "a sweep of at least 4 state points over a range of I") from None
        y = pts[name].to_numpy(float)
        err = effective_sigma(lambda th, x, c=curve: c(x, *th), _params(fit), I,
                              pts[f"{name}_stderr"].to_numpy(float), I_err)
        out[name], z, predicted = _judged(y, err, lambda th, x, c=curve: c(x, *th), I, fit,
                                          fit.covariance_scale if fit.weighted else 1.0)
        for k, row in enumerate(rows):
            row[name] = float(y[k])
            row[f"{name}_stderr"] = float(err[k])
            row[f"{name}_reference"] = float(predicted[k])
            row[f"{name}_z"] = float(z[k])
    if all(c in t.columns for t in (pts, ref) for c in ("Theta", "Theta_stderr")):
        scaled = _scaled_agreement(pts, ref, I_err)
        if scaled is not None:
            test, z, y, predicted = scaled
            out["scaled"] = test
            for k, row in enumerate(rows):
                row.update(scaled=float(y[k]), scaled_reference=float(predicted[k]),
                           scaled_z=float(z[k]))
    out["points"] = rows
    return out


def _scaled_log(table: pd.DataFrame):
    """ln(mu Theta^p / phi^2) of a table's rows and its standard error (first order)."""
    mu, Theta, phi = (table[c].to_numpy(float) for c in ("mu", "Theta", "phi"))
    y = np.log(scaled_stress_ratio(mu, Theta, phi))
    err = scaled_relative_error(mu, Theta, phi, mu_err=table["mu_stderr"].to_numpy(float),
                                Theta_err=table["Theta_stderr"].to_numpy(float),
                                phi_err=table["phi_stderr"].to_numpy(float))
    return y, err


def _params(fit) -> np.ndarray:
    return np.array([fit.params[k] for k in fit.names])


def _judged(y, err, model, I, fit, scale: float):
    """(test, z, curve) of points y +- err against ``model(theta, I)`` at the reference fit's
    coefficients and covariance, the point variances times ``scale`` (module docstring)."""
    r, V = residual_covariance(y, err, lambda th: model(th, I), _params(fit), fit.covariance,
                               error_scale=scale)
    z = r / np.sqrt(np.diag(V))
    test = {"reference_fit": {k: float(fit.params[k]) for k in fit.names},
            "birge_factor": float(scale), **chi2_test(r, V),
            "agree": bool(np.all(np.abs(z) <= Z_AGREE))}
    return test, z, y - r


def _scaled_agreement(pts: pd.DataFrame, ref: pd.DataFrame, I_err):
    """(test, z, y, curve) of the ``scaled`` measure (module docstring); None when Theta is
    not usable in either table or the reference's cubic cannot be fitted. ``I_err``: the
    compared points' I errors (None: none)."""
    ok_p = np.isfinite(pts["Theta"].to_numpy(float)) & (pts["Theta"].to_numpy(float) > 0)
    ok_r = np.isfinite(ref["Theta"].to_numpy(float)) & (ref["Theta"].to_numpy(float) > 0)
    if not ok_p.all() or ok_r.sum() < 5:
        return None
    ref = ref[ok_r]
    I_ref_err = ref["I_stderr"].to_numpy(float) if "I_stderr" in ref.columns else None
    try:
        fit = fit_scaling(ref["I"].to_numpy(float), ref["mu"].to_numpy(float),
                          ref["Theta"].to_numpy(float), ref["phi"].to_numpy(float),
                          mu_err=ref["mu_stderr"].to_numpy(float),
                          Theta_err=ref["Theta_stderr"].to_numpy(float),
                          phi_err=ref["phi_stderr"].to_numpy(float), I_err=I_ref_err)
    except (FitError, ValueError, InputError):
        return None
    I = pts["I"].to_numpy(float)
    y, err = _scaled_log(pts)

    def model(th, x):
        return cubic(np.log(x), th)
    err = effective_sigma(model, _params(fit), I, err, I_err)
    # the fit's covariance already carries its Birge factor; the points' variances get it too
    test, z, predicted = _judged(y, err, model, I, fit, fit.covariance_scale)
    return test, z, y, predicted


def agreement_table(result: dict) -> list[str]:
    """Markdown: one row per compared point, then the verdict per measure."""
    lines = ["| job | I | mu | mu (reference curve) | z | phi | phi (reference curve) | z |",
             "|---|---|---|---|---|---|---|---|"]
    for r in result["points"]:
        lines.append(f"| {r['job']} | {r['I']:.4g} | {r['mu']:.4f} +- {r['mu_stderr']:.4f} | "
                     f"{r['mu_reference']:.4f} | {r['mu_z']:+.1f} | {r['phi']:.4f} +- "
                     f"{r['phi_stderr']:.4f} | {r['phi_reference']:.4f} | {r['phi_z']:+.1f} |")
    if "scaled" in result:
        lines += ["", "| job | I | ln(mu Theta^1/6 / phi^2) | reference cubic (eq. 35) | z |",
                  "|---|---|---|---|---|"]
        lines += [f"| {r['job']} | {r['I']:.4g} | {r['scaled']:+.4f} | "
                  f"{r['scaled_reference']:+.4f} | {r['scaled_z']:+.1f} |"
                  for r in result["points"]]
    lines.append("")
    for name in [n for n in ("mu", "phi", "scaled") if n in result]:
        t = result[name]
        lines.append(f"- {name}: {'agree' if t['agree'] else 'do not agree'} (every |z| <= "
                     f"{result['z_agree']:g}: max |z| {t['max_abs_z']:.1f}); chi2 "
                     f"{t['chi2']:.1f} over {t['n']} points, p = {t['p_value']:.2g}, mean "
                     f"residual {t['mean_residual']:+.4f}")
    return lines
