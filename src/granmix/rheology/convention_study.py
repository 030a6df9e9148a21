"""Every candidate convention for mu, P and Theta computed from the same frames of one run.

For a homogeneous (Lees-Edwards) run each frame gives three families of fields:

- ``slab``: granmix's default path, x-z averaged profiles on a y-grid (Lucy kernel, cutoff
  ``cutoff_d43`` D43), averaged over the whole periodic height; the kinetic stress is taken about
  the frame's coarse-grained velocity at the field point, so it includes the mean shear across
  the kernel (about (gammadot c)^2 / 12 in sigma^k_xx / rho);
- ``affine``: the kinetic stress about the frame's fitted mean shear line evaluated at each
  grain's own position (:func:`granmix.rheology.conventions.kinetic_stress_about`);
- ``local``: point values on a 3D grid (``cells_per_d43`` cells per D43, same kernel), the
  kinetic stress about the local instantaneous coarse-grained velocity; measures are evaluated
  point by point and averaged over points (the reading "spatial and temporal averaging of the
  CG fields" with the ratio taken locally), or formed from the point-averaged fields.

``convention_rows`` turns the per-frame series into one row per convention: value, standard
error (block averaging over frames), and the inertial number formed with that convention's
pressure. Field conventions (``slab`` and ``affine``) are ratios of the time-averaged fields,
like :func:`granmix.rheology.measures.summarize`; ``per_frame`` and ``local`` rows are means of
per-frame (per-point) ratios. Comparison with the paper: docs/fidelity-mu.md.
"""

from __future__ import annotations

import numpy as np

from granmix.cg.fields import frame_fields
from granmix.cg.grids import Grid3D, YGrid
from granmix.rheology import conventions as cv
from granmix.rheology.measures import shear_rate_fit
from granmix.rheology.statistics import block_average

LOCAL_DEVIATORS = ("dev_2d", "dev_3d", "tau_xy")


def _slab(frame, cutoff: float, n_bins: int) -> dict:
    grid = YGrid.from_box(frame.box, n_bins)
    f = frame_fields(frame, grid, cutoff)
    rho = f["rho"]
    with np.errstate(invalid="ignore", divide="ignore"):
        vx = np.where(rho > 0, f["momentum"][:, 0] / rho, np.nan)
    return {"rho": rho.mean(), "phi": f["phi"].mean(),
            "kin_slab": f["kinetic_stress"].mean(axis=0),
            "con": f["contact_stress"].mean(axis=0),
            "gammadot": shear_rate_fit(grid.points, vx)}


def _affine(frame) -> np.ndarray:
    p = frame.particles
    flowing = ~np.asarray(p.frozen)
    m = np.asarray(p.mass)[flowing]
    x = np.asarray(p.position)[flowing]
    v = np.asarray(p.velocity)[flowing]
    rate, v0 = cv.fitted_shear_flow(x, v, m)
    ref = np.zeros_like(v)
    ref[:, 0] = v0 + rate * x[:, 1]
    return cv.kinetic_stress_about(m, v, ref, float(frame.box.volume))


def _local(frame, cutoff: float, cells_per_d43: float, d43: float, rho_s: float) -> dict:
    lengths = np.asarray(frame.box.lengths, float)
    shape = tuple(max(1, int(round(n))) for n in lengths * cells_per_d43 / d43)
    f = frame_fields(frame, Grid3D.from_box(frame.box, shape), cutoff)
    rho = f["rho"].reshape(-1)
    kin = f["kinetic_stress"].reshape(-1, 3, 3)
    sig = kin + f["contact_stress"].reshape(-1, 3, 3)
    ok = rho > 0
    rho, kin, sig = rho[ok], kin[ok], sig[ok]
    p = cv.pressure_trace3(sig)
    out = {"P": p.mean(), "kin": kin.mean(axis=0), "rho": rho.mean(), "sig": sig.mean(axis=0),
           "Theta_tr3": np.nanmean(cv.dimensionless_temperature(
               cv.temperature_trace3(kin, rho), p, rho_s)),
           "Theta_xx": np.nanmean(cv.dimensionless_temperature(
               cv.temperature_streamwise(kin, rho), p, rho_s))}
    for name in LOCAL_DEVIATORS:
        dev = cv.DEVIATORS[name][0](sig)
        out[f"mu_{name}"] = np.nanmean(cv.safe_ratio(dev, p))
        out[f"dev_{name}"] = dev.mean()
    return out


def frame_series(frames, attrs: dict, *, cutoff_d43: float = 2.0, cells_per_d43: float = 2.0,
                 n_bins: int = 50, local: bool = True) -> dict[str, np.ndarray]:
    """Per-frame fields of every family (see the module docstring), stacked over frames.

    Parameters
    ----------
    frames : iterable of Frame-like
        Frames of one homogeneous run (Lees-Edwards box).
    attrs : dict
        ``D43`` [m] and ``rho_s`` [kg/m^3].
    cutoff_d43 : float
        Lucy cutoff [D43] (the paper's c = 2 D43).
    cells_per_d43 : float
        3D grid resolution for the ``local`` family.
    local : bool
        Compute the ``local`` family (the costliest).

    Returns
    -------
    dict of str -> ndarray (n_frames, ...)
        slab: rho, phi, kin_slab, con, gammadot; affine: kin_aff; local: local_* entries.
    """
    d43, rho_s = float(attrs["D43"]), float(attrs["rho_s"])
    cutoff = cutoff_d43 * d43
    rows: list[dict] = []
    for frame in frames:
        row = _slab(frame, cutoff, n_bins)
        row["kin_aff"] = _affine(frame)
        if local:
            row.update({f"local_{k}": v for k, v in
                        _local(frame, cutoff, cells_per_d43, d43, rho_s).items()})
        rows.append(row)
    if not rows:
        raise ValueError("no frames")
    return {k: np.stack([np.asarray(r[k], float) for r in rows]) for k in rows[0]}


def _inertial(gammadot: float, d43: float, p: float, rho_s: float) -> float:
    return float(abs(gammadot) * d43 / np.sqrt(p / rho_s)) if p > 0 else float("nan")


def convention_rows(series: dict[str, np.ndarray], attrs: dict) -> list[dict]:
    """One row per convention: quantity (mu | Theta), name, description, value, stderr, I.

    ``I`` uses the row's own pressure convention and the time-mean slab shear rate; ``phi`` is
    the slab solid fraction (every family gives the same phi: it is linear in the sums).
    """
    d43, rho_s = float(attrs["D43"]), float(attrs["rho_s"])
    rate = float(np.mean(series["gammadot"]))
    sig_t = series["kin_slab"] + series["con"]
    sig = sig_t.mean(axis=0)
    con = series["con"].mean(axis=0)
    rows: list[dict] = []

    def add(quantity, name, desc, value, per_frame, p_for_i):
        per_frame = np.asarray(per_frame, float)
        # a series with a NaN (no contacts, say) has no error estimate; the value says NaN too
        err = block_average(per_frame).stderr if np.isfinite(per_frame).all() else np.nan
        rows.append({"quantity": quantity, "name": name, "description": desc,
                     "value": float(value), "stderr": float(err),
                     "I": _inertial(rate, d43, p_for_i, rho_s)})

    p3 = float(cv.pressure_trace3(sig))
    for dname, (dfun, ddesc) in cv.DEVIATORS.items():
        for pname, (pfun, pdesc) in cv.PRESSURES.items():
            if pname != "P_tr3" and dname not in ("dev_2d", "tau_xy"):
                continue
            add("mu", f"{dname}/{pname}", f"{ddesc} over {pdesc}; total stress, time-mean fields",
                cv.safe_ratio(dfun(sig), pfun(sig)), cv.safe_ratio(dfun(sig_t), pfun(sig_t)),
                float(pfun(sig)))
    add("mu", "dev_2d/P_tr3 contact", "default formula on the contact stress alone",
        cv.friction(con), cv.friction(series["con"]), float(cv.pressure_trace3(con)))
    add("mu", "dev_2d/P_tr3 per_frame", "default formula per frame, then the time mean",
        np.mean(cv.friction(sig_t)), cv.friction(sig_t), p3)

    # temperatures about three mean flows; Theta = rho_ref T / P
    kin = {"slab": series["kin_slab"], "affine": series["kin_aff"]}
    rho_t = series["rho"]
    rho = float(rho_t.mean())
    for ref, k_t in kin.items():
        k = k_t.mean(axis=0)
        for tname, (tfun, tdesc) in cv.TEMPERATURES.items():
            add("Theta", f"{tname}/P_tr3 {ref}", f"rho_s {tdesc} / P, kinetic stress about the "
                f"{ref} mean flow", cv.dimensionless_temperature(tfun(k, rho), p3, rho_s),
                cv.dimensionless_temperature(tfun(k_t, rho_t), cv.pressure_trace3(sig_t),
                                             rho_s), p3)
        add("Theta", f"T_xx/P_yy {ref}", f"rho_s k_xx/rho / sigma_yy ({ref}; Kim and Kamrin)",
            cv.dimensionless_temperature(cv.temperature_streamwise(k, rho), sig[1, 1], rho_s),
            cv.dimensionless_temperature(cv.temperature_streamwise(k_t, rho_t),
                                         sig_t[:, 1, 1], rho_s), float(sig[1, 1]))
        add("Theta", f"T_tr3/P_tr3 {ref} rho_bulk", f"rho T / P with the bulk density ({ref})",
            cv.dimensionless_temperature(cv.temperature_trace3(k, rho), p3, rho),
            cv.dimensionless_temperature(cv.temperature_trace3(k_t, rho_t),
                                         cv.pressure_trace3(sig_t), rho_t), p3)

    if "local_P" in series:
        lp = series["local_P"]
        for dname in LOCAL_DEVIATORS:
            add("mu", f"{dname}/P_tr3 local_mean", "mean over 3D points and frames of the local "
                "ratio", np.mean(series[f"local_mu_{dname}"]), series[f"local_mu_{dname}"],
                float(lp.mean()))
            add("mu", f"{dname}/P_tr3 local_norm", "mean of the local |sigma^D| over the mean "
                "local P", np.mean(series[f"local_dev_{dname}"]) / lp.mean(),
                series[f"local_dev_{dname}"] / lp, float(lp.mean()))
        lk_t, lr_t = series["local_kin"], series["local_rho"]
        add("Theta", "T_tr3/P_tr3 local_mean", "mean over 3D points and frames of the local "
            "rho_s T / P (local velocity subtracted)", np.mean(series["local_Theta_tr3"]),
            series["local_Theta_tr3"], float(lp.mean()))
        add("Theta", "T_xx/P_tr3 local_mean", "as local_mean with k_xx/rho",
            np.mean(series["local_Theta_xx"]), series["local_Theta_xx"], float(lp.mean()))
        add("Theta", "T_tr3/P_tr3 local_fields", "rho_s tr<k>/(3<rho>)/<P> of the point-averaged "
            "local fields (local velocity subtracted)",
            cv.dimensionless_temperature(cv.temperature_trace3(lk_t.mean(0), lr_t.mean()),
                                         lp.mean(), rho_s),
            cv.dimensionless_temperature(cv.temperature_trace3(lk_t, lr_t), lp, rho_s),
            float(lp.mean()))
    return rows
