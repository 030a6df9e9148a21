"""How far a campaign reproduces the paper: one verdict per published result (docs/fidelity.md).

Inputs are a campaign table (``granmix campaign``'s ``campaign.parquet``, docs/calibration.md,
"The campaign table") and its calibration document (``granmix calibrate``'s
``coefficients.toml``). Every row compares the paper's value with granmix's and says how they
relate, by a rule stated here and printed in the report:

- a coefficient (eqs. 10-21, Table 1, eqs. 34-35): ``agrees`` when the paper's value lies inside
  granmix's 95 % interval (noted when that interval also holds 0: no effect shown); else
  ``differs`` with z = (granmix - paper) / stderr(granmix); ``not determined`` when the fit
  gives no interval or the law is missing;
- a chi-squared test of the calibration (density collapse, friction mixing, Fig. 2's diameter
  independence): ``holds`` when p >= 0.05, else ``rejected``, with the mean residual (how much
  the data miss by, which p does not say);
- a stated claim with a number behind it (Figs. 6-8): ``holds`` or ``does not hold`` by the
  criterion given in the row;
- the three-geometry collapse (Fig. 9, :func:`collapse_verdicts`): a group of points (one
  geometry, one size class) is *on the curve* of a cubic when at least ``CURVE_SHARE`` of its
  points lie within 15 % of it; (b)'s claim ``holds`` when every group is on eq. 35's curve,
  (a)'s when some group is off eq. 34's; ``not determined`` while a geometry has no points.

Nothing here fits a factor to make granmix agree: granmix's numbers are its default measures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from granmix.core.errors import InputError
from granmix.rheology.calibration_table import classify, sweep_mixtures
from granmix.rheology.collapse import GEOMETRIES, GEOMETRY_NAMES
from granmix.rheology.fits import FitError, fit_phi_of_I
from granmix.rheology.model import (
    MONODISPERSE,
    PAPER_FRICTION_LAW,
    SCALING_EXPONENT,
    SIZE_CORRECTIONS,
    Laws,
    mixture_params,
)
from granmix.rheology.scaling_fits import PAPER_CUBICS, PAPER_MU_LIMIT, cubic, mu_prediction_stats

P_LEVEL = 0.05  # a test "holds" at p >= P_LEVEL
PHIC_TOLERANCE = 0.01  # phic of each friction against the paper's friction law [-]
OWN_MU_TOLERANCE = 0.05  # calibrated law against granmix's own mu, relative [-]
OWN_PHI_TOLERANCE = 0.005  # ... and phi, absolute [-]
#: A set of points lies on a cubic's curve when at least this share is within 15 % of it
#: (paper Fig. 8's outer band; the criterion of the Figs. 7b, 8 and 9 rows).
CURVE_SHARE = 0.9


@dataclass(frozen=True)
class Verdict:
    """One published result, the paper's value, granmix's and how they relate."""

    section: str
    result: str
    paper: str
    granmix: str
    verdict: str


def _fmt(x: float) -> str:
    return "nan" if x is None or not math.isfinite(x) else f"{x:.4g}"


def _coefficient(doc: dict, law: str, name: str, paper: float, section: str,
                 result: str) -> Verdict:
    part = doc.get(law, {})
    entry = part.get("coefficients", {}).get(name)
    if part.get("status") != "calibrated" or entry is None:
        why = part.get("missing", "law not calibrated")
        return Verdict(section, result, _fmt(paper), "-", f"not determined ({why})")
    value, (lo, hi), err = entry["value"], entry["ci95"], entry["stderr"]
    shown = f"{_fmt(value)} [{_fmt(lo)}, {_fmt(hi)}]"
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return Verdict(section, result, _fmt(paper), shown, "not determined (on a bound)")
    if lo <= paper <= hi:
        # An interval that also holds 0 agrees with the paper without showing the effect.
        weak = " (the interval also holds 0)" if lo < 0.0 < hi else ""
        return Verdict(section, result, _fmt(paper), shown, "agrees" + weak)
    z = (value - paper) / err
    return Verdict(section, result, _fmt(paper), shown, f"differs (z = {z:+.1f})")


def coefficient_verdicts(doc: dict) -> list[Verdict]:
    """Eqs. 10-21, Table 1 and the cubics of eqs. 34-35 against the calibration's."""
    rows = []
    mono = "Monodisperse laws (eqs. 10-15)"
    for k, name in enumerate(("mu1", "mu2", "I0", "phic", "a", "gamma")):
        rows.append(_coefficient(doc, "monodisperse", name, getattr(MONODISPERSE, name), mono,
                                 f"eq. {10 + k}: {name}"))
    law = PAPER_FRICTION_LAW
    friction = {"mu1_A": law.mu1[0], "mu1_B": law.mu1[1], "mu1_k": law.mu1[2],
                "mu2": law.mu2, "I0_A": law.I0[0], "I0_B": law.I0[1], "phic_A": law.phic[0],
                "phic_B": law.phic[1], "phic_k": law.phic[2], "a": law.a,
                "gamma_A": law.gamma[0], "gamma_B": law.gamma[1]}
    equation = {"mu1": 16, "mu2": 17, "I0": 18, "phic": 19, "a": 20, "gamma": 21}
    for name, value in friction.items():
        rows.append(_coefficient(doc, "friction_law", name, value,
                                 "Friction law (Fig. 4, eqs. 16-21)",
                                 f"eq. {equation[name.split('_')[0]]}: {name}"))
    for param, coeffs in SIZE_CORRECTIONS.items():
        letter = "C" if param in ("mu1", "mu2", "I0") else "D"
        for j, value in enumerate(coeffs, start=1):
            name = f"{param}_{letter}{j}"
            rows.append(_coefficient(doc, "size_corrections", name, value,
                                     "Size corrections (Fig. 5, Table 1, eqs. 28-33)",
                                     f"Table 1: {name}"))
    for law_name, eq in (("kim_kamrin", 34), ("modified", 35)):
        for j, value in zip((3, 2, 1, 0), PAPER_CUBICS[law_name], strict=True):
            name = f"{law_name}_c{j}"
            rows.append(_coefficient(doc, "scaling", name, value,
                                     "Scaling cubics (Figs. 6a, 7a, eqs. 34-35)",
                                     f"eq. {eq}: c{j}"))
    return rows


def _test(doc: dict, law: str, quantity: str, key: str, section: str, result: str,
          paper: str) -> Verdict:
    part = doc.get(law, {})
    test = part.get("tests", {}).get(quantity, {}).get(key)
    if test is None:
        why = part.get("missing", "not tested")
        return Verdict(section, result, paper, "-", f"not determined ({why})")
    shown = (f"p = {test['p_value']:.2g}, mean residual {test['mean_residual']:+.3g} "
             f"(n = {test['n']})")
    return Verdict(section, result, paper, shown,
                   "holds" if test["p_value"] >= P_LEVEL else "rejected")


def _residual_test(doc: dict, label: str, quantity: str, section: str, result: str,
                   paper: str) -> Verdict:
    res = doc.get("monodisperse", {}).get("residuals", {}).get(quantity, {}).get(label)
    if res is None or res.get("chi2_dof") is None:
        return Verdict(section, result, paper, "-", "not determined (no weighted residuals)")
    n, chi2 = res["n"], res["chi2_dof"] * res["n"]
    p = float(stats.chi2.sf(chi2, n))
    shown = f"p = {p:.2g}, mean residual {res['mean']:+.3g} (n = {n})"
    return Verdict(section, result, paper, shown, "holds" if p >= P_LEVEL else "rejected")


def test_verdicts(doc: dict) -> list[Verdict]:
    """Fig. 2 (diameter independence), Fig. 3 (density collapse), Fig. 5 a-b (friction mixing)."""
    rows = []
    mono = doc.get("monodisperse", {})
    labels = mono.get("sweeps", [])
    sweeps = doc.get("sweeps", {})
    diameters = {lab: sweeps.get(lab, {}).get("D43") for lab in labels}
    if len(set(diameters.values())) > 1:
        for lab in labels:
            for q in ("mu", "phi"):
                rows.append(_residual_test(
                    doc, lab, q, "Diameter independence (Fig. 2)",
                    f"{q}(I) of {lab} on the one monodisperse curve",
                    "independent of diameter"))
    for q in ("mu", "phi"):
        paired = doc.get("density_collapse", {}).get("tests", {}).get(f"{q}_paired", {})
        for key in ["all"] + sorted(k for k in paired if k != "all"):
            sets = "the density sets" if key == "all" else key
            rows.append(_test(doc, "density_collapse", f"{q}_paired", key,
                              "Density collapse (Fig. 3)",
                              f"{q}(I) of {sets} against the reference sets' points at the "
                              "same target I" + (" (the test; docs/calibration.md"
                                                 "#density-collapse)" if key == "all" else ""),
                              "one curve with I built on rho_s"))
        rows.append(_test(doc, "density_collapse", q, "all", "Density collapse (Fig. 3)",
                          f"{q}(I) of the density sets on the fitted monodisperse curve "
                          "(eqs. 8-9: tests the collapse and the curves' form together)",
                          "one curve with I built on rho_s"))
        rows.append(_test(doc, "friction_mixing", q, "all",
                          "Friction mixtures (Fig. 5 a-b, eqs. 22-27)",
                          f"{q}(I) of the friction mixtures by the volume-weighted rule",
                          "volume-weighted friction law"))
    return rows


def phic_verdicts(table) -> list[Verdict]:
    """phic of every monodisperse friction (each sweep fitted alone, eq. 9) against the paper's
    friction law (eq. 19) at that mu_p: the target |difference| <= PHIC_TOLERANCE."""
    rows = []
    for s in classify(table):
        if s.family != "monodisperse":
            continue
        part = table.iloc[list(s.rows)]
        err = part["phi_stderr"].to_numpy() if "phi_stderr" in part else None
        try:
            fit = fit_phi_of_I(part["I"].to_numpy(), part["phi"].to_numpy(), err)
        except FitError as exc:
            rows.append(Verdict("phic per friction (target)", f"phic of {s.label}", "-", "-",
                                f"not determined ({exc})"))
            continue
        paper = PAPER_FRICTION_LAW(s.friction).phic
        lo, hi = fit.ci95["phic"]
        diff = fit["phic"] - paper
        rows.append(Verdict(
            "phic per friction (target)", f"phic of {s.label} (mu_p {s.friction:g}), eq. 19",
            _fmt(paper), f"{_fmt(fit['phic'])} [{_fmt(lo)}, {_fmt(hi)}]",
            f"{'met' if abs(diff) <= PHIC_TOLERANCE else 'missed'}: difference {diff:+.4f} "
            f"(target within {PHIC_TOLERANCE:g})"))
    return rows


def own_points_verdicts(table, laws: Laws) -> list[Verdict]:
    """The calibrated laws against granmix's own DEM points with mu < 0.75, per family: the
    target |mu_law / mu - 1| <= 5 % and |phi_law - phi| <= 0.005 at every point. Beside it, the
    share of points within two of their own standard errors: misses the points' noise explains
    are not a fault of the laws."""
    sweeps = classify(table)
    mixtures, families = sweep_mixtures(table, sweeps), {s.label: s.family for s in sweeps}
    by_family: dict[str, list[tuple[float, float, float, float]]] = {}
    for label, mixture in mixtures.items():
        try:
            params = mixture_params(mixture, laws=laws)
        except InputError:  # the calibration lacks a law this mixture needs
            by_family.setdefault(families[label], []).append((math.nan,) * 4)
            continue
        part = table[(table["sweep"] == label) & (table["mu"] < PAPER_MU_LIMIT)]
        I, mu, phi = (part[c].to_numpy() for c in ("I", "mu", "phi"))
        mu_law, phi_law = params.mu(I), params.phi(I)
        z_mu = np.abs(mu_law - mu) / _stderr(part, "mu")
        z_phi = np.abs(phi_law - phi) / _stderr(part, "phi")
        by_family.setdefault(families[label], []).extend(
            zip(np.abs(mu_law / mu - 1.0), np.abs(phi_law - phi), z_mu, z_phi, strict=True))
    rows = []
    section = "Calibrated laws on granmix's own points (target)"
    for family, errors in by_family.items():
        e = np.array(errors, dtype=float)
        e = e[np.isfinite(e[:, :2]).all(axis=1)]
        if not len(e):
            rows.append(Verdict(section, family, "-", "-", "not determined (a law is missing)"))
            continue
        met = bool((e[:, 0] <= OWN_MU_TOLERANCE).all() and (e[:, 1] <= OWN_PHI_TOLERANCE).all())
        rows.append(Verdict(
            section, f"{family}: {len(e)} points with mu < {PAPER_MU_LIMIT:g}",
            f"within {OWN_MU_TOLERANCE:.0%} in mu, {OWN_PHI_TOLERANCE:g} in phi",
            f"mu: max |err| {e[:, 0].max():.1%}, within 5 %: {np.mean(e[:, 0] <= 0.05):.0%}, "
            f"within 2 stderr: {np.mean(e[:, 2] <= 2):.0%}; phi: max |err| "
            f"{e[:, 1].max():.4f}, within 2 stderr: {np.mean(e[:, 3] <= 2):.0%}",
            "met" if met else "missed"))
    return rows


def _stderr(part, name: str) -> np.ndarray:
    col = f"{name}_stderr"
    return part[col].to_numpy() if col in part else np.full(len(part), np.nan)


def paper_over_granmix(table) -> list[dict]:
    """Per monodisperse sweep: paper / granmix of mu and granmix - paper of phi at granmix's I
    (the paper's friction law at the sweep's mu_p, eqs. 16-21), and Theta of granmix over the
    paper's (Theta_paper from eq. 34 with the paper's mu: (exp(cubic(ln I)) / mu)^6)."""
    out = []
    for s in classify(table):
        if s.family != "monodisperse":
            continue
        part = table.iloc[list(s.rows)]
        I = part["I"].to_numpy()
        params = PAPER_FRICTION_LAW(s.friction)
        mu_paper = params.mu(I)
        ratio = mu_paper / part["mu"].to_numpy()
        dphi = part["phi"].to_numpy() - params.phi(I)
        row = {"sweep": s.label, "mu_p": s.friction, "n": len(I), "I_min": float(I.min()),
               "I_max": float(I.max()), "mu_ratio_mean": float(ratio.mean()),
               "mu_ratio_min": float(ratio.min()), "mu_ratio_max": float(ratio.max()),
               "phi_diff_mean": float(dphi.mean()), "phi_diff_max_abs": float(np.abs(dphi).max())}
        if "Theta" in part:
            scaled = np.exp(cubic(np.log(I), PAPER_CUBICS["kim_kamrin"]))  # mu Theta^p
            theta_paper = (scaled / mu_paper) ** (1.0 / SCALING_EXPONENT)
            tr = part["Theta"].to_numpy() / theta_paper
            row.update(theta_ratio_mean=float(np.nanmean(tr)),
                       theta_ratio_min=float(np.nanmin(tr)), theta_ratio_max=float(np.nanmax(tr)))
        out.append(row)
    return out


def scaling_verdicts(table, laws: Laws | None) -> list[Verdict]:
    """Figs. 6b, 7b and 8: how well each cubic predicts mu from (I, Theta, phi), per family."""
    if "Theta" not in table or not np.isfinite(table["Theta"]).any():
        return [Verdict("Scaling (Figs. 6-8)", "mu from (I, Theta, phi)", "-", "-",
                        "not determined (no Theta in the table)")]
    fam = {s.label: s.family for s in classify(table)}
    family = table["sweep"].map(fam).to_numpy()
    keep = np.isfinite(table["Theta"].to_numpy()) & (table["Theta"].to_numpy() > 0)

    def stats_of(law, coeffs, mask):
        m = mask & keep
        if not m.any():
            return None
        return mu_prediction_stats(table["I"][m], table["mu"][m], table["Theta"][m],
                                   table["phi"][m], law=law, coeffs=coeffs,
                                   mu_max=PAPER_MU_LIMIT)

    def shown(st):
        return ("-" if st is None or not st["n"] else
                f"within 15 %: {st['within_15pct']:.0%}, 5 %: {st['within_5pct']:.0%}, "
                f"median |e| {st['median_abs_rel_error']:.1%} (n = {st['n']})")

    rows = []
    sources = [("paper's cubic", None)]
    if laws is not None and laws.modified_cubic is not None:
        sources.append(("granmix's cubic", "calibrated"))
    mono, sizes = family == "monodisperse", family == "size_mixture"
    for name, which in sources:
        kk = None if which is None else laws.kim_kamrin_cubic
        mod = None if which is None else laws.modified_cubic
        st_mono, st_size = stats_of("kim_kamrin", kk, mono), stats_of("kim_kamrin", kk, sizes)
        if st_mono and st_size and st_mono["n"] and st_size["n"]:
            off = st_size["median_abs_rel_error"] > 2 * st_mono["median_abs_rel_error"]
            rows.append(Verdict(
                "Scaling (Figs. 6-8)", f"Fig. 6b, {name}: size mixtures off the eq. 34 curve "
                "(criterion: their median |e| > 2x the monodisperse one)",
                "off the curve", f"mono {shown(st_mono)}; sizes {shown(st_size)}",
                "holds" if off else "does not hold"))
        st = stats_of("modified", mod, sizes)
        if st and st["n"]:
            rows.append(Verdict(
                "Scaling (Figs. 6-8)", f"Fig. 7b, {name}: size mixtures on the eq. 35 curve "
                f"(criterion: >= {CURVE_SHARE * 100:.0f} % within 15 %)", "collapse", shown(st),
                "holds" if st["within_15pct"] >= CURVE_SHARE else "does not hold"))
        st = stats_of("modified", mod, np.ones(len(table), bool))
        if st and st["n"]:
            rows.append(Verdict(
                "Scaling (Figs. 6-8)", f"Fig. 8, {name}: mu of every mixture by eq. 35 for "
                f"mu < 0.75 (criterion: >= {CURVE_SHARE * 100:.0f} % within 15 %)",
                "works very well", shown(st),
                "holds" if st["within_15pct"] >= CURVE_SHARE else "does not hold"))
    return rows


def all_verdicts(table, doc: dict, laws: Laws | None) -> list[Verdict]:
    """Every row of the fidelity report, in the paper's order."""
    rows = coefficient_verdicts(doc)
    rows += test_verdicts(doc) + phic_verdicts(table)
    if laws is not None:
        rows += own_points_verdicts(table, laws)
    return rows + scaling_verdicts(table, laws)


# ------------------------------------------------------------------ Fig. 9: three geometries
FIG9_SECTION = "Fig. 9: the modified scaling collapses three geometries"


def on_the_curve(row: dict) -> bool | None:
    """Whether the points of one :func:`granmix.rheology.collapse.collapse_scatter` row lie on
    its cubic: at least ``CURVE_SHARE`` of them within 15 % (None without points)."""
    return None if not row["n"] else row["within_15pct"] >= CURVE_SHARE


def collapse_groups(scatter: dict, law: str) -> list[dict]:
    """The groups Fig. 9's claims are judged on: per geometry, each size class that has points
    (mono, poly; "unknown" for a results table without sizes), about ``law``'s cubic."""
    rows = [r for r in scatter["rows"] if r["law"] == law and r["n"]]
    split = [r for r in rows if r["dispersity"] != "all"]
    return split or rows


def collapse_verdicts(scatter: dict) -> list[Verdict]:
    """Fig. 9 (a) and (b) against the paper's claims, from the scatter of the points about the
    paper's cubics (:func:`granmix.rheology.collapse.collapse_scatter`).

    The paper: with eq. 34 the geometries and sizes "could not be collapsed upon a single
    curve"; with eq. 35 "all data points aligning on a master curve". Criterion (module
    docstring): (a) holds when some group is off eq. 34's curve, (b) when every group is on
    eq. 35's; not determined while one of the three geometries has no points. A verdict notes
    when granmix's monodisperse simple shear, the data the paper fitted its cubic on, is itself
    off the curve."""
    share = f"{CURVE_SHARE * 100:.0f} % within 15 %"
    claims = (("kim_kamrin", "a", 34, "not collapsed on one curve", f"some group < {share}",
               lambda on: not all(on)),
              ("modified", "b", 35, "all data points on a master curve",
               f"every group >= {share}", all))
    out = []
    for law, panel, eq, paper, criterion, holds in claims:
        groups = collapse_groups(scatter, law)
        shown = "; ".join(f"{GEOMETRY_NAMES[g['geometry']]} {g['dispersity']} "
                          f"{g['within_15pct']:.0%} (n = {g['n']})" for g in groups) or "-"
        missing = [GEOMETRY_NAMES[g] for g in GEOMETRIES
                   if not any(r["geometry"] == g for r in groups)]
        if missing:
            verdict = f"not determined (no points of {', '.join(missing)})"
        else:
            verdict = "holds" if holds([on_the_curve(g) for g in groups]) else "does not hold"
            own = [g for g in groups if g["geometry"] == "simple_shear"
                   and g["dispersity"] == "mono"]
            if own and not on_the_curve(own[0]):
                # The cubic was fitted on this group: missing it is a departure of granmix's
                # measures from the paper's, not a failure (or proof) of the collapse.
                verdict += (" (granmix's monodisperse simple shear is itself off this curve: "
                            "docs/fidelity-mu.md)")
        out.append(Verdict(FIG9_SECTION, f"Fig. 9{panel}: the geometries and sizes about the "
                                         f"paper's eq. {eq} (criterion: {criterion})",
                           paper, f"within 15 %: {shown}", verdict))
    return out
