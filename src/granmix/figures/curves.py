"""mu(I) and phi(I): data with error bars, the fitted laws and the paper's curves
(paper Figs. 2-5, panels a and b)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from granmix.figures.style import (
    FLAGGED_COLOUR,
    FLAGGED_LABEL,
    LABEL_I,
    LABEL_MU,
    LABEL_PHI,
    Series,
    errorbar_note,
    log_span,
    new_figure,
    panel_title,
)
from granmix.rheology.model import PARAM_NAMES, RheologyParams

FIT_LABELS = {"mu": "fit, eq. (8)", "phi": "fit, eq. (9)"}
_SYMBOLS = {"mu1": r"\mu_1", "mu2": r"\mu_2", "I0": "I_0", "phic": r"\phi_c", "a": "a",
            "gamma": r"\gamma"}


def fitted_params(fit: Mapping | None) -> RheologyParams | None:
    """The six fitted values of a ``fit.json`` dict, or None when absent."""
    if not fit or any(fit.get(k) is None for k in PARAM_NAMES):
        return None
    return RheologyParams(**{k: float(fit[k]["value"]) for k in PARAM_NAMES})


def _param_lines(fit: Mapping, names) -> list[str]:
    """'fit, 95 % CI:' then one 'symbol = value [lo, hi]' line per parameter."""
    lines = ["fitted value [95 % CI]:"]
    for k in names:
        ci = fit[k].get("ci95")
        interval = (f"[{ci[0]:.4f}, {ci[1]:.4f}]" if ci and None not in ci
                    else "[no interval: fit on a bound]")
        flag = " not determined" if fit[k].get("determined") is False else ""
        lines.append(f"${_SYMBOLS[k]}$ = {fit[k]['value']:.4f} {interval}{flag}")
    return lines


def _pick(err, rows):
    return None if err is None else err[rows]


def plot_mu_phi_of_I(series: list[Series], fits: Mapping[str, Mapping],
                     references: Mapping[str, tuple[RheologyParams, str]]) -> Figure:
    """Two panels: (a) mu(I), (b) phi(I), log I axis as in the paper.

    Each sweep (label) gets its colour and marker; solid lines are the fits of that sweep,
    dashed lines the paper's laws (one black line when every sweep has the same reference).
    """
    fig, (ax_mu, ax_phi) = new_figure(2)
    I_line = log_span([s.I for s in series])
    one_reference = len({references[s.label][0] for s in series}) == 1
    any_flagged = False
    for s in series:
        bad = s.flagged if s.flagged is not None else np.zeros(len(s.I), bool)
        any_flagged |= bool(bad.any())
        for ax, y, err in ((ax_mu, s.mu, s.mu_err), (ax_phi, s.phi, s.phi_err)):
            for rows, colour in ((~bad, s.colour), (bad, FLAGGED_COLOUR)):
                if rows.any():
                    ax.errorbar(s.I[rows], y[rows], yerr=_pick(err, rows),
                                xerr=_pick(s.I_err, rows), linestyle="none", markersize=5,
                                markerfacecolor="none", capsize=2, elinewidth=0.8,
                                **{**s.style(), "color": colour})
        fitted = fitted_params(fits.get(s.label))
        if fitted is not None:
            ax_mu.plot(I_line, fitted.mu(I_line), color=s.colour, lw=1.8, alpha=0.75)
            ax_phi.plot(I_line, fitted.phi(I_line), color=s.colour, lw=1.8, alpha=0.75)
        if not one_reference:
            ref = references[s.label][0]
            # on top of the fits (zorder), so that a paper curve close to a fit stays visible
            ax_mu.plot(I_line, ref.mu(I_line), color=s.colour, lw=1.1, ls="--", zorder=3)
            ax_phi.plot(I_line, ref.phi(I_line), color=s.colour, lw=1.1, ls="--", zorder=3)
    if one_reference:
        ref, ref_text = references[series[0].label]
        ax_mu.plot(I_line, ref.mu(I_line), color="k", lw=1.1, ls="--", zorder=3)
        ax_phi.plot(I_line, ref.phi(I_line), color="k", lw=1.1, ls="--", zorder=3)
    else:
        ref_text = "paper model (colour of the sweep)"

    handles = [Line2D([], [], linestyle="none", markerfacecolor="none", markersize=6,
                      label=s.label, **s.style()) for s in series]
    if any_flagged:
        handles.append(Line2D([], [], linestyle="none", markerfacecolor="none", markersize=6,
                              marker="o", color=FLAGGED_COLOUR, label=FLAGGED_LABEL))
    line_colour = series[0].colour if len(series) == 1 else "0.35"
    single_fit = fits.get(series[0].label) if len(series) == 1 else None
    for ax, which, names in ((ax_mu, "mu", PARAM_NAMES[:3]),
                             (ax_phi, "phi", PARAM_NAMES[3:])):
        several = "" if len(series) == 1 else " (colour of the sweep)"
        extra = [Line2D([], [], color=line_colour, lw=1.8, alpha=0.75,
                        label=FIT_LABELS[which] + several),
                 Line2D([], [], color="k" if one_reference else "0.35", lw=1.1, ls="--",
                        label=ref_text)]
        if fitted_params(single_fit) is not None:
            # The fitted values go inside the legend box, clear of the data.
            extra += [Line2D([], [], linestyle="none", label=text)
                      for text in _param_lines(single_fit, names)]
        # "best": mu(I) rising and phi(I) falling leave the upper (lower) left empty, but
        # data that do not follow the laws must not hide behind the legend either
        ax.legend(handles=handles + extra, loc="best",
                  fontsize="small", framealpha=0.9, handlelength=1.8,
                  title=errorbar_note(series, "I", which), title_fontsize="small")
        ax.set_xscale("log")
        ax.set_xlabel(LABEL_I)
    ax_mu.set_ylabel(LABEL_MU)
    ax_phi.set_ylabel(LABEL_PHI)
    panel_title(ax_mu, "a", "stress ratio")
    panel_title(ax_phi, "b", "solid fraction")
    return fig
