"""Shared look, data grouping and saving of granmix figures (matplotlib, no pyplot).

Figures are built on :class:`matplotlib.figure.Figure` directly: no global pyplot state, no GUI
backend (the Agg renderer writes PNG, the PDF backend PDF), safe in worker processes.
"""

from __future__ import annotations

import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import ticker
from matplotlib.figure import Figure

from granmix.core.errors import InputError
from granmix.materials.mixture import Mixture
from granmix.rheology.model import MONODISPERSE, RheologyParams, mixture_params
from granmix.rheology.quality import flagged
from granmix.rheology.scaling_fits import table_labels

DPI = 150
PANEL_SIZE = (5.0, 4.2)  # [inch] one panel; a figure of k panels side by side is k times wider
SQUARE_PANEL_SIZE = (4.4, 4.4)  # [inch] parity plots (equal axes)
COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf",
           "#bcbd22", "#7f7f7f")  # tab10 without red, kept for the paper's red curves
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">")
PAPER_RED = "#d62728"
FORMATS = ("png", "pdf")

ERRORBAR_NOTE = "error bars: $\\pm$1 standard error"
FLAGGED_COLOUR = "0.6"  # grey: a point with run warnings (not steady, I off target, P error)
FLAGGED_LABEL = "run with warnings (not fitted)"
LABEL_I = r"inertial number $I$ [-]"
LABEL_MU = r"stress ratio $\mu = |\sigma^D|/P$ [-]"
LABEL_PHI = r"solid fraction $\phi$ [-]"


@dataclass(frozen=True)
class Series:
    """One sweep (one label) of a results table; errors are None when not available."""

    label: str
    colour: str
    marker: str
    I: np.ndarray
    mu: np.ndarray
    phi: np.ndarray
    Theta: np.ndarray | None
    I_err: np.ndarray | None
    mu_err: np.ndarray | None
    phi_err: np.ndarray | None
    Theta_err: np.ndarray | None
    #: rows with run warnings (:mod:`granmix.rheology.quality`): drawn grey, not fitted
    flagged: np.ndarray | None = None

    def style(self) -> dict:
        return {"color": self.colour, "marker": self.marker}


def _values(table, rows, name, required):
    if name not in table.columns:
        if required:
            raise InputError("results table", f"no column {name!r}",
                             f"a column {name!r} to draw the figures")
        return None
    return table[name].to_numpy(dtype=float)[rows]


def _errors(table, rows, name):
    err = _values(table, rows, f"{name}_stderr", False)
    if err is None or not np.all(np.isfinite(err)):
        return None
    return err


def _usable_theta(table, rows, label):
    """Theta of a sweep when every value is finite and > 0 (the scaling laws take its log),
    else None with a warning: that sweep is left out of the scaling figures."""
    theta = _values(table, rows, "Theta", False)
    if theta is not None and not np.all(np.isfinite(theta) & (theta > 0)):
        warnings.warn(f"{label}: Theta has missing or non-positive values; left out of the "
                      "scaling figures", stacklevel=4)
        return None
    return theta


def errorbar_note(series: Iterable[Series], *fields: str) -> str | None:
    """The legend title about error bars, or None when no series has any of these errors."""
    has = any(getattr(s, f"{f}_err") is not None for s in series for f in fields)
    return ERRORBAR_NOTE if has else None


def series_of(table, *, label_column: str | None = None, mu_column: str = "mu") -> list[Series]:
    """Split a results table into one :class:`Series` per label (order of first appearance)."""
    if len(table) == 0:
        raise InputError("results table", "empty", "at least one row")
    _, labels = table_labels(table, label_column)
    out = []
    for k, lab in enumerate(dict.fromkeys(labels)):
        rows = np.flatnonzero(labels == lab)
        out.append(Series(
            label=lab, colour=COLOURS[k % len(COLOURS)], marker=MARKERS[k % len(MARKERS)],
            I=_values(table, rows, "I", True), mu=_values(table, rows, mu_column, True),
            phi=_values(table, rows, "phi", True), Theta=_usable_theta(table, rows, lab),
            I_err=_errors(table, rows, "I"), mu_err=_errors(table, rows, mu_column),
            phi_err=_errors(table, rows, "phi"), Theta_err=_errors(table, rows, "Theta"),
            flagged=flagged(table)[rows]))
    return out


def reference_params(references: Mapping[str, Mixture | RheologyParams] | None,
                     labels: Iterable[str]) -> dict[str, tuple[RheologyParams, str]]:
    """The paper's parameters for each label, with a legend text: the label's mixture through
    the closed-form model, else the monodisperse reference (eqs. 10-15)."""
    references = references or {}
    out = {}
    for lab in labels:
        ref = references.get(lab)
        if ref is None:
            out[lab] = (MONODISPERSE, "paper, monodisperse (eqs. 10-15)")
        elif isinstance(ref, Mixture):
            out[lab] = (mixture_params(ref), f"paper model for {lab}")
        elif isinstance(ref, RheologyParams):
            out[lab] = (ref, f"paper model for {lab}")
        else:
            raise InputError(f"references[{lab!r}]", type(ref).__name__,
                             "a Mixture or RheologyParams")
    return out


def new_figure(n_panels: int = 1, panel_size=PANEL_SIZE) -> tuple[Figure, list]:
    """A figure of ``n_panels`` panels side by side, constrained layout, fixed pixel size
    (``panel_size`` [inch] per panel, at :data:`DPI`)."""
    fig = Figure(figsize=(panel_size[0] * n_panels, panel_size[1]), dpi=DPI,
                 layout="constrained")
    axes = [fig.add_subplot(1, n_panels, k + 1) for k in range(n_panels)]
    for ax in axes:
        ax.grid(True, which="major", alpha=0.3)
        ax.tick_params(direction="in", which="both", top=True, right=True)
    return fig, axes


def panel_title(ax, letter: str, title: str) -> None:
    """Panel letter and title above the axes (left), clear of data and legends."""
    ax.set_title(f"({letter}) {title}" if letter else title, loc="left", fontsize="medium")


def log_span(values: Iterable[np.ndarray], pad_decades: float = 0.1, n: int = 200):
    """Log-spaced points over the range of all arrays, widened by ``pad_decades``."""
    v = np.concatenate([np.asarray(a, float) for a in values])
    v = v[np.isfinite(v) & (v > 0)]
    lo, hi = np.log10(v.min()) - pad_decades, np.log10(v.max()) + pad_decades
    return np.logspace(lo, hi, n)


def save(fig: Figure, out_dir: Path, name: str, formats=FORMATS) -> list[Path]:
    """Write ``out_dir/name.<fmt>`` for each format; return the paths.

    Every log axis gets plain tick labels here, once its limits are final."""
    for ax in fig.axes:
        if ax.get_xscale() == "log":
            plain_log_ticks(ax.xaxis)
        if ax.get_yscale() == "log":
            plain_log_ticks(ax.yaxis)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        if fmt not in FORMATS:
            raise InputError("formats", fmt, " or ".join(FORMATS))
        path = out_dir / f"{name}.{fmt}"
        fig.savefig(path, format=fmt, dpi=DPI)
        paths.append(path)
    return paths


def plain_log_ticks(axis) -> None:
    """Label a log axis with plain numbers (0.2, 0.5, 1) instead of 2 x 10^-1, at 1, 2 and 5
    of each decade when the axis spans less than two decades."""
    lo, hi = axis.get_view_interval()
    plain = ticker.FuncFormatter(lambda v, _: f"{v:g}")
    # Labelled ticks are all major (1, 2, 5 per decade on a short axis), minor ticks never carry
    # labels: matplotlib's own minor log labels would overlap the plain ones.
    if lo > 0 and np.log10(hi / lo) < 2.0:
        axis.set_major_locator(ticker.LogLocator(subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(plain)
    axis.set_minor_formatter(ticker.NullFormatter())
