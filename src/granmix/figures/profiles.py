"""Profiles of one run against height (``granmix figures RUN``): velocity, phi, each phase's
concentration, mu, I and Theta, the wall bins left out of the analysis shaded.

Reads the Dataset of a run's ``profiles.nc`` (:func:`granmix.rheology.measures.summarize`):
``y``, ``velocity``, ``phi``, ``mu``, ``I``, ``Theta`` with their ``*_stderr``, ``analysed`` and,
for a mixture, ``phase_concentration`` (:mod:`granmix.cg.phases`).
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from granmix.figures.style import COLOURS, DPI, ERRORBAR_NOTE, panel_title

EXCLUDED_COLOUR = "#bbbbbb"
PANELS = (
    ("velocity", r"velocity $V_x$ [m/s]", "linear"),
    ("phi", r"solid fraction $\phi$ [-]", "linear"),
    ("phase_concentration", r"phase concentration $\phi_p / \phi$ [-]", "linear"),
    ("mu", r"stress ratio $\mu$ [-]", "linear"),
    ("I", r"inertial number $I$ [-]", "log"),
    ("Theta", r"$\Theta = \rho_s T / P$ [-]", "log"),
)


def height_axis(ds) -> tuple[np.ndarray, str]:
    """Height above the bottom wall in D43 when the run has one, else y [m]."""
    y = np.asarray(ds["y"].values, float)
    d43 = ds.attrs.get("D43")
    bottom = ds.attrs.get("bottom_y")
    if d43 and bottom is not None:
        return (y - float(bottom)) / float(d43), r"height above the bottom plate $(y - y_b)/D_{43}$"
    return y, "y [m]"


def bed_bins(ds) -> np.ndarray:
    """Bins from one D43 below the bottom plate's grain layer to one above the top one's
    (the whole y range without walls): the box above a compacted bed is empty."""
    y = np.asarray(ds["y"].values, float)
    d43, b, t = (ds.attrs.get(k) for k in ("D43", "bottom_y", "top_y"))
    if not d43 or b is None or t is None:
        return np.ones(y.shape, bool)
    return (y >= float(b) - float(d43)) & (y <= float(t) + float(d43))


def shade_excluded(ax, h, analysed) -> None:
    """Grey bands over the runs of bins outside the analysed region."""
    if analysed is None:
        return
    out = ~np.asarray(analysed, bool)
    half = 0.5 * (h[1] - h[0]) if h.size > 1 else 0.0
    k = 0
    while k < out.size:
        if out[k]:
            start = k
            while k < out.size and out[k]:
                k += 1
            ax.axhspan(h[start] - half, h[k - 1] + half, color=EXCLUDED_COLOUR, alpha=0.35,
                       lw=0, zorder=0)
        k += 1


def _values(ds, name):
    if name == "velocity":
        return ds["velocity"].values[:, 0], (ds["velocity"].values[:, 0] * np.nan)
    err = ds[f"{name}_stderr"].values if f"{name}_stderr" in ds else None
    return ds[name].values, err


def plot_run_profiles(ds, *, title: str = "", phase_labels=None) -> Figure:
    """Six panels side by side in two rows, all against height; excluded wall bins shaded."""
    fig = Figure(figsize=(13.5, 8.0), dpi=DPI, layout="constrained")
    axes = [fig.add_subplot(2, 3, k + 1) for k in range(6)]
    h, h_label = height_axis(ds)
    analysed = ds["analysed"].values if "analysed" in ds else None
    bed = bed_bins(ds)
    h = h[bed]
    ds = ds.isel(y=np.flatnonzero(bed))
    if analysed is not None:
        analysed = analysed[bed]
    for k, (ax, (name, label, scale)) in enumerate(zip(axes, PANELS, strict=True)):
        ax.grid(True, alpha=0.3)
        ax.tick_params(direction="in", which="both", top=True, right=True)
        panel_title(ax, "abcdef"[k], label.split(" [")[0].split(" $")[0])
        shade_excluded(ax, h, analysed)
        ax.set_xlabel(label)
        if k % 3 == 0:
            ax.set_ylabel(h_label)
        if name == "phase_concentration":
            if name not in ds:
                ax.text(0.5, 0.5, "one phase", transform=ax.transAxes, ha="center",
                        color="0.4")
                continue
            conc = ds[name].values
            for p in range(conc.shape[0]):
                lab = phase_labels[p] if phase_labels and p < len(phase_labels) else f"phase {p}"
                ax.plot(conc[p], h, "-", color=COLOURS[p % len(COLOURS)], label=lab)
            ax.set_xlim(0, 1)
            ax.legend(fontsize="small", loc="best")
            continue
        value, err = _values(ds, name)
        ok = np.isfinite(value) & ((value > 0) if scale == "log" else True)
        if not ok.any():
            ax.text(0.5, 0.5, "no data", transform=ax.transAxes, ha="center", color="0.4")
            continue
        ax.plot(value[ok], h[ok], "-", color=COLOURS[0])
        if err is not None and np.isfinite(err).any():
            lo, hi = value - err, value + err
            if scale == "log":
                lo = np.where(lo > 0, lo, value)
            ax.fill_betweenx(h[ok], lo[ok], hi[ok], color=COLOURS[0], alpha=0.25, lw=0)
        ax.set_xscale(scale)
    fig.suptitle((title + "   " if title else "") + "shaded: excluded wall bins; band: "
                 + ERRORBAR_NOTE.replace("error bars: ", ""), fontsize="medium")
    return fig


def run_title_and_phases(run: dict) -> tuple[str, list[str] | None]:
    """A title (label, cell, gravity, state) and phase labels from a run's run.json."""
    cfg = run.get("config") or {}
    cell = cfg.get("cell") or {}
    phases = ((cfg.get("mixture") or {}).get("phase")) or []
    labels = [f"{p.get('diameter_mm', '?')} mm, rho {p.get('density', '?')}, "
              f"mu_p {p.get('friction', '?')}" for p in phases] or None
    gravity = cell.get("gravity", "none")
    bits = [run.get("label") or "", cell.get("kind", run.get("geometry", "")),
            f"gravity {gravity}" + (f" {cell.get('slope_angle')} deg" if gravity == "slope"
                                    else ""),
            f"P = {run.get('pressure', float('nan')):.4g} Pa" if run.get("pressure") else "",
            f"V = {run['top_speed']:.4g} m/s" if run.get("top_speed") else ""]
    return ", ".join(b for b in bits if b), labels


def write_run_figures(run_dir, out_dir=None, formats=("png", "pdf")) -> list:
    """Draw ``profiles`` of the run folder ``run_dir`` (needs profiles.nc: run granmix cg)."""
    import json
    from pathlib import Path

    import xarray as xr

    from granmix.core.errors import InputError
    from granmix.figures.style import save

    run_dir = Path(run_dir)
    path = run_dir / "profiles.nc"
    if not path.is_file():
        raise InputError("RUN", str(run_dir), "a run folder with profiles.nc (run granmix cg "
                                              "first)")
    run = {}
    if (run_dir / "run.json").is_file():
        run = json.loads((run_dir / "run.json").read_text())
    title, labels = run_title_and_phases(run)
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        fig = plot_run_profiles(ds.load(), title=title, phase_labels=labels)
    return save(fig, Path(out_dir) if out_dir else run_dir / "figures", "profiles", formats)
