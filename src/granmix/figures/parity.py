"""Parity plots: model against DEM data with the 95 % band of the linear fit
(paper Figs. 2-5, panels c and d)."""

from __future__ import annotations

from collections.abc import Callable, Mapping

import numpy as np
from matplotlib.figure import Figure

from granmix.figures.style import (
    PAPER_RED,
    SQUARE_PANEL_SIZE,
    Series,
    errorbar_note,
    new_figure,
    panel_title,
)
from granmix.rheology.model import RheologyParams
from granmix.rheology.parity_line import fit_line

MIN_POINTS_FOR_LINE = 3  # a line and its band need n - 2 >= 1 degrees of freedom


def _limits(*arrays, pad=0.04):
    v = np.concatenate([np.asarray(a, float) for a in arrays])
    lo, hi = float(np.min(v)), float(np.max(v))
    span = hi - lo if hi > lo else max(abs(hi), 1e-3)
    return lo - pad * span, hi + pad * span


def line_equation(slope: float, intercept: float) -> str:
    sign = "-" if intercept < 0 else "+"
    return f"y = {slope:.3f} x {sign} {abs(intercept):.3f}"


def _parity_panel(ax, series, model_of: Callable[[Series], np.ndarray], which: str,
                  symbol: str, model_name: str) -> None:
    """Points of every sweep, the 1:1 line, the linear fit of all points and its band.

    Two legends: the lines at the upper left and the sweeps at the lower right, the two
    corners that points on a parity plot leave empty.
    """
    data = [getattr(s, which) for s in series]
    models = [model_of(s) for s in series]
    points = [ax.errorbar(getattr(s, which), y, xerr=getattr(s, f"{which}_err"),
                          linestyle="none", markersize=5, markerfacecolor="none", capsize=2,
                          elinewidth=0.8, label=s.label, **s.style())
              for s, y in zip(series, models, strict=True)]
    x_all, y_all = np.concatenate(data), np.concatenate(models)
    lim = _limits(x_all, y_all)
    lines = ax.plot(lim, lim, color="k", lw=1.0, ls="--", label="1:1", zorder=4)
    if x_all.size >= MIN_POINTS_FOR_LINE and np.ptp(x_all) > 0:
        line = fit_line(x_all, y_all)
        xs = np.linspace(*lim, 100)
        lo, hi = line.band(xs)
        lines += ax.plot(xs, line(xs), color=PAPER_RED, lw=1.2,
                         label=f"linear fit {line_equation(line.slope, line.intercept)}\n"
                               f"$R^2$ = {line.r2:.3f}, n = {line.n}")
        lines += ax.plot(xs, lo, color=PAPER_RED, lw=1.0, ls=":",
                         label="95 % confidence band\nof the linear fit")
        ax.plot(xs, hi, color=PAPER_RED, lw=1.0, ls=":")
    ax.set_xlim(lim)
    ax.set_ylim(lim)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(rf"${symbol}$ (DEM) [-]")
    ax.set_ylabel(rf"${symbol}$ ({model_name}) [-]")
    ax.add_artist(ax.legend(handles=lines, loc="upper left", fontsize="small",
                            framealpha=0.9))
    ax.legend(handles=points, loc="lower right", fontsize="small", framealpha=0.9,
              title=errorbar_note(series, which), title_fontsize="small")


def plot_parity(series: list[Series], params: Mapping[str, RheologyParams],
                model_name: str) -> Figure:
    """Two panels: (c) mu model vs data, (d) phi model vs data.

    ``params[label]`` gives the law of each sweep (the paper's model or the sweep's own fit);
    sweeps without an entry are left out. The model is evaluated at the measured I.
    """
    drawn = [s for s in series if params.get(s.label) is not None]
    fig, (ax_mu, ax_phi) = new_figure(2, SQUARE_PANEL_SIZE)
    if not drawn:
        for ax in (ax_mu, ax_phi):
            ax.text(0.5, 0.5, "no model to compare", ha="center", transform=ax.transAxes)
        return fig
    _parity_panel(ax_mu, drawn, lambda s: params[s.label].mu(s.I), "mu", r"\mu", model_name)
    _parity_panel(ax_phi, drawn, lambda s: params[s.label].phi(s.I), "phi", r"\phi",
                  model_name)
    panel_title(ax_mu, "c", f"stress ratio: {model_name} vs DEM")
    panel_title(ax_phi, "d", f"solid fraction: {model_name} vs DEM")
    return fig

