"""Each law of the paper re-derived from the sweeps of a campaign (docs/calibration.md).

One function per law; each takes the campaign's columns (:func:`columns`), its sweeps
(:mod:`calibration_table`) and what the earlier laws gave, and returns a :class:`LawResult`:
``calibrated`` (coefficients with 95 % intervals), ``tested`` (a test statistic, no
coefficients), or ``missing`` (which sweeps the law needs and the campaign lacks). The
friction law and its mixing rule (eqs. 16-27) are in :mod:`calibration_friction`; this module
holds the shared pieces, the monodisperse law, the density collapse and the size corrections.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from granmix.rheology.calibration_fits import (
    agreement,
    chi2_test,
    effective_sigma,
    joint_fit,
    numeric_jacobian,
    with_added_covariance,
)
from granmix.rheology.calibration_table import SweepInfo
from granmix.rheology.fits import (
    FitError,
    FitResult,
    fit_mu_of_I,
    fit_phi_of_I,
    mu_start,
    phi_start,
)
from granmix.rheology.model import mu_of_I, phi_of_I

MU_FORMS = ("mu1_A", "mu1_B", "mu1_k", "mu2", "I0_A", "I0_B")
PHI_FORMS = ("phic_A", "phic_B", "phic_k", "a", "gamma_A", "gamma_B")
SIZE_TERMS = {"mu1": "C", "mu2": "C", "I0": "C", "phic": "D", "a": "D", "gamma": "D"}
_CLOSE = 1e-9


@dataclass
class LawResult:
    """One law of a calibration (see the module docstring for ``status``)."""

    law: str
    equations: str
    status: str
    sweeps: tuple[str, ...] = ()
    missing: str = ""
    fits: dict[str, FitResult] = field(default_factory=dict)
    tests: dict = field(default_factory=dict)
    per_sweep: dict = field(default_factory=dict)

    @property
    def calibrated(self) -> bool:
        return self.status == "calibrated"

    def warnings(self) -> list[str]:
        """Doubtful fits, in words: coefficients on a bound of their fit (no interval)."""
        out = []
        for name, fit in self.fits.items():
            if fit.at_bound:
                out.append(f"{name}: {', '.join(fit.at_bound)} on a bound of the fit (no "
                           "interval: the data do not determine it)")
        return out

    def coefficients(self) -> dict[str, dict]:
        """{name: {"value", "ci95": [lo, hi], "stderr"}} over every fit of the law."""
        out = {}
        for fit in self.fits.values():
            for k in fit.names:
                out[k] = {"value": fit.params[k], "ci95": list(fit.ci95[k]),
                          "stderr": fit.stderr[k]}
        return out


@dataclass
class Points:
    """The points of some sweeps, with their errors (None when a column is unusable)."""

    I: np.ndarray
    mu: np.ndarray
    phi: np.ndarray
    Theta: np.ndarray | None
    err: dict[str, np.ndarray | None]
    sweep_index: np.ndarray  # which of the given sweeps each point belongs to

    def sigma(self, name: str, model=None, theta0=None):
        """Errors of ``name`` with the effective variance of the I errors (model's slope)."""
        if model is None or self.err["I"] is None:
            return self.err[name]
        return effective_sigma(model, theta0, self.I, self.err[name], self.err["I"])


def columns(table) -> dict[str, np.ndarray]:
    """The numeric columns a calibration reads, as arrays (indexing a DataFrame per law and
    sweep costs more than the fits)."""
    names = [f"{k}{e}" for k in ("I", "mu", "phi", "Theta") for e in ("", "_stderr")]
    names.append("target_inertial_number")
    return {k: table[k].to_numpy(dtype=float) for k in names if k in table.columns}


def points(cols: dict[str, np.ndarray], sweeps: list[SweepInfo]) -> Points:
    """The points of ``sweeps`` from the arrays of :func:`columns`."""
    rows = np.concatenate([s.rows for s in sweeps])
    index = np.concatenate([np.full(s.rows.size, k) for k, s in enumerate(sweeps)])

    def col(name):
        return cols[name][rows] if name in cols else None

    def err(name):
        e = col(f"{name}_stderr")
        return e if e is not None and np.all(np.isfinite(e) & (e > 0)) else None

    Theta = col("Theta")
    if Theta is not None and not np.all(np.isfinite(Theta) & (Theta > 0)):
        Theta = None
    return Points(col("I"), col("mu"), col("phi"), Theta,
                  {k: err(k) for k in ("I", "mu", "phi", "Theta")}, index)


def close_to(a: float, b: float) -> bool:
    return abs(a - b) <= _CLOSE * max(1.0, abs(b))


def _starts(pts: Points) -> dict[str, float]:
    """Starting mu1, mu2, I0, phic, a, gamma of some points: the variable-projection starts of
    :mod:`granmix.rheology.fits` (linear solves on a grid: cheap, from the data only)."""
    return {**dict(zip(("mu1", "mu2", "I0"), mu_start(pts.I, pts.mu, pts.err["mu"]),
                       strict=True)),
            **dict(zip(("phic", "a", "gamma"), phi_start(pts.I, pts.phi, pts.err["phi"]),
                       strict=True))}


def _pooled_fits(pts: Points) -> tuple[FitResult, FitResult]:
    I_err = pts.err["I"]
    mu = fit_mu_of_I(pts.I, pts.mu, pts.err["mu"], I_err if pts.err["mu"] is not None else None)
    phi = fit_phi_of_I(pts.I, pts.phi, pts.err["phi"],
                       I_err if pts.err["phi"] is not None else None)
    return mu, phi


def _rms_by_sweep(pts: Points, sweeps, y_name: str, fitted: np.ndarray) -> dict:
    y = getattr(pts, y_name)
    out = {}
    for k, s in enumerate(sweeps):
        m = pts.sweep_index == k
        r = y[m] - fitted[m]
        entry = {"n": int(m.sum()), "rms": float(np.sqrt(np.mean(r**2))),
                 "mean": float(np.mean(r))}
        if pts.err[y_name] is not None:
            entry["chi2_dof"] = float(np.mean((r / pts.err[y_name][m]) ** 2))
        out[s.label] = entry
    return out


def _agreement_tests(cols, sel, fits, model_of) -> dict:
    """The chi2 agreement of mu and phi of the sweeps ``sel`` (all together, and each alone)
    with ``model_of(name, group, points)(theta, I)`` at the coefficients and covariance of
    ``fits[name]`` (:func:`granmix.rheology.calibration_fits.agreement`)."""
    tests = {}
    for name in ("mu", "phi"):
        fit = fits[name]
        theta = np.array([fit.params[k] for k in fit.names])
        scale = fit.covariance_scale if fit.weighted else 1.0
        out = {}
        for key, group in {"all": sel, **{s.label: [s] for s in sel}}.items():
            pts = points(cols, group)
            model = model_of(name, group, pts)
            out[key] = agreement(getattr(pts, name), pts.sigma(name, model, theta),
                                 lambda th, m=model, I=pts.I: m(th, I), theta, fit.covariance,
                                 error_scale=scale)
        tests[name] = out
    return tests


BLOCKS = {"mu": ("mu1", "mu2", "I0"), "phi": ("phic", "a", "gamma")}


def measured_vs_law(cols, sweep: SweepInfo, law_params, fits) -> dict:
    """One sweep's own fit of eqs. 8-9 beside what a law predicts for it, per parameter:
    ``{k: {"measured", "ci95", "law", "law_stderr", "z"}}`` with
    z = (measured - law) / sqrt(stderr_measured^2 + stderr_law^2), the law's error propagated
    from the covariance of ``fits[block]``; ``law_params(block, theta)`` gives the block's three
    parameters. A block whose fit fails is left out."""
    pts = points(cols, [sweep])
    out = {}
    for name, fitter in (("mu", fit_mu_of_I), ("phi", fit_phi_of_I)):
        e = pts.err[name]
        try:
            free = fitter(pts.I, getattr(pts, name), e, pts.err["I"] if e is not None else None)
        except (FitError, ValueError):
            continue
        fit = fits[name]
        theta = np.array([fit.params[k] for k in fit.names])
        law = law_params(name, theta)
        G = numeric_jacobian(lambda th, n=name: np.array(law_params(n, th)), theta)
        law_se = np.sqrt(np.clip(np.diag(G @ fit.covariance @ G.T), 0.0, None))
        for k, v, se in zip(BLOCKS[name], law, law_se, strict=True):
            total = math.hypot(free.stderr[k], se)
            out[k] = {"measured": free.params[k], "ci95": list(free.ci95[k]), "law": float(v),
                      "law_stderr": float(se),
                      "z": float((free.params[k] - v) / total) if total > 0 else None}
    return out


# ------------------------------------------------------------------ eqs. 10-15
def monodisperse_law(cols, sweeps, mu_ref, rho_ref) -> LawResult:
    """mu1, mu2, I0, phic, a, gamma of the monodisperse sweeps at the reference friction and
    density, every diameter pooled (the paper fitted 5 mm and checked the sizes against it)."""
    eq = "eqs. 10-15 (mu(I), phi(I) of monodisperse grains)"
    sel = [s for s in sweeps if s.family == "monodisperse" and mu_ref is not None
           and close_to(s.friction, mu_ref) and close_to(s.density, rho_ref)]
    if not sel:
        return LawResult("monodisperse", eq, "missing",
                         missing="monodisperse sweeps (one diameter, density and friction)")
    pts = points(cols, sel)
    try:
        mu, phi = _pooled_fits(pts)
    except (FitError, ValueError) as exc:
        return LawResult("monodisperse", eq, "failed", tuple(s.label for s in sel),
                         missing=str(exc))
    per = {"mu": _rms_by_sweep(pts, sel, "mu", pts.mu - mu.residuals),
           "phi": _rms_by_sweep(pts, sel, "phi", pts.phi - phi.residuals)}
    return LawResult("monodisperse", eq, "calibrated", tuple(s.label for s in sel),
                     fits={"mu": mu, "phi": phi}, per_sweep=per)


# ------------------------------------------------------------------ density collapse

def _needs(data: str | None, reference: LawResult, reference_name: str) -> str:
    """What a law lacks, in words: the data it needs (None: present) and its reference law
    when that is not calibrated; "" when nothing is missing."""
    what = [data] if data else []
    if not reference.calibrated:
        what.append(reference_name)
    return " and ".join(what)

def density_collapse(cols, sweeps, mono: LawResult, mu_ref, rho_ref) -> LawResult:
    """Do the density sets (monodisperse at other densities, density mixtures) fall on the
    monodisperse curves with I built on rho_s? chi2 test of each set and of all of them."""
    eq = "paper sec. III.A.2 (density sets on the monodisperse mu(I), phi(I))"
    sel = [s for s in sweeps if mu_ref is not None and (
        (s.family == "monodisperse" and close_to(s.friction, mu_ref)
         and not close_to(s.density, rho_ref))
        or (s.family == "density_mixture" and close_to(s.friction, mu_ref)))]
    missing = _needs(None if sel else "monodisperse sweeps at another density or density "
                     "mixtures", mono, "the monodisperse law")
    if missing:
        return LawResult("density_collapse", eq, "missing", missing=missing)
    curves = {"mu": mu_of_I, "phi": phi_of_I}
    tests = _agreement_tests(cols, sel, mono.fits,
                             lambda name, group, pts: lambda th, I: curves[name](I, *th))
    if tests["mu"]["all"] is None:
        return LawResult("density_collapse", eq, "missing", tuple(s.label for s in sel),
                         missing="standard errors of mu and phi (the test needs them)")
    refs = [s for s in sweeps if s.label in mono.sweeps]
    tests.update(_paired_tests(cols, sel, refs, mono.fits, curves))
    return LawResult("density_collapse", eq, "tested", tuple(s.label for s in sel),
                     tests=tests)


def _paired_tests(cols, sel, refs, fits, curves) -> dict:
    """Each point of the sweeps ``sel`` against the reference sweeps' points at the same target
    I (docs/calibration.md#density-collapse): d = r - mean(r_ref), r = y - curve(I) the
    residual from the fitted curve, so that the curve only carries each point to its measured
    I and its form's misfit, common to both, cancels. Covariance: the points' own variances
    (I errors through the curve's slope), the shared reference mean's variance between points
    of one target, and the coefficients' covariance through d's small dependence on them.
    {"mu_paired" | "phi_paired": {"all" | label: chi2 test}}; empty without target inertial
    numbers."""
    if "target_inertial_number" not in cols or not refs:
        return {}
    target = cols["target_inertial_number"]
    ref_rows = np.concatenate([s.rows for s in refs])
    ref_pts = points(cols, refs)
    out = {}
    for name in ("mu", "phi"):
        fit = fits[name]
        theta = np.array([fit.params[k] for k in fit.names])

        def model(th, I, c=curves[name]):
            return c(I, *th)
        ref_sigma = ref_pts.sigma(name, model, theta)
        if ref_sigma is None:
            continue
        ref_t = target[ref_rows]
        per = {}
        for key, group in {"all": sel, **{s.label: [s] for s in sel}}.items():
            pts = points(cols, group)
            sigma = pts.sigma(name, model, theta)
            t = target[np.concatenate([s.rows for s in group])]
            match = [np.flatnonzero(np.isclose(ref_t, v, rtol=1e-9)) for v in t]
            keep = np.array([m.size > 0 for m in match])
            if sigma is None or not keep.any():
                per[key] = None
                continue
            y, I, sigma = getattr(pts, name)[keep], pts.I[keep], sigma[keep]
            match = [m for m, k in zip(match, keep, strict=True) if k]
            ref_y, ref_I = getattr(ref_pts, name), ref_pts.I

            def diff(th, y=y, I=I, match=match, ref_y=ref_y, ref_I=ref_I):
                ref_r = np.array([np.mean(ref_y[m] - model(th, ref_I[m])) for m in match])
                return y - model(th, I) - ref_r
            d = diff(theta)
            ref_var = np.array([np.sum(ref_sigma[m] ** 2) / m.size**2 for m in match])
            same = np.array([[np.array_equal(a, b) for b in match] for a in match])
            G = numeric_jacobian(diff, theta)
            # points paired with the same reference points share that mean's variance
            V = np.diag(sigma**2) + same * ref_var[:, None] + G @ fit.covariance @ G.T
            per[key] = chi2_test(d, V)
        out[f"{name}_paired"] = per
    return out


# ------------------------------------------------------------------ eqs. 28-33, Table 1
def _size_model(base, keys, delta, S, curve):
    b = np.array([base[k] for k in keys])

    def model(th, I):
        c = np.asarray(th).reshape(3, 3)  # rows: parameter; columns: C1, C2, C3
        p = b[:, None] + c[:, :1] + c[:, 1:2] * delta[None, :] + c[:, 2:] * (S * delta**2)
        return curve(I, p[0], p[1], p[2])
    return model


def size_corrections(cols, sweeps, mono: LawResult, mu_ref,
                     sweep_fits: bool = True) -> LawResult:
    """Table 1's C1 + C2 delta + C3 S delta^2 (and D1-D3) on top of the monodisperse
    parameters, fitted jointly to every size mixture at the reference friction. C1 and D1 carry
    the monodisperse parameters' own covariance too (they are measured relative to them)."""
    eq = "eqs. 28-33, Table 1 (X_mix = X_mono + C1 + C2 delta + C3 S delta^2)"
    sel = [s for s in sweeps if s.family == "size_mixture" and mu_ref is not None
           and close_to(s.friction, mu_ref)]
    design = np.array([[1.0, s.delta, s.S * s.delta**2] for s in sel]).reshape(-1, 3)
    spanned = len(sel) >= 4 and np.linalg.matrix_rank(design) >= 3
    missing = _needs(None if spanned else "size mixtures at the reference friction spanning "
                     f"delta and S delta^2 independently, >= 4 of them (have {len(sel)})",
                     mono, "the monodisperse law")
    if missing:
        return LawResult("size_corrections", eq, "missing", tuple(s.label for s in sel),
                         missing=missing)
    base = {**mono.fits["mu"].params, **mono.fits["phi"].params}
    free = [_starts(points(cols, [s])) for s in sel]  # per-sweep starting parameters
    pts = points(cols, sel)
    delta = np.array([s.delta for s in sel])[pts.sweep_index]
    S = np.array([s.S for s in sel])[pts.sweep_index]
    fits, per = {}, {}
    for name, keys, curve in (("mu", ("mu1", "mu2", "I0"), mu_of_I),
                              ("phi", ("phic", "a", "gamma"), phi_of_I)):
        start = []
        for k in keys:  # start: each sweep's excess over the base, linear in the design
            r = np.array([f[k] - base[k] for f in free])
            coef, *_ = np.linalg.lstsq(design, r, rcond=None)
            start += list(coef)
        names = [f"{k}_{SIZE_TERMS[k]}{i}" for k in keys for i in (1, 2, 3)]
        model = _size_model(base, keys, delta, S, curve)
        try:
            fit = joint_fit(f"size corrections {name}(I, delta, S)", names, model, pts.I,
                            getattr(pts, name), pts.sigma(name, model, start), start)
        except FitError as exc:
            return LawResult("size_corrections", eq, "failed", tuple(s.label for s in sel),
                             missing=str(exc))
        extra = np.zeros((9, 9))
        c_base = mono.fits[name].covariance
        idx = [0, 3, 6]  # the C1 / D1 of each parameter
        extra[np.ix_(idx, idx)] = c_base
        fits[name] = with_added_covariance(fit, extra)
        per[name] = _rms_by_sweep(pts, sel, name, getattr(pts, name) - fit.residuals)
    if sweep_fits:  # each mixture's own parameters beside Table 1's (the paper's Table data)
        for s in sel:
            def law(name, th, s=s):
                c = np.asarray(th).reshape(3, 3) @ np.array([1.0, s.delta, s.S * s.delta**2])
                return [base[k] + c[j] for j, k in enumerate(BLOCKS[name])]
            per[s.label] = measured_vs_law(cols, s, law, fits)
    return LawResult("size_corrections", eq, "calibrated", tuple(s.label for s in sel),
                     fits=fits, per_sweep=per)
