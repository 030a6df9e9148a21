"""Acceptance measures of the plane-shear wall cell's top-plate servo (docs/servo.md).

One run of the annotated ``simple-shear`` example (shrunk by the options), then its coarse
graining, then, from the bulk (the analysed region, 3 D43 from each plate):

- ``rate_ratio``: least-squares shear rate of the upper half of the bulk over the lower half;
- ``r2``: R^2 of one straight line through the bulk velocity profile;
- ``I_bulk``: the bulk inertial number of ``granmix cg`` (P = tr(sigma)/3, the paper's) and
  ``I_yy`` (the same with the bulk sigma_yy), against the target;
- ``plate_error``: mean plate normal stress over the sampling window / P - 1;
- ``slip_bottom`` / ``slip_top``: the bulk line extrapolated to each plate's face plane against
  the plate's velocity, in units of V (the velocity the bulk line misses at the wall);
- ``vy_rms``: rms of the top plate's vertical velocity during sampling, in units of the
  bulk's velocity fluctuation sqrt(T) and of D43 gammadot.

Usage (one thread, runs one after another)::

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/servo_acceptance.py --I 0.1 --out /tmp/s01
"""

from __future__ import annotations

import argparse
import json
import math
import pickle
import time
import tomllib
from pathlib import Path

import numpy as np
import xarray as xr

from granmix.campaign.cells import SnapshotSink, build_cell_of
from granmix.campaign.run.experiment import SNAPSHOTS, bulk_measure
from granmix.config.examples import example
from granmix.config.run import RunConfig
from granmix.protocol import ProtocolRun, ProtocolSpec
from granmix.protocol.machine import COMPACTION_CHUNKS
from granmix.rheology.measures import coarse_grain_run, velocity_profile_shape

RECORD_EVERY = 20  # steps between two records of the plate's vertical velocity


def make_config(a) -> RunConfig:
    data = tomllib.loads(example("simple-shear"))
    data["seed"] = a.seed
    data["cell"].update(length_x=a.lx, length_z=a.lx, bed_height=a.height)
    data["state"]["inertial_number"] = a.I
    if a.speed is not None:  # a corrected plate speed for the same target I
        del data["state"]["inertial_number"]
        data["state"]["top_speed"] = a.speed
    data["protocol"].update(compaction_time=a.compaction, steady_window_strain=a.window / 2,
                            max_transient_strain=a.transient, ramp_strain=0.2)
    data["sampling"].update(interval_strain=a.window / 20, window_strain=a.window)
    data.pop("checkpoint")
    for item in a.set or []:
        section, rest = item.split(".", 1)
        key, value = rest.split("=")
        target = data.setdefault(section, {})
        for part in key.split(".")[:-1]:
            target = target.setdefault(part, {})
        target[key.split(".")[-1]] = json.loads(value)
    return RunConfig.model_validate(data)


def compacted(cfg: RunConfig, cache: Path | None):
    """The cell and protocol at the end of compaction (cached: compaction does not depend on
    the shear servo or the target I)."""
    cell = build_cell_of(cfg, threads=1)
    shear = ProtocolRun(ProtocolSpec.from_run_config(cfg, cell.D43, cell.rho_s), cell,
                        measure=bulk_measure(cell, cfg))
    if cache is not None and cache.exists():
        with open(cache, "rb") as f:
            data, progress = pickle.load(f)
        table = cell.simulation.groups_table
        if data["groups_table"].shape != table.shape:  # a cache of another engine version
            old, new = data["groups_table"], np.zeros(table.shape)
            n = min(old.shape[1], new.shape[1])  # the columns both have come first
            new[:, :n] = old[:, :n]
            data["groups_table"] = new
        cell.restore_simulation(data, "compaction", threads=1)
        shear.load_progress(progress)
        return cell, shear
    while not (shear.phase == "compaction" and shear.chunk == COMPACTION_CHUNKS):
        shear.step()
    if cache is not None:
        with open(cache, "wb") as f:
            pickle.dump((cell.simulation.export_state(), shear.progress_state()), f)
    return cell, shear


def run(cfg: RunConfig, out: Path, cache: Path | None = None) -> tuple[dict, np.ndarray]:
    out.mkdir(parents=True, exist_ok=True)
    (out / SNAPSHOTS).unlink(missing_ok=True)
    t0 = time.monotonic()
    cell, shear = compacted(cfg, cache)
    vy: list[float] = []
    trace: list[tuple] = []
    plain_advance = cell.advance

    def advance(n):
        if shear.phase == "compaction":
            return plain_advance(n)
        done = 0
        while done < n:
            k = min(RECORD_EVERY, n - done)
            plain_advance(k)
            done += k
            sim = cell.simulation
            v = sim.group_velocity("top")[1]
            trace.append((sim.time, cell.gap(), v, sim.group_force("top")[1] / cell.area,
                          shear.phase == "sampling"))
            if shear.phase == "sampling":
                vy.append(v)

    cell.advance = advance
    cell.sink = SnapshotSink(out / SNAPSHOTS, cell.snapshot_attrs(cfg))
    try:
        result = shear.run_to_end()
    finally:
        cell.sink.close()
    info = {"wall_time": time.monotonic() - t0, "steady": shear.steady,
            "steady_strain": shear.steady_strain, "V": shear.V_target, "gap": shear.gap,
            "n_free": cell.n_free, **result.to_json()}
    (out / "run.json").write_text(json.dumps({**info, "D43": cell.D43, "complete": True,
                                              "pressure": shear.P}))
    np.save(out / "plate_trace.npy", np.array(trace))
    return info, np.array(vy)


def measure(cfg: RunConfig, out: Path, info: dict, vy: np.ndarray) -> dict:
    ds, summary = coarse_grain_run(out)
    ds = xr.open_dataset(out / "profiles.nc")
    D, P, rho_s = summary["D43"], cfg.state.pressure, summary["rho_s"]
    mask = ds["analysed"].values.astype(bool)
    y = ds["y"].values[mask]
    vx = ds["velocity"].values[mask, 0]
    coef = np.polyfit(y, vx, 1)
    shape = velocity_profile_shape(y, vx)
    V = info["V"]
    bottom, top = ds.attrs["bottom_y"], ds.attrs["top_y"]
    syy = float(ds["stress"].values[mask, 1, 1].mean())
    gammadot = summary["gammadot"]["value"]
    T = float(np.nanmean(ds["T"].values[mask]))
    return {
        "I_target": cfg.state.inertial_number or info["I_target"], "V": info["V"],
        "n_free": info["n_free"],
        "wall_time_s": round(info["wall_time"], 1), "steady": info["steady"],
        "rate_ratio": shape["rate_ratio_upper_lower"], "r2": shape["r2"],
        "I_bulk": summary["I"]["value"], "I_bulk_err": summary["I"]["stderr"],
        "I_yy": abs(gammadot) * D / math.sqrt(syy / rho_s),
        "gammadot_over_V_gap": gammadot / (V / info["gap"]),
        "P_bulk_over_P": summary["P"]["value"] / P, "syy_bulk_over_P": syy / P,
        "phi": summary["phi"]["value"], "mu": summary["mu"]["value"],
        "plate_error": info["plate_normal_stress"] / P - 1.0,
        "slip_bottom": float(np.polyval(coef, bottom)) / V,
        "slip_top": 1.0 - float(np.polyval(coef, top)) / V,
        "vy_rms_over_sqrtT": float(vy.std() / math.sqrt(T)) if len(vy) else None,
        "vy_rms_over_D_gammadot": float(vy.std() / (D * gammadot)) if len(vy) else None,
        "vy_mean_over_sqrtT": float(vy.mean() / math.sqrt(T)) if len(vy) else None,
        "inertial_matching": info.get("inertial_matching"),
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--I", type=float, required=True, help="target inertial number")
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--lx", type=float, default=6.0, help="Lx = Lz [D43]")
    p.add_argument("--height", type=float, default=12.0, help="bed height [D43]")
    p.add_argument("--compaction", type=float, default=40.0, help="[t_p]")
    p.add_argument("--window", type=float, default=1.0, help="sampling window [strain]")
    p.add_argument("--transient", type=float, default=2.0, help="max transient [strain]")
    p.add_argument("--set", action="append", help="SECTION.KEY=JSON override")
    p.add_argument("--speed", type=float, help="plate speed V [m/s] instead of V(I target)")
    a = p.parse_args()
    cfg = make_config(a)
    cache = a.out.parent / f"compacted_s{a.seed}_lx{a.lx}_h{a.height}_c{a.compaction}.pkl"
    info, vy = run(cfg, a.out, cache)
    info["I_target"] = a.I
    row = measure(cfg, a.out, info, vy)
    row["args"] = {k: v for k, v in vars(a).items() if k != "out"}
    print(json.dumps(row))
    with open(a.out.parent / "servo_acceptance.jsonl", "a") as f:
        f.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
