"""Scaling laws of the stress ratio, and the full fit of a results table (``fit.json``).

Paper sec. IV, after Kim & Kamrin (2020), with L = ln I:

- Kim-Kamrin  (eq. 34): ln(mu Theta^p)         = c3 L^3 + c2 L^2 + c1 L + c0,
- modified    (eq. 35): ln(mu Theta^p / phi^2) = c3 L^3 + c2 L^2 + c1 L + c0,

with p = 1/6 in the paper. Both are linear in (c3, c2, c1, c0), and stay linear with p free,
because ln mu - 2 ln phi = cubic(L) - p ln Theta; so they are fitted by weighted linear least
squares, with the statistics policy of :mod:`granmix.rheology.fits` (t intervals with n - p
degrees of freedom, residual-scaled covariance without errors, Birge inflation with them).
p is identifiable only where Theta varies at fixed I (several mixtures or geometries, as in the
paper); within one monodisperse sweep ln Theta is nearly a smooth function of L and the interval
of a free p is wide, which is the honest answer.

Errors of the fitted quantity y = ln(mu Theta^p / phi^2) by first-order propagation:
var y = (s_mu/mu)^2 + (p s_Theta/Theta)^2 + (2 s_phi/phi)^2 + (dC/dL s_I/I)^2, the last term
being the effective variance of the errors in I (iterated with the fit).
"""

from __future__ import annotations

import math

import numpy as np

from granmix.core.errors import InputError
from granmix.rheology.fits import (
    CI_LEVEL,
    MU_NAMES,
    PHI_NAMES,
    FitError,
    FitResult,
    as_data,
    as_errors,
    as_positive,
    check_count,
    finish_fit,
    fit_mu_of_I,
    fit_phi_of_I,
    parameter_entry,
)
from granmix.rheology.model import (
    KIM_KAMRIN_CUBIC,
    MODIFIED_CUBIC,
    SCALING_EXPONENT,
)

SCALING_LAWS = ("kim_kamrin", "modified")
CUBIC_NAMES = ("c3", "c2", "c1", "c0")
PAPER_CUBICS = {"kim_kamrin": KIM_KAMRIN_CUBIC, "modified": MODIFIED_CUBIC}
LAW_LABELS = {"kim_kamrin": "ln(mu Theta^p)", "modified": "ln(mu Theta^p / phi^2)"}
#: The paper judges the modified law on mu < 0.75 (Fig. 8, "works very well for mu < 0.75").
PAPER_MU_LIMIT = 0.75
_ITERATIONS = 20


def _check_law(law: str) -> None:
    if law not in SCALING_LAWS:
        raise InputError("law", law, " or ".join(repr(k) for k in SCALING_LAWS))


def cubic(L, coeffs) -> np.ndarray:
    """c3 L^3 + c2 L^2 + c1 L + c0 for coeffs = (c3, c2, c1, c0)."""
    c3, c2, c1, c0 = coeffs
    L = np.asarray(L, dtype=float)
    return ((c3 * L + c2) * L + c1) * L + c0


def scaled_stress_ratio(mu, Theta, phi=None, *, law: str = "modified",
                        p: float = SCALING_EXPONENT) -> np.ndarray:
    """mu Theta^p (Kim-Kamrin) or mu Theta^p / phi^2 (modified) [-]."""
    _check_law(law)
    y = np.asarray(mu, dtype=float) * np.asarray(Theta, dtype=float) ** p
    if law == "modified":
        if phi is None:
            raise InputError("phi", None, "solid fractions (the modified law needs phi)")
        y = y / np.asarray(phi, dtype=float) ** 2
    return y


def scaled_relative_error(mu, Theta, phi=None, *, mu_err=None, Theta_err=None, phi_err=None,
                          law: str = "modified", p: float = SCALING_EXPONENT):
    """Relative standard error of the scaled stress ratio by first-order propagation (same as
    the standard error of its logarithm), or None when no error is given."""
    terms = []
    if mu_err is not None:
        terms.append((np.asarray(mu_err, float) / np.asarray(mu, float)) ** 2)
    if Theta_err is not None:
        terms.append((p * np.asarray(Theta_err, float) / np.asarray(Theta, float)) ** 2)
    if law == "modified" and phi_err is not None:
        terms.append((2.0 * np.asarray(phi_err, float) / np.asarray(phi, float)) ** 2)
    return np.sqrt(np.sum(terms, axis=0)) if terms else None


def fit_scaling(I, mu, Theta, phi=None, *, law: str = "modified",
                p: float | None = SCALING_EXPONENT, mu_err=None, Theta_err=None, phi_err=None,
                I_err=None, inflate: bool = True) -> FitResult:
    """Fit the cubic of a scaling law (eq. 34 or 35), with p fixed (default 1/6) or free.

    Parameters
    ----------
    I, mu, Theta : array_like
        Inertial number, stress ratio and dimensionless temperature Theta = rho_s T / P [-],
        all > 0.
    phi : array_like, optional
        Solid fraction [-] (> 0), needed by ``law="modified"``.
    law : {"kim_kamrin", "modified"}
    p : float or None
        Temperature exponent; None fits it.
    mu_err, Theta_err, phi_err, I_err : array_like, optional
        Standard errors; any of them makes the fit weighted.

    Returns
    -------
    FitResult with ``c3, c2, c1, c0`` (and ``p`` when free); residuals in ln units.
    """
    _check_law(law)
    I = as_positive("I", I)
    n = I.size
    mu = as_positive("mu", mu, n)
    Theta = as_positive("Theta", Theta, n)
    phi = as_positive("phi", phi, n) if law == "modified" or phi is not None else None
    if law == "modified" and phi is None:
        raise InputError("phi", None, "solid fractions (the modified law needs phi)")
    free = p is None
    names = CUBIC_NAMES + (("p",) if free else ())
    check_count(LAW_LABELS[law], n, len(names))
    mu_err, Theta_err, I_err = (as_errors(k, v, n) for k, v in
                                (("mu_err", mu_err), ("Theta_err", Theta_err), ("I_err", I_err)))
    phi_err = as_errors("phi_err", phi_err, n) if law == "modified" else None
    if I_err is not None and all(e is None for e in (mu_err, Theta_err, phi_err)):
        raise InputError("I_err", "given alone", "I_err together with mu_err, Theta_err or "
                         "phi_err (the effective variance adds to their variance)")
    if p is not None and not math.isfinite(p):
        raise InputError("p", p, "a finite number, or None to fit it")

    L = np.log(I)
    lhs = np.log(mu) - (2.0 * np.log(phi) if law == "modified" else 0.0)
    columns = [L**3, L**2, L, np.ones(n)]
    if free:
        A, y = np.column_stack(columns + [-np.log(Theta)]), lhs
    else:
        A, y = np.column_stack(columns), lhs + p * np.log(Theta)
    weighted = any(e is not None for e in (mu_err, Theta_err, phi_err, I_err))
    p_now = SCALING_EXPONENT if free else p
    beta = None
    sigma = None
    for _ in range(_ITERATIONS if weighted else 1):
        if weighted:
            rel = scaled_relative_error(mu, Theta, phi, mu_err=mu_err, Theta_err=Theta_err,
                                        phi_err=phi_err, law=law, p=p_now)
            var = rel**2
            if I_err is not None and beta is not None:
                c3, c2, c1 = beta[:3]
                var = var + ((3 * c3 * L**2 + 2 * c2 * L + c1) * I_err / I) ** 2
            sigma = np.sqrt(var)
        w = 1.0 if sigma is None else 1.0 / sigma
        Aw = A * (w[:, None] if sigma is not None else 1.0)
        new, *_ = np.linalg.lstsq(Aw, y * w, rcond=None)
        done = beta is not None and np.allclose(new, beta, rtol=1e-10, atol=1e-13)
        beta = new
        p_now = float(beta[-1]) if free else p_now
        if done:
            break
    pinv = np.linalg.pinv(Aw)
    raw_cov = pinv @ pinv.T  # (A^T W A)^-1
    law_name = LAW_LABELS[law] + (" (p free)" if free else f" (p = {p:.6g})")
    return finish_fit(law_name, names, beta, raw_cov, y - A @ beta, sigma, method="linear",
                      inflate=inflate)


#: The bands of the paper's Fig. 8 (its red and black lines): |mu_pred / mu - 1| <= 5 %, 15 %.
FIG8_BANDS = {"within_5pct": 0.05, "within_15pct": 0.15}


def band_fractions(abs_rel_error) -> dict:
    """The fraction of points whose |mu_pred / mu - 1| lies within each of :data:`FIG8_BANDS`
    (``within_5pct``, ``within_15pct``); None values for no point."""
    e = np.asarray(abs_rel_error, float)
    return {key: (float(np.mean(e <= q)) if e.size else None) for key, q in FIG8_BANDS.items()}


def mu_prediction_stats(I, mu, Theta, phi=None, *, law: str = "modified", coeffs=None,
                        p: float = SCALING_EXPONENT, mu_max: float | None = None) -> dict:
    """How well mu predicted from (I, Theta[, phi]) by a scaling law matches the measured mu.

    mu_pred = exp(cubic(ln I)) phi^2 / Theta^p (modified, paper Fig. 8) or
    exp(cubic(ln I)) / Theta^p (Kim-Kamrin); relative error e = mu_pred / mu - 1.

    Parameters
    ----------
    coeffs : (c3, c2, c1, c0), optional
        Default: the paper's cubic of that law (eq. 34 or 35).
    mu_max : float, optional
        Keep only points with measured mu < mu_max (the paper's Fig. 8 uses 0.75).

    Returns
    -------
    dict with n, within_5pct and within_15pct (fractions of points with |e| <= 0.05, 0.15),
    median_abs_rel_error and max_abs_rel_error (None when no point is left).
    """
    _check_law(law)
    I = as_positive("I", I)
    mu = as_positive("mu", mu, I.size)
    Theta = as_positive("Theta", Theta, I.size)
    phi = as_positive("phi", phi, I.size) if law == "modified" else None
    coeffs = PAPER_CUBICS[law] if coeffs is None else tuple(as_data("coeffs", coeffs, 4))
    pred = np.exp(cubic(np.log(I), coeffs)) / Theta**p
    if law == "modified":
        pred = pred * phi**2
    keep = np.ones(I.size, bool) if mu_max is None else mu < mu_max
    err = np.abs(pred[keep] / mu[keep] - 1.0)
    if err.size == 0:
        return {"n": 0, **band_fractions(err), "median_abs_rel_error": None,
                "max_abs_rel_error": None, "mu_max": mu_max}
    return {"n": int(err.size), **band_fractions(err),
            "median_abs_rel_error": float(np.median(err)),
            "max_abs_rel_error": float(np.max(err)), "mu_max": mu_max}


# ------------------------------------------------------------------ a whole results table
def _column(table, name: str, *, required: bool = True):
    if name in table.columns:
        return table[name].to_numpy(dtype=float)
    if required:
        raise InputError("results table", f"no column {name!r}",
                         f"a column {name!r} (columns: {', '.join(map(str, table.columns))})")
    return None


def _stderr(table, name: str, notes: list[str]):
    """The ``<name>_stderr`` column when usable as weights (all finite and > 0), else None."""
    col = f"{name}_stderr"
    if col not in table.columns:
        return None
    err = table[col].to_numpy(dtype=float)
    if not np.all(np.isfinite(err) & (err > 0)):
        notes.append(f"{col} not used: it has values that are missing, zero or negative")
        return None
    return err


def _entry(result: FitResult, name: str) -> dict:
    return parameter_entry(result, name)


def _scaling_entry(result: FitResult, p_fixed: float | None) -> dict:
    out = {k: _entry(result, k) for k in CUBIC_NAMES}
    if p_fixed is None:
        out["p"] = {**_entry(result, "p"), "fixed": False}
    else:
        out["p"] = {"value": p_fixed, "ci95": None, "fixed": True}
    out["quality"] = result.quality()
    return out


def json_safe(obj):
    """Replace NaN and infinities (not JSON) by None, recursively."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [json_safe(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def fit_rheology(table, *, mu_column: str = "mu", theta_column: str = "Theta",
                 scaling: bool = True, p: float = SCALING_EXPONENT,
                 inflate: bool = True) -> dict:
    """All fits of a results table: the content of ``fit.json``.

    Parameters
    ----------
    table : pandas.DataFrame
        One row per point, with columns ``I``, ``mu`` (or ``mu_column``), ``phi`` and optionally
        ``Theta`` and the ``<name>_stderr`` columns. Standard errors are used as weights when a
        column is present and every value is finite and > 0 (the output notes when not).
    mu_column : str
        Which stress ratio to fit: ``"mu"`` (2D deviator, default), ``"mu_3d"``, ``"tau_over_P"``.
    theta_column : str
        Dimensionless temperature of the scaling laws: ``"Theta"`` (default) or another
        column, e.g. one built on the x-component of T and the y-component of stress as in
        Kim & Kamrin (paper Figs. S1-S3), when the results table provides it.
    scaling : bool
        Also fit the scaling laws (needs the ``theta_column``).
    p : float
        The fixed exponent of the scaling fits (a free-p fit is added when enough points).

    Returns
    -------
    dict (JSON ready, NaN -> None): ``mu1, mu2, I0, phic, a, gamma`` as
    ``{"value", "ci95": [lo, hi]}``; ``quality`` of the mu and phi fits; ``scaling``:
    ``{law: {"p_fixed": {...}, "p_free": {...}}}`` with ``c3, c2, c1, c0, p`` entries;
    ``mu_prediction``: :func:`mu_prediction_stats` of the modified law with the paper's
    (p = 1/6 only) and with the fitted cubic, on all points and on mu < 0.75
    (keys ``paper``, ``paper_mu_below_0.75``, ``fitted``, ``fitted_mu_below_0.75``); ``notes``.
    """
    notes: list[str] = []
    I = _column(table, "I")
    mu = _column(table, mu_column)
    phi = _column(table, "phi")
    I_err = _stderr(table, "I", notes)
    mu_err = _stderr(table, mu_column, notes)
    phi_err = _stderr(table, "phi", notes)
    # Each law is fitted on its own: what the data determine is written even when another
    # law cannot be fitted (too few points, no convergence); a failure becomes a note.
    fits = {}
    for key, law, fit, y, y_err in (("mu", "mu(I)", fit_mu_of_I, mu, mu_err),
                                    ("phi", "phi(I)", fit_phi_of_I, phi, phi_err)):
        try:
            fits[key] = fit(I, y, y_err, I_err if y_err is not None else None, inflate=inflate)
        except (FitError, InputError) as exc:
            notes.append(f"{law} not fitted: {exc}")
    out: dict = {"n_points": int(I.size), "mu_column": mu_column,
                 "I_range": [float(I.min()), float(I.max())],
                 "ci": {"level": CI_LEVEL, "method": "value +- t(0.975, n - p) stderr"},
                 "quality": {k: f.quality() for k, f in fits.items()},
                 "scaling": None, "mu_prediction": None}
    for names, key in ((MU_NAMES, "mu"), (PHI_NAMES, "phi")):
        out.update(fits[key].to_dict() if key in fits else dict.fromkeys(names))
    out["theta_column"] = theta_column
    Theta = _column(table, theta_column, required=False)
    if scaling and Theta is None:
        notes.append(f"no {theta_column} column: scaling laws not fitted")
    if scaling and Theta is not None:
        try:
            out["scaling"], out["mu_prediction"] = _scaling_fits(
                I, mu, Theta, phi, mu_err, phi_err, I_err, p, inflate, notes,
                _stderr(table, theta_column, notes))
        except (FitError, InputError) as exc:
            notes.append(f"scaling laws not fitted: {exc}")
    out["not_determined"] = not_determined(out)
    out["notes"] = notes
    return json_safe(out)


def _scaling_fits(I, mu, Theta, phi, mu_err, phi_err, I_err, p, inflate, notes, Theta_err):
    """(scaling, mu_prediction) entries of fit.json (see :func:`fit_rheology`)."""
    errs = {"mu_err": mu_err, "Theta_err": Theta_err, "phi_err": phi_err}
    errs["I_err"] = I_err if any(e is not None for e in errs.values()) else None
    scaling = {}
    for law in SCALING_LAWS:
        entry = {"p_fixed": _scaling_entry(
            fit_scaling(I, mu, Theta, phi, law=law, p=p, inflate=inflate, **errs), p)}
        if I.size > len(CUBIC_NAMES) + 1:
            entry["p_free"] = _scaling_entry(
                fit_scaling(I, mu, Theta, phi, law=law, p=None, inflate=inflate, **errs), None)
        else:
            notes.append(f"{law}: p not fitted (needs more than 5 points)")
        scaling[law] = entry
    fitted = tuple(scaling["modified"]["p_fixed"][k]["value"] for k in CUBIC_NAMES)
    cubics = [("fitted", fitted)]
    if abs(p - SCALING_EXPONENT) < 1e-12:  # the paper's cubic belongs to p = 1/6
        cubics.insert(0, ("paper", MODIFIED_CUBIC))
    prediction = {
        f"{which}{suffix}": mu_prediction_stats(I, mu, Theta, phi, law="modified",
                                                coeffs=coeffs, p=p, mu_max=mu_max)
        for which, coeffs in cubics
        for suffix, mu_max in (("", None), ("_mu_below_0.75", PAPER_MU_LIMIT))}
    return scaling, prediction


def not_determined(fit: dict) -> list[str]:
    """Dotted names of the fitted parameters of a fit.json dict whose ``determined`` is false
    (``"I0"``, ``"scaling.modified.p_fixed.c3"``)."""
    found = []

    def walk(node, path):
        if isinstance(node, dict):
            if node.get("determined") is False:
                found.append(".".join(path))
            for k, v in node.items():
                if k not in ("quality", "mu_prediction"):
                    walk(v, (*path, str(k)))

    walk({k: v for k, v in fit.items() if k != "mu_prediction"}, ())
    return found


def table_labels(table, label_column: str | None = None) -> tuple[str, np.ndarray]:
    """(column used, label of every row): ``label_column``, else ``label``, else ``mixture``
    (a column left empty is skipped), else one label ``"data"``; missing labels read "data"."""
    if label_column and label_column not in table.columns:
        raise InputError("label_column", label_column, "a column of the results table")
    for col in ([label_column] if label_column else ["label", "mixture"]):
        if col in table.columns:
            raw = table[col].to_numpy(dtype=object)
            missing = np.array([v is None or v != v or str(v).strip() == "" for v in raw])
            if label_column or not missing.all():  # an all-empty column says nothing
                return col, np.where(missing, "data", raw.astype(str)).astype(str)
    return "", np.full(len(table), "data")


def fit_by_label(table, label_column: str | None = None, **options) -> dict[str, dict]:
    """:func:`fit_rheology` of each label's rows (sweeps drawn together)."""
    _, labels = table_labels(table, label_column)
    return {lab: fit_rheology(table[labels == lab], **options)
            for lab in dict.fromkeys(labels)}
