"""Rheological measures from coarse-grained fields (docs/measures.md) and the run pipeline.

Formulas (stress compression positive, ``sigma = sigma^k + sigma^c``; the symmetric part is used
for shear components, since a sheared packing's contact stress is not exactly symmetric):

- pressure ``P = tr(sigma) / 3``;
- ``mu = sqrt(((sxx - syy) / 2)^2 + sxy^2) / P`` (the 2D x-y deviator, the paper's choice);
  ``mu_3d = sqrt(s_ij s_ij / 2) / P`` on the full deviator; ``tau_over_P = |sxy| / P``;
- granular temperature ``T = tr(sigma^k) / (3 rho)``;
- shear rate ``gammadot = dV_x / dy``: a least-squares line through the bulk bins for simple
  shear, the centred difference per bin for gravity and slope runs;
- inertial number ``I = |gammadot| D43 / sqrt(P / rho_s)``; ``Theta = rho_s T / P``.

Analysis modes (``MODES``): ``simple_shear`` (plane shear, no gravity: one bulk value per run,
the average over y outside the wall exclusion zones, default 3 D43 from the walls'
``bottom_y`` / ``top_y``); ``gravity`` and ``slope`` (local values per y bin in the region
outside the exclusion zones; slope: the bottom half of the bed only); ``lees_edwards`` (bulk
average over the whole periodic height). Bulk values are computed from the time-averaged fields;
their standard errors come from block averaging the same measure computed snapshot by snapshot
(:mod:`granmix.rheology.statistics`). For gravity and slope runs the scalar summary entries are
averages over the analysed region (a convenience); the local values are ``summary["local"]``.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import xarray as xr

from granmix.cg.order import averaged_q6
from granmix.cg.pipeline import (
    DEFAULT_CUTOFF_D43,
    DEFAULT_N_BINS,
    DEFAULT_WALL_EXCLUSION_D43,
    profile_frames,
    write_netcdf,
)
from granmix.core.errors import InputError
from granmix.rheology.formulas import (
    dimensionless_temperature,
    friction_2d,
    friction_3d,
    granular_temperature,
    inertial_number,
    pressure,
    shear_stress_ratio,
)
from granmix.rheology.statistics import (
    block_average,
    block_average_columns,
    drift_z,
    effective_samples,
)

MEASURE_KEYS = ("mu", "mu_3d", "tau_over_P", "P", "phi", "I", "Theta", "T", "gammadot")
MODES = ("simple_shear", "gravity", "slope", "lees_edwards")
MEASURE_META = {
    "P": ("Pa", "pressure tr(sigma)/3"),
    "mu": ("1", "friction |sigma^D|/P, 2D x-y deviator"),
    "mu_3d": ("1", "friction |sigma^D|/P, 3D deviator"),
    "tau_over_P": ("1", "shear stress ratio |sigma_xy|/P"),
    "T": ("m2 s-2", "granular temperature tr(sigma^k)/(3 rho)"),
    "gammadot": ("s-1", "shear rate dV_x/dy"),
    "phi": ("1", "solid fraction"),
    "I": ("1", "inertial number |gammadot| D43 / sqrt(P/rho_s)"),
    "Theta": ("1", "dimensionless temperature rho_s T / P"),
}
PROFILES_FILE = "profiles.nc"
SUMMARY_FILE = "summary.json"
SNAPSHOT_FILE = "snapshots.h5"
RUN_FILE = "run.json"
GRAVITY_TOLERANCE = 1e-12  # |g| [m/s^2] below which a run has no gravity


# ---------------------------------------------------------------------------- profiles
def shear_rate_fit(y, vx) -> float:
    """Slope [1/s] of the least-squares line through (y [m], V_x [m/s]) (simple shear bulk)."""
    y, vx = np.asarray(y, float), np.asarray(vx, float)
    ok = np.isfinite(vx)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(y[ok], vx[ok], 1)[0])


def velocity_profile_shape(y, vx) -> dict:
    """How far the time-averaged bulk profile V_x(y) is from one straight line (simple shear):
    ``r2``, R^2 of the least-squares line through the bins, and ``rate_ratio_upper_lower``,
    the slope of the upper half's line over the lower half's (halves split at mid-height).
    A shear band, a creeping layer or a wandering localisation lowers R^2 (docs/measures.md).
    NaN entries when fewer than 4 finite bins."""
    y, vx = np.asarray(y, float), np.asarray(vx, float)
    ok = np.isfinite(vx)
    y, vx = y[ok], vx[ok]
    if y.size < 4 or not vx.var() > 0:
        return {"r2": float("nan"), "rate_ratio_upper_lower": float("nan")}
    line = np.polyfit(y, vx, 1)
    mid = 0.5 * (y.min() + y.max())
    lower, upper = y <= mid, y >= mid
    rate_lower = np.polyfit(y[lower], vx[lower], 1)[0]
    rate_upper = np.polyfit(y[upper], vx[upper], 1)[0]
    return {"r2": float(1.0 - (vx - np.polyval(line, y)).var() / vx.var()),
            "rate_ratio_upper_lower": float(rate_upper / rate_lower) if rate_lower != 0
            else float("nan")}


def shear_rate_local(y, vx) -> np.ndarray:
    """dV_x/dy [1/s] per bin by centred differences (one-sided at the ends)."""
    return np.gradient(np.asarray(vx, float), np.asarray(y, float), axis=-1)


def measures(rho, phi, vx_gradient, kinetic_stress, stress, d43: float, rho_s: float) -> dict:
    """Every measure of ``MEASURE_KEYS`` from fields of matching leading shape."""
    p = pressure(stress)
    t = granular_temperature(kinetic_stress, rho)
    return {"mu": friction_2d(stress), "mu_3d": friction_3d(stress),
            "tau_over_P": shear_stress_ratio(stress), "P": p, "phi": np.asarray(phi, float),
            "I": inertial_number(vx_gradient, d43, p, rho_s),
            "Theta": dimensionless_temperature(t, p, rho_s), "T": t,
            "gammadot": np.asarray(vx_gradient, float)}


# ---------------------------------------------------------------------------- analysis region
def infer_mode(attrs: dict) -> str:
    """The analysis mode of a run from its metadata: geometry and gravity (docs/measures.md)."""
    geometry = attrs.get("geometry", "plane_shear")
    if geometry == "lees_edwards":
        return "lees_edwards"
    g = np.asarray(attrs.get("gravity", (0.0, 0.0, 0.0)), float).reshape(3)
    if np.linalg.norm(g) < GRAVITY_TOLERANCE:
        return "simple_shear"
    return "slope" if abs(g[0]) > GRAVITY_TOLERANCE else "gravity"


def analysis_mask(y, mode: str, bottom_y, top_y, exclusion: float) -> np.ndarray:
    """Bins analysed: outside ``exclusion`` [m] from each wall; slope: bottom half of the bed."""
    y = np.asarray(y, float)
    if mode == "lees_edwards":
        return np.ones(y.shape, bool)
    if bottom_y is None or top_y is None:
        raise InputError("frame.walls", "no bottom_y / top_y",
                         f"wall positions for the {mode!r} analysis (docs/measures.md)")
    hi = top_y - exclusion
    if mode == "slope":
        hi = min(hi, 0.5 * (bottom_y + top_y))
    mask = (y >= bottom_y + exclusion) & (y <= hi)
    if not mask.any():
        raise InputError("wall_exclusion", exclusion,
                         f"less than half the bed height {top_y - bottom_y:.4g} m")
    return mask


# ---------------------------------------------------------------------------- run analysis
def _bulk_fields(rho, phi, mom, kin, con, mask):
    """Average fields over the analysed bins (axis -1 of rho; tensors have 2 trailing axes)."""
    def avg(a, tail):
        return np.mean(np.compress(mask, a, axis=a.ndim - 1 - tail), axis=a.ndim - 1 - tail)
    return avg(rho, 0), avg(phi, 0), avg(mom, 1), avg(kin, 2), avg(kin + con, 2)


def _entry(value, stderr, converged=None, series=None, n_blocks: int = 0) -> dict:
    """A summary entry: value and stderr (None where not finite); with the block average's
    ``converged``, and with the ``series`` it came from, how far its error can be trusted:
    ``effective_samples`` (var / stderr^2), ``n_blocks`` and ``drift_z``
    (granmix.rheology.statistics; docs/measures.md#errors)."""
    def clean(v):
        v = float(v)
        return v if math.isfinite(v) else None
    out = {"value": clean(value), "stderr": clean(stderr)}
    if converged is not None:
        out["block_converged"] = bool(converged)
    if series is not None:
        out["effective_samples"] = clean(effective_samples(series, stderr))
        out["n_blocks"] = int(n_blocks)
        out["drift_z"] = clean(drift_z(series))
    return out


def _analysed_region(cg, mode: str, wall_exclusion: float):
    """(bin heights y [m], analysed-bin mask, bottom_y, top_y) of a CoarseGrainer's grid; the
    walls are their means over the frames (None without walls)."""
    y = cg.grid.points
    bottom, top = cg.mean_wall("bottom_y"), cg.mean_wall("top_y")
    return y, analysis_mask(y, mode, bottom, top, wall_exclusion), bottom, top


def _frame_series(cg) -> tuple[dict, np.ndarray]:
    """Every frame's fields, stacked (n_frames, ...), and each frame's x velocity per bin
    (momentum / density; NaN in empty bins)."""
    series = {n: cg.frame_series(n) for n in ("rho", "phi", "momentum", "kinetic_stress",
                                              "contact_stress")}
    with np.errstate(invalid="ignore", divide="ignore"):
        vx_t = np.where(series["rho"] > 0, series["momentum"][..., 0] / series["rho"], np.nan)
    return series, vx_t


def _bulk_series(y, mask, series: dict, vx_t, d43: float, rho_s: float) -> dict:
    """Every measure of the bulk, frame by frame: each frame's fields averaged over the
    analysed bins, its shear rate from a line through them (the series block-averaged);
    and each frame's bulk stress (n_frames, 3, 3) [Pa]."""
    rho_t, phi_t, _, kinetic_t, stress_t = _bulk_fields(
        series["rho"], series["phi"], series["momentum"], series["kinetic_stress"],
        series["contact_stress"], mask)
    rate_t = np.array([shear_rate_fit(y[mask], v[mask]) for v in vx_t])
    return measures(rho_t, phi_t, rate_t, kinetic_t, stress_t, d43, rho_s), stress_t


def summarize(cg, attrs: dict, *, mode: str, wall_exclusion: float) -> tuple[xr.Dataset, dict]:
    """Measures of a coarse-grained run: the profiles Dataset and the summary dict.

    Parameters
    ----------
    cg : CoarseGrainer
        On a YGrid, with frames kept.
    attrs : dict
        Run metadata with ``D43`` [m] and ``rho_s`` [kg/m^3].
    mode : str
        One of ``MODES``.
    wall_exclusion : float
        Distance from each wall left out [m].
    """
    d43, rho_s = float(attrs["D43"]), float(attrs["rho_s"])
    y, mask, bottom, top = _analysed_region(cg, mode, wall_exclusion)
    series, vx_t = _frame_series(cg)
    rho_t = series["rho"]
    vx = cg.velocity[:, 0]

    # profiles: time-averaged fields, local gradient; per-bin errors from per-frame measures
    prof = measures(cg.density, cg.solid_fraction, shear_rate_local(y, vx), cg.kinetic_stress,
                    cg.stress, d43, rho_s)
    prof_t = measures(rho_t, series["phi"], shear_rate_local(y, vx_t), series["kinetic_stress"],
                      series["kinetic_stress"] + series["contact_stress"], d43, rho_s)
    prof_err = {k: block_average_columns(v)[1] for k, v in prof_t.items()}

    # bulk: fields averaged over the analysed bins, shear rate from a line through them
    fields = _bulk_fields(cg.density, cg.solid_fraction, cg.momentum_density, cg.kinetic_stress,
                          cg.contact_stress, mask)
    bulk = measures(fields[0], fields[1], shear_rate_fit(y[mask], vx[mask]), fields[3],
                    fields[4], d43, rho_s)
    bulk_t, _ = _bulk_series(y, mask, series, vx_t, d43, rho_s)
    summary = {"mode": mode, "n_frames": cg.n_frames, "D43": d43, "rho_s": rho_s,
               "cutoff": cg.cutoff, "kernel": cg.kernel, "kernel_std_per_axis": cg.kernel_std,
               "wall_exclusion": wall_exclusion,
               "y_analysed": [float(y[mask].min()), float(y[mask].max())],
               "errors": "block averaging over snapshots (granmix.rheology.statistics)"}
    for key in MEASURE_KEYS:
        finite = np.isfinite(bulk_t[key])
        if finite.all():
            r = block_average(bulk_t[key])
            summary[key] = _entry(bulk[key], r.stderr, r.converged, bulk_t[key], r.n_blocks)
        else:
            summary[key] = _entry(bulk[key], float("nan"), False)
    if mode in ("simple_shear", "lees_edwards"):  # one homogeneous shear is what it measures
        summary["velocity_profile"] = {k: v if math.isfinite(v) else None for k, v in
                                       velocity_profile_shape(y[mask], vx[mask]).items()}
    phases = cg.phase_summary(mask)  # a mixture: each phase's concentration and stress shares
    if phases:
        summary["phases"] = phases
    if mode in ("gravity", "slope"):
        summary["local"] = {"y": y[mask].tolist()}
        for key in MEASURE_KEYS:
            summary["local"][key] = {
                "value": [_entry(v, 0.0)["value"] for v in prof[key][mask]],
                "stderr": [_entry(v, 0.0)["value"] for v in prof_err[key][mask]]}

    ds = cg.to_dataset(include_frames=True)
    for key in MEASURE_KEYS:
        units, long_name = MEASURE_META[key]
        if key != "phi":  # phi is already a coarse-grained field of the dataset
            ds[key] = ("y", prof[key], {"units": units, "long_name": long_name})
        ds[f"{key}_stderr"] = ("y", prof_err[key],
                               {"units": units, "long_name": f"standard error of {key} "
                                                             "(block averaging over frames)"})
    ds["analysed"] = ("y", mask.astype(np.int8),
                      {"units": "1", "long_name": "1 where the bin is in the analysed region"})
    ds.attrs.update({"mode": mode, "D43": d43, "rho_s": rho_s, "wall_exclusion": wall_exclusion,
                     "wall_exclusion_units": "m"})
    if bottom is not None and top is not None:
        ds.attrs.update({"bottom_y": bottom, "top_y": top})
    return ds, summary


def _analysis_defaults(attrs: dict) -> dict:
    config = attrs.get("config") or {}
    analysis = config.get("analysis", {}) if isinstance(config, dict) else {}
    return analysis if isinstance(analysis, dict) else {}


def _analysis_settings(attrs: dict, cutoff, n_bins, wall_exclusion, geometry):
    """(cutoff [D43], n_bins, wall exclusion [D43], mode): the arguments given, else the
    run's config ``analysis`` section, else the defaults; each checked."""
    for key in ("D43", "rho_s"):
        if key not in attrs or not float(attrs[key]) > 0:
            raise InputError(f"snapshot attrs.{key}", attrs.get(key), "> 0 (SI units)")
    defaults = _analysis_defaults(attrs)
    cutoff = float(defaults.get("cutoff", DEFAULT_CUTOFF_D43) if cutoff is None else cutoff)
    n_bins = int(defaults.get("n_bins", DEFAULT_N_BINS) if n_bins is None else n_bins)
    exclusion = float(defaults.get("wall_exclusion", DEFAULT_WALL_EXCLUSION_D43)
                      if wall_exclusion is None else wall_exclusion)
    if not cutoff > 0:
        raise InputError("cutoff", cutoff, "> 0 D43")
    if not exclusion >= 0:
        raise InputError("wall_exclusion", exclusion, ">= 0 D43")
    mode = infer_mode(attrs) if geometry is None else geometry
    if mode not in MODES:
        raise InputError("geometry", mode, f"one of {MODES}")
    return cutoff, n_bins, exclusion, mode


def _recording_order(frames, out: list):
    """Pass the frames on, appending each one's (y, q6-bar) of its free grains to ``out``."""
    for frame in frames:
        free = ~np.asarray(frame.particles.frozen, bool)
        out.append((np.asarray(frame.particles.position)[free, 1], averaged_q6(frame)[free]))
        yield frame


def _bulk_order(order: list, y_analysed, mode: str) -> dict:
    """The mean q6-bar of the free grains whose centres lie in the analysed region, frame by
    frame, block averaged: the ``q6_bar`` entry of a summary (granmix.cg.order)."""
    lo, hi = y_analysed
    per_frame = []
    for y, q in order:
        inside = np.isfinite(q) & ((y >= lo) & (y <= hi) if mode != "lees_edwards" else True)
        per_frame.append(float(np.mean(q[inside])) if inside.any() else float("nan"))
    series = np.array(per_frame)
    if not np.isfinite(series).all() or len(series) == 0:
        return _entry(float("nan"), float("nan"), False)
    r = block_average(series)
    return _entry(series.mean(), r.stderr, r.converged)


def coarse_grain_frames(frames, attrs: dict, *, cutoff: float | None = None,
                        n_bins: int | None = None, wall_exclusion: float | None = None,
                        geometry: str | None = None) -> tuple[xr.Dataset, dict]:
    """Coarse-grain frames of one run and measure them (no files).

    Parameters
    ----------
    frames : iterable of Frame-like
    attrs : dict
        Run metadata: ``D43`` [m], ``rho_s`` [kg/m^3], ``geometry``, ``gravity`` (3,) [m/s^2],
        optionally ``config`` with an ``analysis`` section (cutoff, wall_exclusion, n_bins).
    cutoff : float, optional
        Lucy cutoff [D43]; default the run's config, else 2 (docs/coarse-graining.md).
    n_bins : int, optional
        y bins; default the run's config, else 50.
    wall_exclusion : float, optional
        [D43] left out next to each wall; default the run's config, else 3.
    geometry : str, optional
        Analysis mode, one of ``MODES``; default inferred from ``geometry`` and ``gravity``.
    """
    cutoff, n_bins, exclusion, mode = _analysis_settings(attrs, cutoff, n_bins,
                                                         wall_exclusion, geometry)
    d43 = float(attrs["D43"])
    order = []
    cg = profile_frames(_recording_order(frames, order), cutoff=cutoff * d43, n_bins=n_bins)
    ds, summary = summarize(cg, attrs, mode=mode, wall_exclusion=exclusion * d43)
    summary["q6_bar"] = _bulk_order(order, summary["y_analysed"], mode)
    summary.update({"cutoff_D43": cutoff, "wall_exclusion_D43": exclusion, "n_bins": n_bins})
    ds.attrs.update({"kernel_cutoff_D43": cutoff, "wall_exclusion_D43": exclusion})
    return ds, summary


def snapshot_bulk(frame, attrs: dict) -> dict:
    """Every bulk measure of one frame, as :func:`coarse_grain_frames` measures that frame in
    its per-snapshot series (same grid, kernel and analysed region, from ``attrs``), without
    the profiles, the phase shares or a Dataset: what sampling to a target error watches
    after each snapshot (docs/protocol.md#sampling-to-a-target-error). {measure: value}, and
    ``stress``: the frame's bulk stress tensor [Pa] as nested lists (3 x 3), from which a
    series' mu is formed as the summary forms it, of the mean stress."""
    cutoff, n_bins, exclusion, mode = _analysis_settings(attrs, None, None, None, None)
    d43, rho_s = float(attrs["D43"]), float(attrs["rho_s"])
    cg = profile_frames([frame], cutoff=cutoff * d43, n_bins=n_bins, phases=False)
    y, mask, _, _ = _analysed_region(cg, mode, exclusion * d43)
    series, vx_t = _frame_series(cg)
    bulk, stress = _bulk_series(y, mask, series, vx_t, d43, rho_s)
    return {**{k: float(v[0]) for k, v in bulk.items()}, "stress": stress[0].tolist()}


def coarse_grain_run(run_dir, *, cutoff: float | None = None, n_bins: int | None = None,
                     wall_exclusion: float | None = None,
                     geometry: str | None = None) -> tuple[xr.Dataset, dict]:
    """Coarse-grain a run folder: read ``DIR/snapshots.h5``, write ``DIR/profiles.nc`` and
    ``DIR/summary.json`` (both atomically). Arguments as :func:`coarse_grain_frames`.

    The leading snapshots that the run's sampling to a target set aside as transient
    (``transient_snapshots`` of ``DIR/run.json``, docs/protocol.md#sampling-to-a-target-error)
    are left out; the summary says how many.

    Returns
    -------
    (xarray.Dataset, dict)
        The profiles (time-averaged fields, measure profiles and their errors, per-frame fields)
        and the summary (``MEASURE_KEYS``, each ``{"value", "stderr"}`` in SI units).
    """
    from granmix.snapshots import atomic_write_json, open_snapshots
    from granmix.snapshots.atomic import read_json_object

    run_dir = Path(run_dir)
    transient = int((read_json_object(run_dir / RUN_FILE) or {}).get("transient_snapshots") or 0)
    with open_snapshots(run_dir / SNAPSHOT_FILE) as reader:
        ds, summary = coarse_grain_frames(itertools.islice(reader, transient, None),
                                          dict(reader.attrs), cutoff=cutoff, n_bins=n_bins,
                                          wall_exclusion=wall_exclusion, geometry=geometry)
    summary["transient_snapshots"] = transient
    write_netcdf(ds, run_dir / PROFILES_FILE)
    atomic_write_json(run_dir / SUMMARY_FILE, summary)
    return ds, summary
