"""Figures of a campaign in the paper's style, with a calibration's curves beside the paper's.

:func:`write_campaign_figures` draws, from a campaign table (docs/calibration.md):

- ``family_<name>``: mu(I) and phi(I) of every sweep of one family (monodisperse, density,
  friction and size mixtures; paper Figs. 2-5 a, b): each sweep's data, the paper's closed-form
  curve of its mixture (dashed) and the calibrated one (solid);
- ``parity_paper_model`` / ``parity_calibration``: either model against DEM, all runs, with
  the linear fit and its 95 % band (Figs. 2-5 c, d);
- ``scaling_kim_kamrin`` / ``scaling_modified``: both scalings of all runs with the paper's
  cubic (red) and the calibrated one (black) (Figs. 6, 7, 9);
- ``mu_prediction`` (and ``mu_prediction_calibration``): mu from (I, Theta, phi) by the
  modified law with the paper's (and the calibrated) cubic against DEM (Fig. 8).

A sweep whose mixture needs a law the calibration lacks is drawn with the paper's curve only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from granmix.core.errors import InputError
from granmix.figures.parity import plot_parity
from granmix.figures.scaling import TITLES, plot_mu_prediction, scaling_symbol
from granmix.figures.style import (
    FORMATS,
    LABEL_I,
    LABEL_MU,
    LABEL_PHI,
    PAPER_RED,
    Series,
    log_span,
    new_figure,
    panel_title,
    save,
    series_of,
)
from granmix.materials import Mixture
from granmix.rheology.calibration_table import (
    FAMILIES,
    classify,
    phases_mixture,
    sweep_mixtures,
)
from granmix.rheology.model import PAPER_LAWS, Laws, RheologyParams, mixture_params
from granmix.rheology.scaling_fits import PAPER_CUBICS, cubic, scaled_stress_ratio

FAMILY_TITLES = {"monodisperse": "monodisperse", "density_mixture": "density mixtures",
                 "friction_mixture": "friction mixtures", "size_mixture": "size mixtures",
                 "other": "other mixtures"}


def sweep_mixture(phases_json: str) -> Mixture:
    """The Mixture of a campaign row's ``phases`` column."""
    return phases_mixture("campaign table", phases_json)


def _params(mix: Mixture, laws: Laws | None) -> RheologyParams | None:
    if laws is None:
        return None
    try:
        return mixture_params(mix, laws=laws)
    except InputError:  # the calibration lacks a law this mixture needs: no curve
        return None


def _family_figure(series: list[Series], paper, calibrated, title: str) -> Figure:
    fig, (ax_mu, ax_phi) = new_figure(2)
    I_line = log_span([s.I for s in series])
    for s in series:
        for ax, y, err, name in ((ax_mu, s.mu, s.mu_err, "mu"),
                                 (ax_phi, s.phi, s.phi_err, "phi")):
            ax.errorbar(s.I, y, yerr=err, linestyle="none", markersize=5,
                        markerfacecolor="none", capsize=2, elinewidth=0.8, label=s.label,
                        **s.style())
            ax.plot(I_line, getattr(paper[s.label], name)(I_line), color=s.colour, lw=1.0,
                    ls="--")
            if calibrated.get(s.label) is not None:
                ax.plot(I_line, getattr(calibrated[s.label], name)(I_line), color=s.colour,
                        lw=1.6, alpha=0.8)
    keys = [Line2D([], [], color="0.35", lw=1.0, ls="--", label="paper's laws")]
    if any(v is not None for v in calibrated.values()):
        keys.append(Line2D([], [], color="0.35", lw=1.6, label="calibrated laws"))
    for ax, label, letter, what in ((ax_mu, LABEL_MU, "a", "stress ratio"),
                                    (ax_phi, LABEL_PHI, "b", "solid fraction")):
        handles, _ = ax.get_legend_handles_labels()
        ax.legend(handles=handles + keys, loc="best", fontsize="small", framealpha=0.9)
        ax.set_xscale("log")
        ax.set_xlabel(LABEL_I)
        ax.set_ylabel(label)
        panel_title(ax, letter, f"{what}, {title}")
    return fig


def _scaling_figure(series: list[Series], law: str, laws: Laws | None, p: float) -> Figure:
    fig, (ax,) = new_figure(1)
    drawn = [s for s in series if s.Theta is not None]
    I_line = log_span([s.I for s in drawn])
    for s in drawn:
        ax.plot(s.I, scaled_stress_ratio(s.mu, s.Theta, s.phi, law=law, p=p), linestyle="none",
                markersize=5, markerfacecolor="none", label=s.label, **s.style())
    L = np.log(I_line)
    ax.plot(I_line, np.exp(cubic(L, PAPER_CUBICS[law])), color=PAPER_RED, lw=1.8,
            label=f"paper, eq. {'(34)' if law == 'kim_kamrin' else '(35)'}", zorder=5)
    own = None if laws is None else getattr(laws, f"{law}_cubic")
    if own is not None:
        ax.plot(I_line, np.exp(cubic(L, own)), color="k", lw=1.4, ls="-.",
                label="calibrated cubic", zorder=6)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(LABEL_I)
    ax.set_ylabel(f"{scaling_symbol(law, p)} [-]")
    panel_title(ax, "", f"{TITLES[law]}: {scaling_symbol(law, p, f_of_I=True)}")
    ax.legend(loc="best", fontsize="x-small", framealpha=0.9, ncol=2)
    return fig


def write_campaign_figures(table, out_dir, *, laws: Laws | None = None,
                           formats=FORMATS) -> list[Path]:
    """Draw the campaign figures (module docstring) under ``out_dir``; returns the paths.

    Parameters
    ----------
    table : pandas.DataFrame
        A campaign table (``granmix campaign``'s ``campaign.parquet``).
    laws : Laws, optional
        A calibration (:func:`granmix.rheology.calibration_file.load_laws`); without it only
        the paper's curves are drawn.
    """
    sweeps = classify(table)
    series = {s.label: s for s in series_of(table, label_column="sweep")}
    mixtures = sweep_mixtures(table, sweeps)
    paper = {k: mixture_params(m, laws=PAPER_LAWS) for k, m in mixtures.items()}
    calibrated = {k: _params(m, laws) for k, m in mixtures.items()}
    p = PAPER_LAWS.scaling_exponent if laws is None else laws.scaling_exponent
    paths: list[Path] = []

    def emit(name, fig):
        paths.extend(save(fig, Path(out_dir), name, formats))

    for family in FAMILIES:
        group = [series[s.label] for s in sweeps if s.family == family]
        if group:
            emit(f"family_{family}", _family_figure(group, paper, calibrated,
                                                    FAMILY_TITLES[family]))
    every = list(series.values())
    emit("parity_paper_model", plot_parity(every, paper, "paper model"))
    if laws is not None:
        emit("parity_calibration", plot_parity(every, calibrated, "calibration"))
    if any(s.Theta is not None for s in every):
        for law in ("kim_kamrin", "modified"):
            emit(f"scaling_{law}", _scaling_figure(every, law, laws, p))
        emit("mu_prediction", plot_mu_prediction(every, p=p))
        if laws is not None and laws.modified_cubic is not None:
            emit("mu_prediction_calibration",
                 plot_mu_prediction(every, p=p, coeffs=laws.modified_cubic))
    return paths
