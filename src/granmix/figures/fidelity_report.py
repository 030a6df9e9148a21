"""The fidelity report: a markdown page of verdicts (:mod:`granmix.rheology.fidelity`) with the
campaign figures beside it (docs/fidelity.md is one, written by ``granmix fidelity``)."""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

import pandas as pd

from granmix.figures.campaign_figures import write_campaign_figures
from granmix.figures.collapse import write_collapse_figure
from granmix.rheology.collapse import GEOMETRY_NAMES, campaign_points, collapse_scatter
from granmix.rheology.fidelity import (
    CURVE_SHARE,
    FIG9_SECTION,
    OWN_MU_TOLERANCE,
    OWN_PHI_TOLERANCE,
    P_LEVEL,
    PHIC_TOLERANCE,
    Verdict,
    all_verdicts,
    collapse_verdicts,
    on_the_curve,
    paper_over_granmix,
)
from granmix.rheology.model import Laws
from granmix.rheology.replicas import combine_replicas
from granmix.snapshots.atomic import atomic_write_bytes, read_json_object

FIGURE_CAPTIONS = {
    "family_monodisperse": "mu(I), phi(I) of the monodisperse sweeps (paper Figs. 2-4)",
    "family_density_mixture": "density mixtures (Fig. 3)",
    "family_friction_mixture": "friction mixtures (Fig. 5 a-b)",
    "family_size_mixture": "size mixtures (Fig. 5 c-d)",
    "parity_paper_model": "the paper's model against granmix's DEM",
    "parity_calibration": "granmix's calibrated model against granmix's DEM",
    "scaling_kim_kamrin": "mu Theta^(1/6) against I (Fig. 6)",
    "scaling_modified": "mu Theta^(1/6) / phi^2 against I (Fig. 7)",
    "mu_prediction": "mu by eq. 35 with the paper's cubic (Fig. 8)",
    "mu_prediction_calibration": "mu by eq. 35 with granmix's cubic (Fig. 8)",
}

RULES = f"""How each verdict is decided (`granmix.rheology.fidelity`):

- a coefficient: **agrees** when the paper's value lies inside granmix's 95 % interval (noted
  when the interval also holds 0: the data do not show the effect), else
  **differs** with z = (granmix - paper) / stderr(granmix); **not determined** when the fit
  gives no interval (a parameter on a bound) or the campaign lacks the sweeps of that law;
- a chi-squared test of the calibration (docs/calibration.md, "Details that matter"):
  **holds** when p >= {P_LEVEL:g}, else **rejected**; the mean residual says by how much;
- a target: phic of each friction within {PHIC_TOLERANCE:g} of the paper's friction law;
  granmix's calibrated laws within {OWN_MU_TOLERANCE:.0%} in mu and {OWN_PHI_TOLERANCE:g} in
  phi of granmix's own points with mu < 0.75: **met** or **missed**;
- a claim of Figs. 6-9: **holds** or **does not hold** by the criterion written in its row
  (Fig. 9's rule: its own section below).
"""


VERDICT_KINDS = ("agrees", "differs", "not determined", "holds", "rejected", "met", "missed",
                 "does not hold")


def _kind(verdict: str) -> str:
    """The verdict's kind (its leading words, before any detail)."""
    return next((k for k in sorted(VERDICT_KINDS, key=len, reverse=True)
                 if verdict.startswith(k)), verdict)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def _verdict_lines(rows: list[Verdict], granmix: str = "granmix [95 % CI]") -> list[str]:
    return [f"| result | paper | {granmix} | verdict |", "|---|---|---|---|"] + [
        f"| {_cell(r.result)} | {_cell(r.paper)} | {_cell(r.granmix)} | {_cell(r.verdict)} |"
        for r in rows]


def verdict_tables(rows: list[Verdict]) -> list[str]:
    """Markdown: one table per section, sections in the order they first appear in ``rows``."""
    out: list[str] = []
    for section in dict.fromkeys(r.section for r in rows):
        out += ["", f"### {section}", "", *_verdict_lines([r for r in rows
                                                            if r.section == section])]
    return out


def _percent(x) -> str:
    return "-" if x is None else f"{x:.0%}"


def _shown_rows(scatter: dict, law: str) -> list[dict]:
    """Per geometry with points its row of all sizes, then each size class when it has two."""
    rows = [r for r in scatter["rows"] if r["law"] == law and r["n"]]
    classes = Counter(r["geometry"] for r in rows if r["dispersity"] != "all")
    return [r for r in rows if r["dispersity"] == "all" or classes[r["geometry"]] > 1]


def collapse_section(points, drawn: list[Path], rel: str) -> tuple[list[str], list[Verdict]]:
    """Markdown of the Fig. 9 section (docs/collapse.md#in-the-fidelity-report) and its two
    verdicts: the scatter of each geometry and size class about the paper's cubics."""
    scatter = collapse_scatter(points)
    verdicts = collapse_verdicts(scatter)
    shear = points[points["geometry"] == "simple_shear"]
    sweeps = ", ".join(f"{label} ({sizes})" for label, sizes in dict.fromkeys(
        zip(shear["label"], shear["dispersity"], strict=True))) or "none"
    lines = [f"## {FIG9_SECTION}", "",
             "The paper (sec. IV, Fig. 9): with eq. 34 the monodisperse and polydisperse data of "
             'simple shear, shear with gravity and the slope "could not be collapsed upon a '
             'single curve"; with eq. 35 it finds "all data points aligning on a master '
             'curve". Both cubics are those of the paper, fitted on its monodisperse simple '
             "shear.",
             "",
             "Points (docs/collapse.md#the-points): simple shear, one bulk point per run of the "
             f"campaign's sweeps of the reference grains, of one size or several ({sweeps}); "
             "gravity and slope, one per analysed bin (3 D43 from the plates left out; slope: "
             "the bottom half) that yields (I > 2 stderr), from the runs of the "
             "`--collapse-with` folders. Points of runs with warnings are not counted: "
             f"{scatter['left_out_flagged']} left out.", "",
             f"Rule (`granmix.rheology.fidelity.collapse_verdicts`): a group (one geometry, one "
             f"size class) is **on the curve** of a cubic when >= {CURVE_SHARE * 100:.0f} % of its "
             "points lie within 15 % of it (the cubic's mu within 15 % of the measured mu, "
             "Fig. 8's band); (a)'s claim **holds** when some group is off eq. 34's curve, "
             "(b)'s when every group is on eq. 35's; **not determined** while a geometry has no "
             "points; a verdict notes when granmix's own monodisperse simple shear (the "
             "paper's fitted data) is off the paper's curve. rms ln: of the ln residual "
             "r = ln(scaled mu) - cubic(ln I).", "",
             "| geometry | sizes | cubic | n | rms ln | within 5 % | within 15 % | on the "
             "curve |", "|---|---|---|---|---|---|---|---|"]
    for law, eq in (("kim_kamrin", "eq. 34"), ("modified", "eq. 35")):
        for r in _shown_rows(scatter, law):
            on = on_the_curve(r)
            lines.append(f"| {GEOMETRY_NAMES[r['geometry']]} | {r['dispersity']} | {eq} | "
                         f"{r['n']} | {r['rms_ln']:.3f} | {_percent(r['within_5pct'])} | "
                         f"{_percent(r['within_15pct'])} | {'yes' if on else 'no'} |")
    lines += ["", *_verdict_lines(verdicts, "granmix"), ""]
    for path in drawn:
        lines += ["**Fig. 9: (a) mu Theta^(1/6), (b) mu Theta^(1/6) / phi^2 against I, the "
                  "paper's cubics red; grey: runs with warnings, not counted**", "",
                  f"![{path.stem}]({rel}/{path.name})", ""]
    return lines, verdicts


def ratio_table(ratios: list[dict]) -> list[str]:
    """Markdown: paper / granmix of mu, granmix - paper of phi, granmix / paper of Theta."""
    out = ["| sweep | mu_p | n | I | mu paper / granmix: mean [min, max] | phi granmix - paper: "
           "mean (max abs) | Theta granmix / paper: mean [min, max] |",
           "|---|---|---|---|---|---|---|"]
    for r in ratios:
        theta = (f"{r['theta_ratio_mean']:.2f} [{r['theta_ratio_min']:.2f}, "
                 f"{r['theta_ratio_max']:.2f}]" if "theta_ratio_mean" in r else "-")
        out.append(f"| {r['sweep']} | {r['mu_p']:g} | {r['n']} | {r['I_min']:.2g}-{r['I_max']:.2g} "
                   f"| {r['mu_ratio_mean']:.3f} [{r['mu_ratio_min']:.3f}, {r['mu_ratio_max']:.3f}] "
                   f"| {r['phi_diff_mean']:+.4f} ({r['phi_diff_max_abs']:.4f}) | {theta} |")
    return out


def _campaign_facts(campaign_dir: Path, table, points) -> list[str]:
    """The campaign's size and cost from its runs (``table``) and state points (``points``)."""
    facts = [f"- runs: {len(table)} in {table['sweep'].nunique()} sweeps"]
    if len(points) < len(table):
        repeated = points[points["replicas"] > 1]
        facts.append(f"- state points: {len(points)}; {len(repeated)} of them run in "
                     f"{int(repeated['replicas'].max())} realisations (independent packings), "
                     "each such point the realisations' mean with its error widened by their "
                     "disagreement (docs/calibration.md#replicas)")
    meta = read_json_object(campaign_dir / "campaign.json")
    if meta is not None:
        facts.append(f"- profile: `{meta.get('profile')}`")
    st = read_json_object(campaign_dir / "campaign_status.json")
    if st is not None:
        wall = st.get("wall_seconds")
        if wall is not None:
            facts.append(f"- campaign wall time of its last session (all workers; a resumed "
                         f"campaign ran only its new jobs there): {wall / 3600:.2f} h")
        if st.get("failed"):
            facts.append(f"- failed jobs: {', '.join(st['failed'])}")
    records = ([read_json_object(campaign_dir / "sweeps" / stem / "runs" / job / "run.json")
                for stem, job in zip(table["sweep_config"], table["job"], strict=True)]
               if {"sweep_config", "job"} <= set(table.columns) else [])
    walls = [r.get("wall_time") for r in records if r is not None]
    if walls and all(isinstance(w, (int, float)) for w in walls):
        facts.append(f"- the runs' own wall times summed (one core each, whichever session ran "
                     f"them): {sum(walls) / 3600:.2f} core-hours")
    if "steady" in table:
        unsteady = table[~table["steady"].astype(bool)]
        facts.append(f"- runs not steady (kept, flagged): {len(unsteady)}")
    return facts


def write_fidelity_report(campaign_dir, out_md, *, table, doc: dict, laws: Laws | None,
                          command: str, figures: bool = True, geometry_points=None) -> Path:
    """Write ``out_md`` and, with ``figures``, the campaign figures (``<out_md stem>/*.png``
    beside it, linked from the page); returns the path of the page. With ``geometry_points``
    (:func:`granmix.rheology.collapse.collapse_points` of gravity and slope runs) the page
    gets the Fig. 9 section, its points joined by the campaign's simple shear
    (:func:`granmix.rheology.collapse.campaign_points`), and ``collapse_fig9.png``."""
    campaign_dir, out_md = Path(campaign_dir), Path(out_md)
    fig_dir = out_md.parent / out_md.stem
    rel = os.path.relpath(fig_dir, out_md.parent)
    runs, table = table, combine_replicas(table)  # one point per state point, as calibrated
    drawn = write_campaign_figures(table, fig_dir, laws=laws, formats=("png",)) if figures else []
    rows = all_verdicts(table, doc, laws)
    fig9: list[str] = []
    if geometry_points is not None:
        points = pd.concat([campaign_points(table), geometry_points], ignore_index=True)
        fig9, claims = collapse_section(points, write_collapse_figure(
            points, fig_dir, formats=("png",)) if figures else [], rel)
        rows += claims
    counts = Counter(_kind(r.verdict) for r in rows)
    lines = ["# Fidelity: how far granmix reproduces the paper", "",
             f"Generated by `{command}`; do not edit by hand (rerun the command). The "
             "interpretation of the differences (why mu and Theta differ) is "
             "docs/fidelity-mu.md's.", "", "## The campaign", "",
             *_campaign_facts(campaign_dir, runs, table), "",
             "Verdicts: " + ", ".join(f"{k} {counts[k]}" for k in VERDICT_KINDS if counts[k])
             + ".", "",
             "## Verdicts", "", RULES,
             *verdict_tables([r for r in rows if r.section != FIG9_SECTION]), "",
             "## mu, phi and Theta against the paper's laws, per monodisperse sweep", "",
             "The paper's values are its friction law (eqs. 16-21) at the sweep's mu_p and at "
             "granmix's I; the paper's Theta is eq. 34 solved for Theta with the paper's mu.", "",
             *ratio_table(paper_over_granmix(table)), "", *fig9]
    lines += ["## Figures", ""] if drawn else []
    for path in drawn:
        caption = FIGURE_CAPTIONS.get(path.stem, path.stem)
        lines += [f"**{caption}**", "", f"![{path.stem}]({rel}/{path.name})", ""]
    atomic_write_bytes(out_md, ("\n".join(lines) + "\n").encode())
    return out_md
