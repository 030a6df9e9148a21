"""The friction law of the paper and its mixing rule from the sweeps (docs/calibration.md).

:func:`friction_law` fits the forms of eqs. 16-21 (mu1, phic: A + B exp(-k mu_p); I0, gamma:
A + B mu_p; mu2, a: constants) jointly to the monodisperse sweeps at the reference density;
:func:`friction_mixing` tests the friction mixtures against the volume-weighted law of their
phases (eqs. 22-27). Both return a :class:`~granmix.rheology.calibration_laws.LawResult`.
"""

from __future__ import annotations

import numpy as np

from granmix.rheology.calibration_fits import joint_fit
from granmix.rheology.calibration_laws import (
    BLOCKS,
    MU_FORMS,
    PHI_FORMS,
    LawResult,
    Points,
    _agreement_tests,
    _needs,
    _rms_by_sweep,
    _starts,
    close_to,
    measured_vs_law,
    points,
)
from granmix.rheology.fits import FitError
from granmix.rheology.model import mu_of_I, phi_of_I

_K_GRID = np.geomspace(0.05, 50.0, 241)  # decay rates k of the exp forms tried as starts [-]


# ------------------------------------------------------------------ eqs. 16-21
def _exp_form(x, v, w):
    """Weighted A + B exp(-k x) through (x, v): best of a linear solve on a grid of k."""
    g = np.exp(-_K_GRID[:, None] * x[None, :])  # (k, levels)
    w2 = w**2
    Sw, Sv = w2.sum(), (w2 * v).sum()
    Sg, Sgg, Sgv = (g * w2).sum(1), (g**2 * w2).sum(1), (g * w2 * v).sum(1)
    with np.errstate(divide="ignore", invalid="ignore"):
        B = (Sw * Sgv - Sg * Sv) / (Sw * Sgg - Sg**2)
        A = (Sv - B * Sg) / Sw
        chi2 = (w2 * (v - A[:, None] - B[:, None] * g) ** 2).sum(1)
    j = int(np.nanargmin(np.where(np.isfinite(chi2), chi2, np.nan)))
    return float(A[j]), float(B[j]), float(_K_GRID[j])


def _line(x, v, w):
    A = np.column_stack([np.ones_like(x), x]) * w[:, None]
    coef, *_ = np.linalg.lstsq(A, v * w, rcond=None)
    return coef[0], coef[1]


def _friction_mu_model(E, M):
    """mu(I) of points whose phases have volume fractions E and frictions M (both (n, k)):
    each parameter the volume average of the forms (eqs. 16-18 mixed by eqs. 22-24)."""
    mean_M = np.sum(E * M, axis=1)

    def model(th, I):
        m1, m2, m3, mu2, i1, i2 = th
        return mu_of_I(I, m1 + m2 * np.sum(E * np.exp(-m3 * M), axis=1), mu2, i1 + i2 * mean_M)
    return model


def _friction_phi_model(E, M):
    """phi(I) likewise (eqs. 19-21 mixed by eqs. 25-27)."""
    mean_M = np.sum(E * M, axis=1)

    def model(th, I):
        p1, p2, p3, a, g1, g2 = th
        return phi_of_I(I, p1 + p2 * np.sum(E * np.exp(-p3 * M), axis=1), a,
                        g1 + g2 * mean_M)
    return model


def _phase_matrices(sweeps, pts: Points) -> tuple[np.ndarray, np.ndarray]:
    """(E, M): each point's phase volume fractions and frictions, padded with zero fractions."""
    k = max(len(s.fractions) for s in sweeps)
    E = np.zeros((len(sweeps), k))
    M = np.zeros((len(sweeps), k))
    for j, s in enumerate(sweeps):
        E[j, :len(s.fractions)] = s.fractions
        M[j, :len(s.fractions)] = s.phase_frictions
    return E[pts.sweep_index], M[pts.sweep_index]


def friction_forms(theta_mu, theta_phi, mu_p: float) -> dict[str, float]:
    """The six parameters at particle friction mu_p from the forms' coefficients."""
    mp = np.array([mu_p])
    m1, m2, m3, mu2, i1, i2 = theta_mu
    p1, p2, p3, a, g1, g2 = theta_phi
    return {"mu1": float(m1 + m2 * np.exp(-m3 * mp)[0]), "mu2": float(mu2),
            "I0": float(i1 + i2 * mu_p), "phic": float(p1 + p2 * np.exp(-p3 * mp)[0]),
            "a": float(a), "gamma": float(g1 + g2 * mu_p)}


def friction_law(cols, sweeps, rho_ref) -> LawResult:
    """The forms of eqs. 16-21 fitted jointly to every monodisperse sweep at the reference
    density (starts: each friction level's variable-projection start, then the forms through
    the levels)."""
    eq = "eqs. 16-21 (mu1, phic: A + B exp(-k mu_p); I0, gamma: A + B mu_p; mu2, a: constants)"
    sel = [s for s in sweeps if s.family == "monodisperse" and rho_ref is not None
           and close_to(s.density, rho_ref)]
    levels = sorted({round(s.friction, 9) for s in sel})
    if len(levels) < 3:
        return LawResult("friction_law", eq, "missing", tuple(s.label for s in sel),
                         missing=f"monodisperse sweeps at >= 3 particle frictions (have "
                                 f"{len(levels)}: {', '.join(f'{m:g}' for m in levels)})")
    starts = {m: _starts(points(cols, [s for s in sel if close_to(s.friction, m)]))
              for m in levels}
    x = np.array(levels)
    ones = np.ones_like(x)

    def vals(name):
        return np.array([starts[m][name] for m in levels])

    start_mu = [*_exp_form(x, vals("mu1"), ones), float(np.mean(vals("mu2"))),
                *_line(x, vals("I0"), ones)]
    start_phi = [*_exp_form(x, vals("phic"), ones), float(np.mean(vals("a"))),
                 *_line(x, vals("gamma"), ones)]

    pts = points(cols, sel)
    E, M = _phase_matrices(sel, pts)
    fits = {}
    try:
        for name, model, start, names in (
                ("mu", _friction_mu_model(E, M), start_mu, MU_FORMS),
                ("phi", _friction_phi_model(E, M), start_phi, PHI_FORMS)):
            sigma = pts.sigma(name, model, start)
            fits[name] = joint_fit(f"friction law {name}(I, mu_p)", names, model, pts.I,
                                   getattr(pts, name), sigma, start)
    except FitError as exc:
        return LawResult("friction_law", eq, "failed", tuple(s.label for s in sel),
                         missing=str(exc))
    per = {name: _rms_by_sweep(pts, sel, name, getattr(pts, name) - fits[name].residuals)
           for name in ("mu", "phi")}
    return LawResult("friction_law", eq, "calibrated", tuple(s.label for s in sel), fits=fits,
                     per_sweep=per)


# ------------------------------------------------------------------ eqs. 22-27
def friction_mixing(cols, sweeps, friction: LawResult, sweep_fits: bool = True) -> LawResult:
    """The friction mixtures against the volume-weighted friction law of their phases: a
    chi2 test per sweep and pooled, and (``sweep_fits``) each sweep's own parameters beside
    the rule's (:func:`measured_vs_law`)."""
    eq = "eqs. 22-27 (X_mix = sum_i eps_i X(mu_p,i))"
    sel = [s for s in sweeps if s.family == "friction_mixture"]
    missing = _needs(None if sel else "friction mixtures (one diameter, several frictions)",
                     friction, "the friction law")
    if missing:
        return LawResult("friction_mixing", eq, "missing", missing=missing)

    makers = {"mu": _friction_mu_model, "phi": _friction_phi_model}
    tests = _agreement_tests(cols, sel, friction.fits, lambda name, group, pts:
                             makers[name](*_phase_matrices(group, pts)))
    per = {}
    for s in sel:
        def rule(name, th, s=s):
            forms = [friction_forms(th, np.zeros(6), m) if name == "mu" else
                     friction_forms(np.zeros(6), th, m) for m in s.phase_frictions]
            return [sum(e * f[k] for e, f in zip(s.fractions, forms, strict=True))
                    for k in BLOCKS[name]]
        if sweep_fits:
            per[s.label] = measured_vs_law(cols, s, rule, friction.fits)
    status = "tested" if tests["mu"]["all"] is not None else "missing"
    return LawResult("friction_mixing", eq, status, tuple(s.label for s in sel), tests=tests,
                     per_sweep=per,
                     missing="" if status == "tested" else "standard errors of mu and phi")
