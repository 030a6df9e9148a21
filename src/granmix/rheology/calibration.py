"""Re-derive the paper's closed-form laws from the runs of any campaign (docs/calibration.md).

:func:`calibrate` reads a campaign table (:mod:`granmix.rheology.calibration_table`) and
returns a :class:`Calibration` (the realisations of one state point combined into one point
first, :mod:`granmix.rheology.replicas`): for each law its coefficients with 95 % intervals,
the residuals of its fit per sweep, a test statistic for the laws that have no coefficients
(density collapse, friction mixing rule), and, for a law the campaign cannot calibrate, which
sweeps are missing:

1. ``monodisperse``: mu1, mu2, I0, phic, a, gamma (eqs. 10-15);
2. ``density_collapse``: chi2 / p-value of the density sets against the monodisperse curves;
3. ``friction_law``: the forms of eqs. 16-21 over the monodisperse friction sweeps;
4. ``friction_mixing``: the volume-weighted rule (eqs. 22-27) tested on friction mixtures;
5. ``size_corrections``: Table 1's C1-C3 and D1-D3 over the size mixtures (eqs. 28-33);
6. ``scaling``: the cubics of the Kim-Kamrin (eq. 34) and modified (eq. 35) scalings with
   p = 1/6, fitted on the monodisperse and density sets at the reference friction (the paper's
   choice: "fitted exclusively for the monodisperse data"); how well each cubic predicts mu for
   every family is reported beside it.

:meth:`Calibration.laws` turns the result into :class:`granmix.rheology.model.Laws` for
``predict``; :mod:`granmix.rheology.calibration_file` writes and reads it as TOML.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np
import pandas as pd

from granmix.core.errors import InputError
from granmix.rheology.calibration_friction import friction_law, friction_mixing
from granmix.rheology.calibration_laws import (
    MU_FORMS,
    PHI_FORMS,
    LawResult,
    close_to,
    columns,
    density_collapse,
    monodisperse_law,
    points,
    size_corrections,
)
from granmix.rheology.calibration_table import (
    SweepInfo,
    check_table,
    classify,
    reference_values,
)
from granmix.rheology.fits import FitError
from granmix.rheology.model import (
    PARAM_NAMES,
    FrictionLaw,
    Laws,
    RheologyParams,
)
from granmix.rheology.quality import reported_unsteady
from granmix.rheology.replicas import combine_replicas
from granmix.rheology.scaling_fits import (
    CUBIC_NAMES,
    SCALING_LAWS,
    fit_scaling,
    mu_prediction_stats,
)

LAW_ORDER = ("monodisperse", "density_collapse", "friction_law", "friction_mixing",
             "size_corrections", "scaling")
SCALING_P = 1.0 / 6.0  # the paper's exponent; the cubics are fitted with p fixed to it


def scaling_law(cols, sweeps: list[SweepInfo], mu_ref) -> LawResult:
    """The two cubics (eqs. 34, 35) on the monodisperse and density sets at the reference
    friction, with the mu prediction statistics of each cubic for every family."""
    eq = "eqs. 34-35 (ln(mu Theta^p [/ phi^2]) = cubic in ln I, p = 1/6)"
    sel = [s for s in sweeps if mu_ref is not None and s.family in (
        "monodisperse", "density_mixture") and close_to(s.friction, mu_ref)]
    pts = points(cols, sel) if sel else None
    if not sel or pts.Theta is None or pts.I.size <= len(CUBIC_NAMES):
        return LawResult("scaling", eq, "missing", tuple(s.label for s in sel),
                         missing="a Theta column (finite, > 0) on > 4 runs of monodisperse or "
                                 "density sets at the reference friction")
    fits = {}
    try:
        for law in SCALING_LAWS:
            fits[law] = fit_scaling(pts.I, pts.mu, pts.Theta, pts.phi, law=law, p=SCALING_P,
                                    mu_err=pts.err["mu"], Theta_err=pts.err["Theta"],
                                    phi_err=pts.err["phi"], I_err=pts.err["I"])
    except (InputError, FitError) as exc:  # e.g. a run with mu = 0: no logarithm
        return LawResult("scaling", eq, "failed", tuple(s.label for s in sel),
                         missing=str(exc))
    tests = {}
    for family in dict.fromkeys(s.family for s in sweeps):
        group = [s for s in sweeps if s.family == family]
        p = points(cols, group)
        if p.Theta is None:
            continue
        tests[family] = {law: mu_prediction_stats(
            p.I, p.mu, p.Theta, p.phi, law=law, p=SCALING_P,
            coeffs=tuple(fits[law].params[k] for k in CUBIC_NAMES)) for law in SCALING_LAWS}
    # Coefficient names carry the law: c3..c0 of both cubics side by side in one table.
    for law, fit in fits.items():
        fits[law] = _renamed(fit, law)
    return LawResult("scaling", eq, "calibrated", tuple(s.label for s in sel), fits=fits,
                     tests={"mu_prediction": tests})


def _renamed(fit, law: str):
    """The fit with its coefficient names prefixed by the law (c3 -> modified_c3)."""
    names = tuple(f"{law}_{k}" for k in fit.names)
    ren = dict(zip(fit.names, names, strict=True))
    return replace(fit, names=names, params={ren[k]: v for k, v in fit.params.items()},
                   ci95={ren[k]: v for k, v in fit.ci95.items()},
                   stderr={ren[k]: v for k, v in fit.stderr.items()})


@dataclass
class Calibration:
    """Every law of one campaign (module docstring)."""

    reference_friction: float | None
    reference_density: float | None
    sweeps: list[SweepInfo]
    n_runs: int
    n_points: int  # state points: a point's replicas are one (docs/calibration.md#replicas)
    laws_: dict[str, LawResult] = field(default_factory=dict)
    dropped_runs: list[str] = field(default_factory=list)  # no finite I, mu or phi
    unsteady_runs: list[str] = field(default_factory=list)  # steady == False: used, flagged

    def __getitem__(self, law: str) -> LawResult:
        return self.laws_[law]

    def coefficients(self) -> dict[str, dict]:
        """Every calibrated coefficient, {law: {name: {"value", "ci95", "stderr"}}}."""
        return {k: r.coefficients() for k, r in self.laws_.items() if r.calibrated}

    def missing(self) -> dict[str, str]:
        """{law: what the campaign lacks} for the laws that are not calibrated or tested."""
        return {k: r.missing for k, r in self.laws_.items()
                if r.status not in ("calibrated", "tested")}

    def laws(self, source: str = "calibration") -> Laws:
        """The calibrated laws for ``predict``; None where a law is missing (refused there)."""
        mono = self.laws_["monodisperse"]
        if not mono.calibrated:
            raise InputError("calibration", "no monodisperse law",
                             "a campaign with monodisperse sweeps")
        c = {**mono.fits["mu"].params, **mono.fits["phi"].params}
        fl = self.laws_["friction_law"]
        friction = None
        if fl.calibrated:
            m = {**fl.fits["mu"].params, **fl.fits["phi"].params}
            friction = FrictionLaw(
                mu1=tuple(m[k] for k in MU_FORMS[:3]), mu2=m["mu2"],
                I0=tuple(m[k] for k in MU_FORMS[4:]), phic=tuple(m[k] for k in PHI_FORMS[:3]),
                a=m["a"], gamma=tuple(m[k] for k in PHI_FORMS[4:]))
        sc = self.laws_["size_corrections"]
        corrections = None
        if sc.calibrated:
            v = {**sc.fits["mu"].params, **sc.fits["phi"].params}
            corrections = {k: tuple(v[f"{k}_{'C' if k in ('mu1', 'mu2', 'I0') else 'D'}{i}"]
                                    for i in (1, 2, 3)) for k in PARAM_NAMES}
        sl = self.laws_["scaling"]
        cubics = {}
        if sl.calibrated:
            for law in SCALING_LAWS:
                cubics[f"{law}_cubic"] = tuple(sl.fits[law].params[f"{law}_{k}"]
                                               for k in CUBIC_NAMES)
        else:
            cubics = {"kim_kamrin_cubic": None, "modified_cubic": None}
        return Laws(monodisperse=RheologyParams(**{k: c[k] for k in PARAM_NAMES}),
                    friction=friction, size_corrections=corrections,
                    reference_friction=float(self.reference_friction),
                    scaling_exponent=SCALING_P, source=source, **cubics)


def _run_names(table) -> list[str]:
    job = table["job"].astype(str) if "job" in table.columns else table.index.astype(str)
    return [f"{s}/{j}" for s, j in zip(table["sweep"].astype(str), job, strict=True)]


def calibrate(table, *, sweep_fits: bool = True) -> Calibration:
    """Every law of the paper from one campaign table (module docstring).

    Runs without a finite I, mu or phi (a failed measurement) are left out and listed in
    ``dropped_runs``; runs whose ``steady`` column is False are used and listed in
    ``unsteady_runs`` (the calibration file shows both); then the replicas of each state point
    are combined into one point (:func:`granmix.rheology.replicas.combine_replicas`).
    ``sweep_fits``: also fit each
    friction and size mixture alone and compare its parameters with the law's (the
    ``residuals`` of those laws; off in the coverage test, where it only costs time).
    """
    if "sweep" not in table.columns:
        check_table(table)  # names the missing column
    ok = np.ones(len(table), bool)
    for col in ("I", "mu", "phi"):
        if col in table.columns:
            ok &= np.isfinite(pd.to_numeric(table[col], errors="coerce").to_numpy(float))
    dropped = [n for n, k in zip(_run_names(table), ok, strict=True) if not k]
    table = table[ok].reset_index(drop=True)
    unsteady = []
    if "steady" in table.columns:
        flags = table["steady"].to_numpy(dtype=object)
        unsteady = [n for n, f in zip(_run_names(table), flags, strict=True)
                    if reported_unsteady(f)]
    n_runs = len(table)
    table = combine_replicas(table)
    sweeps = classify(table)
    cols = columns(table)
    mu_ref, rho_ref = reference_values(sweeps)
    mono = monodisperse_law(cols, sweeps, mu_ref, rho_ref)
    fl = friction_law(cols, sweeps, rho_ref)
    laws = {
        "monodisperse": mono,
        "density_collapse": density_collapse(cols, sweeps, mono, mu_ref, rho_ref),
        "friction_law": fl,
        "friction_mixing": friction_mixing(cols, sweeps, fl, sweep_fits),
        "size_corrections": size_corrections(cols, sweeps, mono, mu_ref, sweep_fits),
        "scaling": scaling_law(cols, sweeps, mu_ref),
    }
    return Calibration(mu_ref, rho_ref, sweeps, n_runs, len(table), laws, dropped, unsteady)


def unused_sweeps(cal: Calibration) -> list[str]:
    """Labels of sweeps no law used (e.g. family ``other``)."""
    used = set()
    for r in cal.laws_.values():
        used.update(r.sweeps)
    return [s.label for s in cal.sweeps if s.label not in used]

