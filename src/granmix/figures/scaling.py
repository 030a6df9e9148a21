"""Scaling plots (paper Figs. 6, 7, 9) and mu predicted by the modified law against the
measured mu with 5 % and 15 % lines (paper Fig. 8)."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from granmix.figures.style import (
    LABEL_I,
    PAPER_RED,
    SQUARE_PANEL_SIZE,
    Series,
    errorbar_note,
    log_span,
    new_figure,
    panel_title,
)
from granmix.rheology.model import MODIFIED_CUBIC, SCALING_EXPONENT
from granmix.rheology.scaling_fits import (
    CUBIC_NAMES,
    PAPER_CUBICS,
    PAPER_MU_LIMIT,
    cubic,
    mu_prediction_stats,
    scaled_relative_error,
    scaled_stress_ratio,
)

EQUATION = {"kim_kamrin": "(34)", "modified": "(35)"}
TITLES = {"kim_kamrin": "Kim-Kamrin scaling", "modified": "modified scaling"}


def _p_text(p: float) -> str:
    return "1/6" if abs(p - 1.0 / 6.0) < 1e-12 else f"{p:.3g}"


def scaling_symbol(law: str, p: float = SCALING_EXPONENT, f_of_I: bool = False) -> str:
    """mu Theta^p or mu Theta^p / phi^2 in mathtext (``= f(I)`` appended if f_of_I)."""
    core = rf"\mu\,\Theta^{{{_p_text(p)}}}" + (r"/\phi^2" if law == "modified" else "")
    return f"${core}" + (" = f(I)$" if f_of_I else "$")


def _fitted_cubic(fit: Mapping | None, law: str, p: float):
    """The sweep's fitted cubic with this fixed p, or None."""
    try:
        entry = fit["scaling"][law]["p_fixed"]
    except (KeyError, TypeError):
        return None
    if abs(float(entry["p"]["value"]) - p) > 1e-12:
        return None
    return tuple(float(entry[k]["value"]) for k in CUBIC_NAMES)


def plot_scaling(series: list[Series], fits: Mapping[str, Mapping], *, law: str,
                 p: float = SCALING_EXPONENT) -> Figure:
    """mu Theta^p (Kim-Kamrin) or mu Theta^p / phi^2 (modified) against I, log-log, with the
    paper's cubic in red (eq. 34 or 35) and each sweep's fitted cubic dashed."""
    fig, (ax,) = new_figure(1)
    drawn = [s for s in series if s.Theta is not None]
    I_line = log_span([s.I for s in drawn])
    points, lines = [], []
    for s in drawn:
        y = scaled_stress_ratio(s.mu, s.Theta, s.phi, law=law, p=p)
        rel = scaled_relative_error(s.mu, s.Theta, s.phi, mu_err=s.mu_err,
                                    Theta_err=s.Theta_err, phi_err=s.phi_err, law=law, p=p)
        points.append(ax.errorbar(s.I, y, yerr=None if rel is None else y * rel, xerr=s.I_err,
                                  linestyle="none", markersize=5, markerfacecolor="none",
                                  capsize=2, elinewidth=0.8, label=s.label, **s.style()))
        coeffs = _fitted_cubic(fits.get(s.label), law, p)
        if coeffs is not None:
            ax.plot(I_line, np.exp(cubic(np.log(I_line), coeffs)), color=s.colour, lw=1.0,
                    ls="--")
    if any(_fitted_cubic(fits.get(s.label), law, p) is not None for s in drawn):
        colour = drawn[0].colour if len(drawn) == 1 else "0.35"
        lines.append(Line2D([], [], color=colour, lw=1.0, ls="--",
                            label=r"fitted cubic in $\ln I$" + ("" if len(drawn) == 1 else
                                                            " (colour of the sweep)")))
    if abs(p - SCALING_EXPONENT) < 1e-12:  # the paper's cubic holds for p = 1/6 only
        lines += ax.plot(I_line, np.exp(cubic(np.log(I_line), PAPER_CUBICS[law])),
                         color=PAPER_RED, lw=1.8, label=f"paper, eq. {EQUATION[law]}",
                         zorder=5)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(LABEL_I)
    ax.set_ylabel(f"{scaling_symbol(law, p)} [-]")
    panel_title(ax, "", f"{TITLES[law]}: {scaling_symbol(law, p, f_of_I=True)}")
    ax.legend(handles=points + lines, loc="best", fontsize="small", framealpha=0.9,
              title=errorbar_note(drawn, "I", "mu", "phi", "Theta"), title_fontsize="small")
    return fig


def plot_mu_prediction(series: list[Series], *, p: float = SCALING_EXPONENT,
                       coeffs=MODIFIED_CUBIC) -> Figure:
    """mu predicted from (I, Theta, phi) by the modified law against the measured mu, with the
    +-5 % (red) and +-15 % (black) lines of the paper's Fig. 8."""
    fig, (ax,) = new_figure(1, SQUARE_PANEL_SIZE)
    drawn = [s for s in series if s.Theta is not None]
    preds, points = [], []
    for s in drawn:
        pred = s.phi**2 * np.exp(cubic(np.log(s.I), coeffs)) / s.Theta**p
        preds.append(pred)
        # the prediction's own error, from Theta and phi (mu's error is on the x axis)
        rel = scaled_relative_error(s.mu, s.Theta, s.phi, Theta_err=s.Theta_err,
                                    phi_err=s.phi_err, law="modified", p=p)
        points.append(ax.errorbar(s.mu, pred, xerr=s.mu_err,
                                  yerr=None if rel is None else pred * rel, linestyle="none",
                                  markersize=5, markerfacecolor="none", capsize=2,
                                  elinewidth=0.8, label=s.label, **s.style()))
    mu_all = np.concatenate([s.mu for s in drawn])
    pred_all = np.concatenate(preds)
    hi = 1.05 * max(mu_all.max(), pred_all.max())
    lo = 0.95 * min(mu_all.min(), pred_all.min())
    x = np.array([lo, hi])
    lines = ax.plot(x, x, color="0.4", lw=1.0, label="1:1")
    for frac, colour in ((0.05, PAPER_RED), (0.15, "k")):
        lines += ax.plot(x, (1 + frac) * x, color=colour, lw=1.0, ls="--",
                         label=f"$\\pm${frac:.0%}")
        ax.plot(x, (1 - frac) * x, color=colour, lw=1.0, ls="--")
    if lo < PAPER_MU_LIMIT < hi:
        lines.append(ax.axvline(PAPER_MU_LIMIT, color="0.5", lw=0.8, ls=":",
                                label=rf"$\mu$ = {PAPER_MU_LIMIT}: paper's law holds below"))
    columns = [np.concatenate([getattr(s, k) for s in drawn]) for k in ("I", "Theta", "phi")]
    summary = []
    for text, mu_max in (("all", None), (rf"$\mu$ < {PAPER_MU_LIMIT}", PAPER_MU_LIMIT)):
        st = mu_prediction_stats(columns[0], mu_all, columns[1], columns[2], coeffs=coeffs,
                                 p=p, mu_max=mu_max)
        if st["n"]:
            summary.append(f"{text} (n = {st['n']}): {st['within_5pct']:.0%} in 5 %, "
                           f"{st['within_15pct']:.0%} in 15 %")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, hi)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(r"$\mu$ (DEM) [-]")
    ax.set_ylabel(r"$\mu$ (model) $= \phi^2 f(I)/\Theta^{" + _p_text(p) + "}$ [-]")
    which = "eq. (35)" if tuple(coeffs) == tuple(MODIFIED_CUBIC) else "fitted f(I)"
    panel_title(ax, "", f"modified scaling, {which}: model vs DEM")
    # Lines and the summary at the upper left, sweeps at the lower right: the two corners
    # that points near the 1:1 line leave empty.
    ax.add_artist(ax.legend(handles=lines, loc="upper left", fontsize="x-small",
                            framealpha=0.9, title="\n".join(summary),
                            title_fontsize="x-small"))
    ax.legend(handles=points, loc="lower right", fontsize="x-small", framealpha=0.9,
              title=errorbar_note(drawn, "mu", "phi", "Theta"), title_fontsize="x-small")
    return fig
