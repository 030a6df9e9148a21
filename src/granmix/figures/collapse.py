"""The three-geometry collapse (paper Fig. 9) and the non-locality profile of a gravity bed
(docs/collapse.md).

- :func:`plot_collapse`: (a) mu Theta^(1/6) and (b) mu Theta^(1/6) / phi^2 against I (log
  axes), simple shear, gravity and slope points told apart by the marker, monodisperse filled
  and polydisperse hollow, the paper's cubics (eqs. 34 and 35) in red, each panel's scatter per
  geometry (:func:`granmix.rheology.collapse.collapse_scatter`) in its legend;
- :func:`plot_nonlocal_profile`: a gravity (or slope) run's measured gammadot(y) against the
  prediction of the local mu(I) law (:mod:`granmix.rheology.nonlocal_check`), and mu(y)
  beside the law's yield ratio mu1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from granmix.figures.scaling import EQUATION, scaling_symbol
from granmix.figures.style import (
    COLOURS,
    ERRORBAR_NOTE,
    FLAGGED_COLOUR,
    FORMATS,
    LABEL_I,
    PAPER_RED,
    log_span,
    new_figure,
    panel_title,
    save,
)
from granmix.rheology.collapse import (
    GEOMETRIES,
    GEOMETRY_NAMES,
    collapse_scatter,
    finished_runs,
    has_runs,
)
from granmix.rheology.nonlocal_check import local_prediction
from granmix.rheology.scaling_fits import PAPER_CUBICS, SCALING_LAWS, cubic, scaled_stress_ratio

GEOMETRY_STYLE = {g: (marker, colour, GEOMETRY_NAMES[g]) for g, marker, colour in (
    ("simple_shear", "o", COLOURS[0]), ("gravity", "s", COLOURS[1]), ("slope", "^", COLOURS[2]))}
COLLAPSE_FIGURE = "collapse_fig9"
NONLOCAL_PREFIX = "nonlocal_"


def _scatter_text(scatter: dict, law: str) -> str:
    lines = []
    for row in scatter["rows"]:
        if row["law"] == law and row["dispersity"] == "all" and row["n"]:
            lines.append(f"{GEOMETRY_STYLE[row['geometry']][2]} (n = {row['n']}): rms ln "
                         f"{row['rms_ln']:.3f}, {row['within_15pct']:.0%} in 15 %")
    return "\n".join(lines)


def plot_collapse(points, *, include_flagged: bool = False) -> Figure:
    """Paper Fig. 9 from collapse points (:func:`granmix.rheology.collapse.collapse_points`)."""
    scatter = collapse_scatter(points, include_flagged=include_flagged)
    doubtful = points.iloc[0:0]
    if "flagged" in points.columns and not include_flagged:
        bad = points["flagged"].fillna(False).astype(bool)
        points, doubtful = points[~bad], points[bad]
    fig, axes = new_figure(2)
    I_line = log_span([points["I"].to_numpy(float), doubtful["I"].to_numpy(float)])
    for letter, ax, law in zip("ab", axes, SCALING_LAWS, strict=True):
        handles = []
        for geometry in GEOMETRIES:
            marker, colour, name = GEOMETRY_STYLE[geometry]
            for disp, fill in (("mono", "full"), ("poly", "none"), ("unknown", "left")):
                sel = (points["geometry"] == geometry) & (points["dispersity"] == disp)
                sub = points[sel]
                if not len(sub):
                    continue
                y = scaled_stress_ratio(sub["mu"], sub["Theta"], sub["phi"], law=law)
                text = "sizes not recorded" if disp == "unknown" else f"{disp}disperse"
                handles.append(ax.plot(sub["I"], y, linestyle="none", marker=marker,
                                       color=colour, fillstyle=fill, markersize=5,
                                       alpha=0.8, label=f"{name}, {text}")[0])
        if len(doubtful):
            y = scaled_stress_ratio(doubtful["mu"], doubtful["Theta"], doubtful["phi"], law=law)
            handles += ax.plot(doubtful["I"], y, linestyle="none", marker=".",
                               color=FLAGGED_COLOUR, label=f"runs with warnings, not counted "
                                                           f"({len(doubtful)} points)")
        handles += ax.plot(I_line, np.exp(cubic(np.log(I_line), PAPER_CUBICS[law])),
                           color=PAPER_RED, lw=1.8, zorder=5,
                           label=f"paper, eq. {EQUATION[law]} (monodisperse simple shear)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(LABEL_I)
        ax.set_ylabel(f"{scaling_symbol(law)} [-]")
        panel_title(ax, letter, scaling_symbol(law, f_of_I=True))
        ax.legend(handles=handles, loc="upper left", fontsize="x-small", framealpha=0.9,
                  title=_scatter_text(scatter, law) or None, title_fontsize="x-small")
    fig.suptitle("local points: analysed bins of gravity and slope beds (walls excluded); "
                 "simple shear: one bulk value per run", fontsize="small")
    return fig


def plot_nonlocal_profile(prediction: dict, *, bottom_y: float, D43: float, mu1: float,
                          title: str = "") -> Figure:
    """(a) measured |gammadot| and the local law's gammadot against height above the bottom
    plate [D43]; bins where the law predicts no flow (mu <= mu1) marked on the left axis;
    (b) the measured stress ratio and the law's mu1."""
    fig, (ax, ax_mu) = new_figure(2)
    h = (prediction["y"] - bottom_y) / D43
    rate, err, local = prediction["gammadot"], prediction["gammadot_stderr"], \
        prediction["gammadot_local"]
    ok = np.isfinite(rate) & (rate > 0)
    ax.errorbar(rate[ok], h[ok], xerr=np.where(np.isfinite(err), err, 0.0)[ok], marker="o",
                ls="none", color=COLOURS[0], markersize=4, capsize=2, lw=1.0,
                label="measured (DEM, CG)")
    flows = np.isfinite(local) & (local > 0)
    ax.plot(np.where(flows, local, np.nan), h, "-", color=PAPER_RED, lw=1.6,
            label=r"local $\mu(I)$ law: $I(\mu)\sqrt{P/\rho_s}/D_{43}$")
    handles, _ = ax.get_legend_handles_labels()
    frozen = np.isfinite(local) & (local == 0)
    if frozen.any() and ok.any():
        x_left = 0.5 * np.nanmin(np.concatenate([rate[ok], local[flows]]))
        ax.plot(np.full(frozen.sum(), x_left), h[frozen], linestyle="none", marker="x",
                color=PAPER_RED)
        handles.append(Line2D([], [], linestyle="none", marker="x", color=PAPER_RED,
                              label=rf"$\mu \leq \mu_1$: local law predicts no flow "
                                    f"({frozen.sum()} bins)"))
    ax.set_xscale("log")
    ax.set_xlabel(r"shear rate $\dot\gamma$ [1/s]")
    ax.set_ylabel(r"height above the bottom plate $(y - y_b)/D_{43}$")
    panel_title(ax, "a", "measured against local rheology")
    ax.legend(handles=handles, loc="best", fontsize="x-small", title=ERRORBAR_NOTE,
              title_fontsize="x-small")
    ax_mu.plot(prediction["mu"], h, "o-", color=COLOURS[0], markersize=4, lw=1.0,
               label=f"measured {prediction['mu_column']}")
    ax_mu.axvline(mu1, color=PAPER_RED, ls="--", lw=1.0, label=rf"$\mu_1$ = {mu1:.3g}")
    ax_mu.set_xlabel(r"stress ratio [-]")
    panel_title(ax_mu, "b", "stress ratio against the yield ratio")
    ax_mu.legend(loc="best", fontsize="x-small")
    if title:
        fig.suptitle(title, fontsize="small")
    return fig


def write_collapse_figure(points, out_dir, formats=FORMATS) -> list[Path]:
    """Draw :func:`plot_collapse` to ``out_dir/collapse_fig9.<fmt>``."""
    return save(plot_collapse(points), Path(out_dir), COLLAPSE_FIGURE, formats)


def write_nonlocal_figures(folders, law: dict, out_dir, formats=FORMATS) -> list[Path]:
    """One :func:`plot_nonlocal_profile` per finished gravity run under ``folders``
    (``out_dir/nonlocal_<job>.<fmt>``); ``law`` from
    :func:`granmix.rheology.nonlocal_check.law_of_fit`."""
    from granmix.core.errors import InputError

    paths: list[Path] = []
    for run, info, summary in finished_runs([f for f in folders if has_runs(f)]):
        if summary.get("mode") != "gravity" or not summary.get("local"):
            continue
        pred = local_prediction(summary["local"], law, D43=float(summary["D43"]),
                                rho_s=float(summary["rho_s"]))
        bottom = float(summary.get("y_analysed", [pred["y"].min()])[0]) \
            - float(summary.get("wall_exclusion") or 0.0)
        title = f"{info.get('label') or ''} {run.name}: below yield {pred['below_yield']} " \
                f"bins, no solution (mu >= mu2) {pred['no_solution']} bins"
        fig = plot_nonlocal_profile(pred, bottom_y=bottom, D43=float(summary["D43"]),
                                    mu1=law["mu1"], title=title.strip())
        paths.extend(save(fig, Path(out_dir), f"{NONLOCAL_PREFIX}{run.name}", formats))
    if not paths:
        raise InputError("DIR", ", ".join(map(str, folders)),
                         "folders with at least one finished gravity run (cell.gravity = "
                         "'vertical', coarse-grained by granmix cg)")
    return paths
