"""A DEM run against the continuum flow of the same cell (docs/continuum.md, "DEM against
continuum"): the coarse-grained velocity profile and the profile that
:func:`granmix.continuum.plane_shear` predicts for the run's plate pressure, plate speed, gap
and gravity, with laws fitted in simple shear (or the paper's), and the flow-rate difference.

Flow rate per unit width across the gap, both from the bottom plate's grain-centre layer
(``bottom_y``) to the top one's (``top_y``): Q = int V_x dy [m^2/s]; the DEM's from the CG
profile (trapezoid over the bins inside the gap, the plates' velocities at the ends), the
continuum's from its own grid. The relative difference is (Q_continuum - Q_DEM) / Q_DEM.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from granmix.continuum import LocalRheology, plane_shear
from granmix.core.errors import InputError
from granmix.figures.profiles import bed_bins, shade_excluded
from granmix.figures.style import COLOURS, DPI, PAPER_RED, panel_title

GRAVITY_ANGLE = {"none": None, "vertical": 0.0}


def continuum_of_run(ds, run: dict, law: LocalRheology, n_points: int = 801):
    """The continuum plane-shear flow of a DEM run (profiles Dataset + its run.json)."""
    cell = (run.get("config") or {}).get("cell") or {}
    gravity = cell.get("gravity", "none")
    g = float(cell.get("g", 9.81)) if gravity != "none" else 0.0
    angle = float(cell.get("slope_angle", 60.0)) if gravity == "slope" else 0.0
    bottom, top = ds.attrs.get("bottom_y"), ds.attrs.get("top_y")
    if bottom is None or top is None:
        raise InputError("run", run.get("label", "?"), "a wall-bounded run (bottom_y, top_y)")
    return plane_shear(law, pressure=float(run["pressure"]), top_speed=float(run["top_speed"]),
                       height=float(top) - float(bottom), g=g, angle_deg=angle,
                       n_points=n_points)


def dem_flow_rate(ds, top_speed: float) -> float:
    """Q of the DEM profile over [bottom_y, top_y] [m^2/s] (plates' speeds 0 and V at the ends)."""
    y = np.asarray(ds["y"].values, float)
    vx = np.asarray(ds["velocity"].values[:, 0], float)
    b, t = float(ds.attrs["bottom_y"]), float(ds.attrs["top_y"])
    inside = (y > b) & (y < t) & np.isfinite(vx)
    yy = np.concatenate([[b], y[inside], [t]])
    vv = np.concatenate([[0.0], vx[inside], [top_speed]])
    return float(np.trapezoid(vv, yy))


def compare(ds, run: dict, law: LocalRheology) -> dict:
    """Continuum profile and the flow rates: {"flow", "Q_dem", "Q_continuum", "relative"}."""
    flow = continuum_of_run(ds, run, law)
    q_dem = dem_flow_rate(ds, float(run["top_speed"]))
    q_c = flow.flow_rate
    return {"flow": flow, "Q_dem": q_dem, "Q_continuum": q_c,
            "relative": (q_c - q_dem) / q_dem if q_dem else math.nan}


def plot_dem_vs_continuum(ds, comparison: dict, *, title: str = "",
                          extra: dict | None = None) -> Figure:
    """Velocity (a) and solid fraction (b) against height: DEM (CG) and continuum; ``extra``
    maps labels to more continuum profiles (:class:`granmix.continuum.FlowProfile`) drawn
    dashed."""
    flow = comparison["flow"]
    d43 = float(ds.attrs["D43"])
    b = float(ds.attrs["bottom_y"])
    fig = Figure(figsize=(10.0, 4.6), dpi=DPI, layout="constrained")
    axes = [fig.add_subplot(1, 2, k + 1) for k in range(2)]
    ds = ds.isel(y=np.flatnonzero(bed_bins(ds)))
    h = (np.asarray(ds["y"].values) - b) / d43
    hc = flow.y / d43
    analysed = ds["analysed"].values if "analysed" in ds else None
    for ax, name, xlabel, letter in ((axes[0], "velocity", r"velocity $V_x$ [m/s]", "a"),
                                     (axes[1], "phi", r"solid fraction $\phi$ [-]", "b")):
        ax.grid(True, alpha=0.3)
        ax.tick_params(direction="in", which="both", top=True, right=True)
        shade_excluded(ax, h, analysed)
        dem = ds["velocity"].values[:, 0] if name == "velocity" else ds["phi"].values
        cont = flow.velocity if name == "velocity" else flow.phi
        ax.plot(dem, h, "o", ms=3.5, color=COLOURS[0], label="DEM (coarse grained)")
        ax.plot(cont, hc, "-", lw=2, color=PAPER_RED,
                label=f"continuum, local rheology ({flow.rheology.source.split(' (')[0]})")
        for k, (label, other) in enumerate((extra or {}).items()):
            ax.plot(other.velocity if name == "velocity" else other.phi, other.y / d43, "--",
                    lw=1.5, color=COLOURS[(k + 2) % len(COLOURS)],
                    label=f"continuum, {label}")
        ax.set_xlabel(xlabel)
        ax.set_ylabel(r"height above the bottom plate $(y - y_b)/D_{43}$")
        ax.set_ylim(min(h.min(), 0.0), max(h.max(), hc.max()))
        panel_title(ax, letter, "velocity" if name == "velocity" else "solid fraction")
    axes[1].set_xlim(max(0.0, np.nanmin(ds["phi"].values[analysed.astype(bool)]) - 0.05)
                     if analysed is not None else 0.3, 0.66)
    axes[0].legend(fontsize="small", loc="upper left")
    rel = comparison["relative"]
    fig.suptitle(f"{title}  flow rate: DEM {comparison['Q_dem']:.4g}, continuum "
                 f"{comparison['Q_continuum']:.4g} m$^2$/s ({100 * rel:+.1f} %); shaded: "
                 "excluded wall bins", fontsize="medium")
    return fig
