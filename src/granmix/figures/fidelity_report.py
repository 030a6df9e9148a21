"""The fidelity report: a markdown page of verdicts (:mod:`granmix.rheology.fidelity`) with the
campaign figures beside it (docs/fidelity.md is one, written by ``granmix fidelity``)."""

from __future__ import annotations

import os
from collections import Counter
from pathlib import Path

from granmix.figures.campaign_figures import write_campaign_figures
from granmix.rheology.fidelity import (
    OWN_MU_TOLERANCE,
    OWN_PHI_TOLERANCE,
    P_LEVEL,
    PHIC_TOLERANCE,
    Verdict,
    all_verdicts,
    paper_over_granmix,
)
from granmix.rheology.model import Laws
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
- a claim of Figs. 6-8: **holds** or **does not hold** by the criterion written in its row.
"""


VERDICT_KINDS = ("agrees", "differs", "not determined", "holds", "rejected", "met", "missed",
                 "does not hold")


def _kind(verdict: str) -> str:
    """The verdict's kind (its leading words, before any detail)."""
    return next((k for k in sorted(VERDICT_KINDS, key=len, reverse=True)
                 if verdict.startswith(k)), verdict)


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def verdict_tables(rows: list[Verdict]) -> list[str]:
    """Markdown: one table per section, sections in the order they first appear in ``rows``."""
    order = list(dict.fromkeys(r.section for r in rows))
    rows = sorted(rows, key=lambda r: order.index(r.section))  # stable: rows keep their order
    out: list[str] = []
    section = None
    for r in rows:
        if r.section != section:
            section = r.section
            out += ["", f"### {section}", "", "| result | paper | granmix [95 % CI] | verdict |",
                    "|---|---|---|---|"]
        out.append(f"| {_cell(r.result)} | {_cell(r.paper)} | {_cell(r.granmix)} | "
                   f"{_cell(r.verdict)} |")
    return out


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


def _campaign_facts(campaign_dir: Path, table) -> list[str]:
    facts = [f"- runs: {len(table)} in {table['sweep'].nunique()} sweeps"]
    meta = read_json_object(campaign_dir / "campaign.json")
    if meta is not None:
        facts.append(f"- profile: `{meta.get('profile')}`")
    st = read_json_object(campaign_dir / "campaign_status.json")
    if st is not None:
        wall = st.get("wall_seconds")
        if wall is not None:
            facts.append(f"- campaign wall time (this command's session, all workers): "
                         f"{wall / 3600:.2f} h")
        if st.get("failed"):
            facts.append(f"- failed jobs: {', '.join(st['failed'])}")
    if "steady" in table:
        unsteady = table[~table["steady"].astype(bool)]
        facts.append(f"- runs not steady (kept, flagged): {len(unsteady)}")
    return facts


def write_fidelity_report(campaign_dir, out_md, *, table, doc: dict, laws: Laws | None,
                          command: str, figures: bool = True) -> Path:
    """Write ``out_md`` and, with ``figures``, the campaign figures (``<out_md stem>/*.png``
    beside it, linked from the page); returns the path of the page."""
    campaign_dir, out_md = Path(campaign_dir), Path(out_md)
    fig_dir = out_md.parent / out_md.stem
    drawn = write_campaign_figures(table, fig_dir, laws=laws, formats=("png",)) if figures else []
    rows = all_verdicts(table, doc, laws)
    counts = Counter(_kind(r.verdict) for r in rows)
    lines = ["# Fidelity: how far granmix reproduces the paper", "",
             f"Generated by `{command}`; do not edit by hand (rerun the command). The "
             "interpretation of the differences (why mu and Theta differ) is "
             "docs/fidelity-mu.md's.", "", "## The campaign", "",
             *_campaign_facts(campaign_dir, table), "",
             "Verdicts: " + ", ".join(f"{k} {counts[k]}" for k in VERDICT_KINDS if counts[k])
             + ".", "",
             "## Verdicts", "", RULES, *verdict_tables(rows), "",
             "## mu, phi and Theta against the paper's laws, per monodisperse sweep", "",
             "The paper's values are its friction law (eqs. 16-21) at the sweep's mu_p and at "
             "granmix's I; the paper's Theta is eq. 34 solved for Theta with the paper's mu.", "",
             *ratio_table(paper_over_granmix(table)), ""]
    rel = os.path.relpath(fig_dir, out_md.parent)
    lines += ["## Figures", ""] if drawn else []
    for path in drawn:
        caption = FIGURE_CAPTIONS.get(path.stem, path.stem)
        lines += [f"**{caption}**", "", f"![{path.stem}]({rel}/{path.name})", ""]
    atomic_write_bytes(out_md, ("\n".join(lines) + "\n").encode())
    return out_md
