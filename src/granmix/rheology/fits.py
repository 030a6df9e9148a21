"""Weighted fits of the paper's rheology laws with 95 % confidence intervals (docs/fits.md).

- mu(I) = mu1 + (mu2 - mu1) / (1 + I0 / I)   (paper eq. 8), with mu2 > mu1 > 0 and I0 > 0;
- phi(I) = phic - a I^gamma                  (paper eq. 9), with 0 < phic < 0.74, a > 0 and
  0 < gamma <= 10 (the upper bound only stops a runaway on data that do not follow the law);
- the straight line of a parity plot: :mod:`granmix.rheology.parity_line`.

The scaling laws (paper sec. IV) are fitted in :mod:`granmix.rheology.scaling_fits`;
:func:`fit_rheology` combines both into the content of a sweep's ``fit.json``.

Statistics (one policy for every fit here and in ``scaling_fits``)
------------------------------------------------------------------
- Weighted non-linear least squares (``scipy.optimize.curve_fit``, trust-region reflective, with
  box bounds). The bound mu2 > mu1 is kept by fitting (mu1, dmu = mu2 - mu1, I0) with all three
  > 0; the covariance of (mu1, mu2, I0) follows exactly by the linear map mu2 = mu1 + dmu.
- Without errors, the covariance is scaled by the residual variance s^2 = SSR / (n - p).
  With errors, they are taken as absolute standard deviations (``absolute_sigma=True``); when the
  scatter exceeds them (chi2 / dof > 1) the covariance is multiplied by chi2 / dof (the Birge
  ratio squared), so that a model that misfits, or block errors that are too small, do not give
  intervals narrower than the data allow (``inflate=False`` turns this off).
- CI95 = value +- t_{0.975, n-p} sqrt(C_ii): Student's t with n - p degrees of freedom. It is exact
  for a linear model with residual-scaled covariance; with absolute errors it is conservative
  (the normal quantile 1.96 would be exact if the errors were known exactly, which standard
  errors from a few blocks are not).
- Errors in I (``I_err``) enter by the effective-variance method (Orear 1982):
  sigma_eff^2 = sigma_y^2 + (dy/dI sigma_I)^2 with dy/dI from the current fit, iterated to
  convergence. It needs the y errors too. (``scipy.odr`` would do orthogonal distance regression,
  but it is deprecated in SciPy 1.17 and removed in 1.19; the effective variance gives the same
  first-order answer for the small I errors of a steady shear run.)
- Starting values from the data, not from the paper: for fixed I0 (or gamma) each law is linear in
  its other two parameters, so a weighted linear solve on a log grid of I0 (gamma) picks the
  start of lowest chi2 (variable projection); the non-linear fit then polishes it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from granmix.core.errors import GranmixError, InputError
from granmix.rheology.model import mu_of_I, phi_of_I

CI_LEVEL = 0.95
PHIC_MAX = 0.74  # [-] upper bound of phic: the densest packing of equal spheres (pi / sqrt 18)
# [-] upper bound of gamma: measured exponents are 0.5-1.2; without a bound, data that do not
# fall with I send gamma to infinity (a step beyond the data) and the fit never converges.
GAMMA_MAX = 10.0
MU_NAMES = ("mu1", "mu2", "I0")
PHI_NAMES = ("phic", "a", "gamma")
_EFFECTIVE_VARIANCE_ITERATIONS = 20
_EFFECTIVE_VARIANCE_RTOL = 1e-7  # parameter change that ends the effective-variance loop


class FitError(GranmixError, RuntimeError):
    """A fit did not converge; the message says which law and why."""


@dataclass(frozen=True, eq=False)  # eq=False: arrays inside; identity equality and hash
class FitResult:
    """Result of one least-squares fit.

    Attributes
    ----------
    law : str
        Which law was fitted (``"mu(I)"``, ``"phi(I)"``, ``"ln(mu Theta^p)"``, ...).
    names : tuple of str
        Parameter names, in the order of ``covariance``.
    params : dict
        Fitted value of each parameter.
    ci95 : dict
        (lo, hi) 95 % confidence interval of each parameter (t with ``dof`` degrees of
        freedom); (NaN, NaN) for a parameter on a bound.
    stderr : dict
        Standard error of each parameter (sqrt of the covariance diagonal).
    covariance : ndarray (p, p)
        Parameter covariance as used for the intervals (scaled, see the module docstring).
    residuals : ndarray (n,)
        data - model, in the units of the fitted quantity.
    chi2_dof : float
        sum((residual / sigma)^2) / dof with the (effective) errors; without errors sigma = 1,
        so it is the residual variance s^2 in the units of the fitted quantity squared.
    n, dof : int
        Number of points and n - p.
    weighted : bool
        Whether errors were given.
    covariance_scale : float
        Factor applied to the raw covariance (s^2 without errors, max(1, chi2/dof) with them).
    method : str
        ``"least_squares"``, ``"effective_variance"`` (errors in I too) or ``"linear"``.
    at_bound : tuple of str
        Parameters that ended on a bound, or that are undetermined because the amplitude they
        shape did (I0 when mu2 = mu1, gamma when a = 0); their interval is NaN.
    """

    law: str
    names: tuple[str, ...]
    params: dict[str, float]
    ci95: dict[str, tuple[float, float]]
    stderr: dict[str, float]
    covariance: np.ndarray
    residuals: np.ndarray
    chi2_dof: float
    n: int
    dof: int
    weighted: bool
    covariance_scale: float
    method: str
    at_bound: tuple[str, ...] = ()

    def __getitem__(self, name: str) -> float:
        return self.params[name]

    def contains(self, name: str, value: float) -> bool:
        """Whether ``value`` lies inside the 95 % interval of parameter ``name``."""
        lo, hi = self.ci95[name]
        return bool(lo <= value <= hi)

    def to_dict(self) -> dict[str, dict[str, object]]:
        """``{"mu1": {"value": .., "ci95": [lo, hi], "determined": bool}, ...}`` (JSON
        ready; see :func:`determined`)."""
        return {k: parameter_entry(self, k) for k in self.names}

    def quality(self) -> dict[str, object]:
        """Goodness of fit, JSON ready: n, dof, chi2/dof, weighting, method, bounds hit."""
        return {"law": self.law, "n": self.n, "dof": self.dof, "chi2_dof": float(self.chi2_dof),
                "weighted": self.weighted, "covariance_scale": float(self.covariance_scale),
                "method": self.method, "at_bound": list(self.at_bound)}


def determined(value: float, ci95) -> bool:
    """Whether the data determine a parameter: its 95 % interval is finite, excludes zero and
    is no wider than the value itself, hi - lo <= |value| (docs/batch.md, "Fits"). A
    parameter on a bound (NaN interval) is not determined either."""
    try:
        lo, hi = (float(c) for c in ci95)
    except (TypeError, ValueError):
        return False
    if not (math.isfinite(lo) and math.isfinite(hi) and math.isfinite(value)):
        return False
    return not (lo <= 0.0 <= hi) and hi - lo <= abs(value)


def parameter_entry(result: FitResult, name: str) -> dict[str, object]:
    """``{"value", "ci95": [lo, hi], "determined"}`` of one parameter of a fit."""
    value, ci = float(result.params[name]), [float(c) for c in result.ci95[name]]
    return {"value": value, "ci95": ci, "determined": determined(value, ci)}


# ------------------------------------------------------------------ input checks
def as_data(field: str, values, n: int | None = None) -> np.ndarray:
    """1-D float array of finite values, of length ``n`` if given, else InputError."""
    try:
        arr = np.asarray(values, dtype=float).ravel()
    except (TypeError, ValueError):
        raise InputError(field, values, "an array of numbers") from None
    if n is not None and arr.size != n:
        raise InputError(field, f"{arr.size} values", f"{n} values, one per point")
    bad = ~np.isfinite(arr)
    if np.any(bad):
        raise InputError(field, f"{arr[bad][0]} at index {int(np.flatnonzero(bad)[0])}",
                         "finite numbers")
    return arr


def as_positive(field: str, values, n: int | None = None) -> np.ndarray:
    """As :func:`as_data`, every value > 0."""
    arr = as_data(field, values, n)
    if np.any(arr <= 0):
        k = int(np.flatnonzero(arr <= 0)[0])
        raise InputError(field, f"{arr[k]} at index {k}", "numbers > 0")
    return arr


def as_errors(field: str, values, n: int) -> np.ndarray | None:
    """Standard errors (> 0, finite) or None when not given."""
    return None if values is None else as_positive(field, values, n)


def check_count(law: str, n: int, n_params: int) -> None:
    if n <= n_params:
        raise InputError(f"{law}: number of points", n,
                         f"more points than parameters (> {n_params})")


# ------------------------------------------------------------------ shared statistics
def t_quantile(dof: int, level: float = CI_LEVEL) -> float:
    """Two-sided Student t quantile t_{(1+level)/2, dof}."""
    return float(stats.t.ppf(0.5 * (1.0 + level), dof)) if dof > 0 else float("inf")


def finish_fit(law: str, names: Sequence[str], values, raw_cov, residuals, sigma, *,
               method: str, inflate: bool = True, at_bound: Sequence[str] = ()) -> FitResult:
    """Build a :class:`FitResult` from the raw covariance (J^T W J)^-1 with the module's policy.

    ``raw_cov`` is the unscaled covariance for weights 1 / sigma^2 (sigma = 1 when ``sigma`` is
    None); it is scaled by s^2 (no errors) or by max(1, chi2/dof) (errors, ``inflate``).
    """
    values = np.asarray(values, dtype=float)
    residuals = np.asarray(residuals, dtype=float)
    n, p = residuals.size, values.size
    dof = n - p
    weighted = sigma is not None
    chi2 = float(np.sum((residuals / (1.0 if sigma is None else sigma)) ** 2))
    chi2_dof = chi2 / dof
    scale = chi2_dof if not weighted else (max(1.0, chi2_dof) if inflate else 1.0)
    cov = np.asarray(raw_cov, dtype=float) * scale
    cov.setflags(write=False)
    residuals.setflags(write=False)
    se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    half = t_quantile(dof) * se
    return FitResult(
        law=law, names=tuple(names),
        params={k: float(v) for k, v in zip(names, values, strict=True)},
        # A parameter on a bound has no meaningful interval: NaN (None in fit.json).
        ci95={k: (float(v - h), float(v + h)) if k not in at_bound else (math.nan, math.nan)
              for k, v, h in zip(names, values, half, strict=True)},
        stderr={k: float(s) for k, s in zip(names, se, strict=True)},
        covariance=cov, residuals=residuals, chi2_dof=chi2_dof, n=n, dof=dof,
        weighted=weighted, covariance_scale=float(scale), method=method,
        at_bound=tuple(at_bound))


def _line_fits(G, y, w):
    """Weighted straight lines y ~ b0 + b1 g for every row g of G (shape (k, n)), in closed
    form; returns (b0, b1, chi2), each of shape (k,) (NaN where a row is degenerate)."""
    w2 = w**2
    Sw, Sy = w2.sum(), (w2 * y).sum()
    Sg, Sgg, Sgy = (G * w2).sum(1), (G**2 * w2).sum(1), (G * (w2 * y)).sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        b1 = (Sw * Sgy - Sg * Sy) / (Sw * Sgg - Sg**2)
        b0 = (Sy - b1 * Sg) / Sw
        chi2 = (w2 * (y - b0[:, None] - b1[:, None] * G) ** 2).sum(1)
    return b0, b1, chi2


def _best(chi2, ok):
    """Index of the lowest chi2 among the admissible rows, or None."""
    chi2 = np.where(ok & np.isfinite(chi2), chi2, np.inf)
    k = int(np.argmin(chi2))
    return k if np.isfinite(chi2[k]) else None


def _curve_fit(law, model, derivative, x, y, sigma_y, sigma_x, p0, bounds):
    """curve_fit with absolute errors and, when sigma_x is given, effective variance.

    Returns (beta, raw covariance, residuals, effective sigma or None, method).
    """
    sigma = sigma_y
    beta = np.asarray(p0, dtype=float)
    iterations = 1 if sigma_x is None else _EFFECTIVE_VARIANCE_ITERATIONS
    for _ in range(iterations):
        if sigma_x is not None:
            sigma = np.sqrt(sigma_y**2 + (derivative(x, *beta) * sigma_x) ** 2)
        try:
            new, cov = optimize.curve_fit(
                model, x, y, p0=beta, sigma=sigma, absolute_sigma=True, bounds=bounds,
                method="trf", x_scale="jac", ftol=1e-14, xtol=1e-14, gtol=1e-14,
                max_nfev=20000)
        except (RuntimeError, ValueError) as exc:
            raise FitError(f"{law}: least squares did not converge ({exc})") from None
        converged = np.allclose(new, beta, rtol=_EFFECTIVE_VARIANCE_RTOL, atol=0.0)
        beta = new
        if sigma_x is not None and converged:
            break
    # curve_fit with absolute_sigma=True returns (J^T W J)^-1 unscaled, W = 1/sigma^2 (or 1).
    method = "least_squares" if sigma_x is None else "effective_variance"
    return beta, cov, y - model(x, *beta), sigma, method


def _hit_bounds(names, beta, bounds, tol=1e-6):
    """Parameters within tol (absolute, and relative to the bound) of a bound: every
    parameter here is O(0.1-1), so 1e-6 of it is not a physical value but a collapse."""
    lo, hi = (np.broadcast_to(np.asarray(b, dtype=float), beta.shape) for b in bounds)
    span = tol * np.maximum(1.0, np.abs(beta))
    hit = (np.abs(beta - lo) <= span) | (np.abs(hi - beta) <= span)
    return tuple(k for k, h in zip(names, hit, strict=True) if h)


def _prepare(law, I, y, y_name, y_err, I_err, n_params):
    I = as_positive("I", I)
    y = as_data(y_name, y, I.size)
    check_count(law, I.size, n_params)
    y_err = as_errors(f"{y_name}_err", y_err, I.size)
    I_err = as_errors("I_err", I_err, I.size)
    if I_err is not None and y_err is None:
        raise InputError("I_err", "given alone", f"I_err together with {y_name}_err "
                         "(the effective variance adds the I errors to the y errors)")
    return I, y, y_err, I_err


def _with_partner(at_bound: tuple[str, ...], amplitude: str, shape: str) -> tuple[str, ...]:
    """When an amplitude collapses to its bound, the parameter that shapes it is undetermined
    (zero column of the Jacobian, zero variance from the pseudo-inverse): no interval either."""
    return at_bound + ((shape,) if amplitude in at_bound and shape not in at_bound else ())


# ------------------------------------------------------------------ mu(I)
def _mu_model(I, mu1, dmu, I0):
    return mu1 + dmu / (1.0 + I0 / I)


def _mu_slope(I, mu1, dmu, I0):
    """d mu / d I = dmu I0 / (I + I0)^2."""
    return dmu * I0 / (I + I0) ** 2


def mu_start(I, mu, mu_err=None) -> tuple[float, float, float]:
    """Starting (mu1, mu2, I0) from the data by variable projection over a log grid of I0."""
    w = np.ones_like(I) if mu_err is None else 1.0 / mu_err
    lI = np.log10(I)
    I0 = np.logspace(lI.min() - 2.0, lI.max() + 2.0, 161)
    mu1, dmu, chi2 = _line_fits(I / (I + I0[:, None]), mu, w)
    k = _best(chi2, (mu1 > 0) & (dmu > 0))
    if k is None:  # no increasing law fits: start flat and let the bounds act
        lo = max(float(np.min(mu)), 1e-3)
        return lo, lo + max(float(np.ptp(mu)), 0.1 * lo), float(np.median(I))
    mu1, dmu, I0 = mu1[k], dmu[k], I0[k]
    return float(mu1), float(mu1 + dmu), float(I0)


def fit_mu_of_I(I, mu, mu_err=None, I_err=None, p0=None, *, inflate: bool = True) -> FitResult:
    """Fit mu(I) = mu1 + (mu2 - mu1) / (1 + I0 / I) (paper eq. 8).

    Parameters
    ----------
    I : array_like
        Inertial numbers [-], > 0.
    mu : array_like
        Stress ratios [-].
    mu_err, I_err : array_like, optional
        Standard errors of mu and I [-]; I_err only with mu_err (effective variance).
    p0 : (mu1, mu2, I0), optional
        Starting values; default: from the data (see the module docstring).
    inflate : bool
        With errors, scale the covariance by chi2/dof when that exceeds 1.

    Returns
    -------
    FitResult with parameters ``mu1``, ``mu2``, ``I0`` (mu2 > mu1 > 0, I0 > 0).
    """
    I, mu, mu_err, I_err = _prepare("mu(I)", I, mu, "mu", mu_err, I_err, 3)
    mu1, mu2, I0 = mu_start(I, mu, mu_err) if p0 is None else map(float, p0)
    if not (mu2 > mu1 > 0 and I0 > 0):
        raise InputError("p0", (mu1, mu2, I0), "mu2 > mu1 > 0 and I0 > 0")
    bounds = ([0.0, 0.0, 0.0], [np.inf, np.inf, np.inf])
    beta, cov, res, sigma, method = _curve_fit("mu(I)", _mu_model, _mu_slope, I, mu, mu_err,
                                               I_err, (mu1, mu2 - mu1, I0), bounds)
    J = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 1.0]])  # (mu1,dmu,I0)->(mu1,mu2,I0)
    values = J @ beta
    at_bound = tuple({"dmu": "mu2"}.get(k, k)
                     for k in _hit_bounds(("mu1", "dmu", "I0"), beta, bounds))
    at_bound = _with_partner(at_bound, "mu2", "I0")
    return finish_fit("mu(I)", MU_NAMES, values, J @ cov @ J.T, res, sigma, method=method,
                      inflate=inflate, at_bound=at_bound)


# ------------------------------------------------------------------ phi(I)
def _phi_slope(I, phic, a, gamma):
    """d phi / d I = -a gamma I^(gamma - 1)."""
    return -a * gamma * I ** (gamma - 1.0)


def phi_start(I, phi, phi_err=None) -> tuple[float, float, float]:
    """Starting (phic, a, gamma) from the data by variable projection over a grid of gamma."""
    w = np.ones_like(I) if phi_err is None else 1.0 / phi_err
    gamma = np.linspace(0.05, 3.0, 119)
    phic, minus_a, chi2 = _line_fits(I ** gamma[:, None], phi, w)
    k = _best(chi2, (phic > 0) & (phic < PHIC_MAX) & (minus_a < 0))
    if k is None:
        phic = min(max(float(np.max(phi)), 0.05), 0.7)
        return phic, 0.1, 1.0
    phic, a, gamma = phic[k], -minus_a[k], gamma[k]
    return float(phic), float(a), float(gamma)


def fit_phi_of_I(I, phi, phi_err=None, I_err=None, p0=None, *,
                 inflate: bool = True) -> FitResult:
    """Fit phi(I) = phic - a I^gamma (paper eq. 9).

    Parameters
    ----------
    I : array_like
        Inertial numbers [-], > 0.
    phi : array_like
        Solid fractions [-].
    phi_err, I_err : array_like, optional
        Standard errors of phi and I [-]; I_err only with phi_err (effective variance).
    p0 : (phic, a, gamma), optional
        Starting values; default: from the data.
    inflate : bool
        With errors, scale the covariance by chi2/dof when that exceeds 1.

    Returns
    -------
    FitResult with parameters ``phic`` (0 < phic < 0.74), ``a`` > 0 and
    0 < ``gamma`` <= 10 (a bound that only data without a phi(I) law reach: see
    ``at_bound``).
    """
    I, phi, phi_err, I_err = _prepare("phi(I)", I, phi, "phi", phi_err, I_err, 3)
    start = phi_start(I, phi, phi_err) if p0 is None else tuple(map(float, p0))
    if not (0 < start[0] < PHIC_MAX and start[1] > 0 and 0 < start[2] < GAMMA_MAX):
        raise InputError("p0", start,
                         f"0 < phic < {PHIC_MAX}, a > 0, 0 < gamma < {GAMMA_MAX}")
    bounds = ([0.0, 0.0, 0.0], [PHIC_MAX, np.inf, GAMMA_MAX])
    beta, cov, res, sigma, method = _curve_fit("phi(I)", phi_of_I, _phi_slope, I, phi, phi_err,
                                               I_err, start, bounds)
    return finish_fit("phi(I)", PHI_NAMES, beta, cov, res, sigma, method=method,
                      inflate=inflate, at_bound=_with_partner(
                          _hit_bounds(PHI_NAMES, beta, bounds), "a", "gamma"))


def law_curve(result: FitResult) -> Callable[[np.ndarray], np.ndarray]:
    """The fitted curve y(I) of a mu(I) or phi(I) result."""
    p = result.params
    if result.law == "mu(I)":
        return lambda I: mu_of_I(I, p["mu1"], p["mu2"], p["I0"])
    if result.law == "phi(I)":
        return lambda I: phi_of_I(I, p["phic"], p["a"], p["gamma"])
    raise InputError("result.law", result.law, "'mu(I)' or 'phi(I)'")


def fit_rheology(table, **options) -> dict:
    """The full ``fit.json`` content of a results table: see
    :func:`granmix.rheology.scaling_fits.fit_rheology` (it lives there because it combines
    these fits with the scaling fits, which build on this module)."""
    from granmix.rheology.scaling_fits import fit_rheology as fit_table

    return fit_table(table, **options)
