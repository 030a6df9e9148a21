"""Statistics shared by the laws of a calibration: joint fits over many sweeps, and agreement
tests of data against a fitted prediction.

Joint fit: the coefficients theta of a law (e.g. the friction law's A, B, k) enter the per-run
parameters of mu(I) or phi(I) of every sweep at once, and theta is fitted to all the runs'
points together by weighted non-linear least squares, with the intervals policy of
:mod:`granmix.rheology.fits` (absolute errors, Birge inflation when chi2/dof > 1, Student t
with n - p degrees of freedom). Errors in I enter by the effective variance, once, with the
slope of the starting model (the I errors of a steady run are small: one pass is enough).

Agreement test: do points (I_k, y_k +- s_k) lie on a prediction f(I; theta_hat) whose
coefficients carry the covariance C? Under that hypothesis r = y - f is Gaussian with covariance
V = diag(s^2) + G C G^T (G = df/dtheta; the second term correlates the points: they share
theta_hat), so chi2 = r^T V^-1 r follows chi-squared with n degrees of freedom and
p = P(chi2_n > chi2). The point errors are multiplied by the Birge factor of the fit that made
theta_hat (max(1, chi2/dof)): data are judged with the scatter the reference data showed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np
from scipy import optimize, stats

from granmix.rheology.fits import FitError, FitResult, finish_fit, t_quantile

_STEP = 1e-6  # relative finite-difference step of the Jacobians [-]


def numeric_jacobian(f: Callable[[np.ndarray], np.ndarray], theta) -> np.ndarray:
    """df/dtheta (n, p) by central differences."""
    theta = np.asarray(theta, dtype=float)
    cols = []
    for j in range(theta.size):
        h = _STEP * max(1.0, abs(theta[j]))
        up, down = theta.copy(), theta.copy()
        up[j] += h
        down[j] -= h
        cols.append((f(up) - f(down)) / (2.0 * h))
    return np.column_stack(cols)


def effective_sigma(model: Callable, theta0, I, y_err, I_err):
    """sqrt(s_y^2 + (dy/dI s_I)^2) with the slope of ``model(theta0, I)``; s_y alone without
    I errors, None without y errors."""
    if y_err is None:
        return None
    if I_err is None:
        return y_err
    h = 1e-5
    slope = (model(theta0, I * (1 + h)) - model(theta0, I * (1 - h))) / (2 * h * I)
    return np.sqrt(y_err**2 + (slope * I_err) ** 2)


def joint_fit(law: str, names, model: Callable, I, y, sigma, theta0, *,
              inflate: bool = True) -> FitResult:
    """Fit ``model(theta, I) -> y`` (one value per point) to every point at once.

    Parameters
    ----------
    law : str
        Name of the fitted law (for messages and ``FitResult.law``).
    names : sequence of str
        Names of the coefficients theta.
    model : callable
        model(theta, I) -> predicted y at every point (the per-sweep parameters are built
        inside from theta and each point's sweep descriptors).
    sigma : ndarray or None
        Standard errors of y (absolute), or None (residual-scaled covariance).
    theta0 : array_like
        Starting values (from per-sweep fits: see :mod:`granmix.rheology.calibration_laws`).
    """
    I = np.asarray(I, dtype=float)
    y = np.asarray(y, dtype=float)

    def residual(theta):
        r = y - model(theta, I)
        return r if sigma is None else r / sigma

    with np.errstate(all="ignore"):
        try:
            sol = optimize.least_squares(residual, np.asarray(theta0, dtype=float),
                                         method="lm", x_scale="jac", ftol=1e-13, xtol=1e-13,
                                         gtol=1e-13, max_nfev=20000)
        except (ValueError, np.linalg.LinAlgError) as exc:
            raise FitError(f"{law}: least squares did not converge ({exc})") from None
    if not sol.success or not np.all(np.isfinite(sol.x)):
        raise FitError(f"{law}: least squares did not converge ({sol.message})")
    J = sol.jac
    raw_cov = np.linalg.pinv(J.T @ J)
    return finish_fit(law, names, sol.x, raw_cov, y - model(sol.x, I), sigma,
                      method="joint_least_squares", inflate=inflate)


def with_added_covariance(result: FitResult, extra: np.ndarray) -> FitResult:
    """The same fit with ``extra`` added to its (already scaled) covariance and the intervals
    recomputed: the error of coefficients measured relative to a reference that was itself
    fitted (the size corrections' C1, D1 relative to the monodisperse parameters)."""
    cov = np.asarray(result.covariance) + np.asarray(extra, dtype=float)
    cov.setflags(write=False)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    half = t_quantile(result.dof) * se
    values = [result.params[k] for k in result.names]
    return replace(
        result, covariance=cov,
        stderr={k: float(s) for k, s in zip(result.names, se, strict=True)},
        ci95={k: (float(v - h), float(v + h)) if k not in result.at_bound else (math.nan,) * 2
              for k, v, h in zip(result.names, values, half, strict=True)})


def residual_covariance(y, y_err, predict: Callable[[np.ndarray], np.ndarray], theta, cov, *,
                        error_scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(r, V): the residuals r = y - predict(theta) and their covariance
    V = error_scale diag(y_err^2) + G cov G^T, G = d predict / d theta (module docstring)."""
    theta = np.asarray(theta, dtype=float)
    r = np.asarray(y, dtype=float) - predict(theta)
    G = numeric_jacobian(predict, theta)
    V = np.diag(error_scale * np.asarray(y_err, dtype=float) ** 2) + G @ np.asarray(cov) @ G.T
    return r, V


def agreement(y, y_err, predict: Callable[[np.ndarray], np.ndarray], theta, cov, *,
              error_scale: float = 1.0) -> dict:
    """chi2 test of points against a prediction with uncertain coefficients (module docstring).

    Parameters
    ----------
    y, y_err : ndarray (n,)
        Data and their standard errors (y_err None: the test needs errors; returns None).
    predict : callable
        predict(theta) -> prediction at each point.
    theta, cov : coefficients and their covariance.
    error_scale : float
        Variance factor applied to y_err^2 (the Birge factor of the reference fit).

    Returns
    -------
    dict: n, chi2, dof, chi2_dof, p_value, max_abs_z (largest |r_k| / sqrt(V_kk)),
    mean_residual (data - prediction, units of y).
    """
    if y_err is None:
        return None
    return chi2_test(*residual_covariance(y, y_err, predict, theta, cov,
                                          error_scale=error_scale))


def chi2_test(r: np.ndarray, V: np.ndarray) -> dict:
    """The agreement test of residuals r with covariance V (:func:`agreement`'s dict)."""
    chi2 = float(r @ np.linalg.solve(V, r))
    n = r.size
    return {"n": int(n), "chi2": chi2, "dof": int(n), "chi2_dof": chi2 / n,
            "p_value": float(stats.chi2.sf(chi2, n)),
            "max_abs_z": float(np.max(np.abs(r) / np.sqrt(np.diag(V)))),
            "mean_residual": float(np.mean(r))}
