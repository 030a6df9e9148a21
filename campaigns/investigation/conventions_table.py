"""Tabulate every mu / P / Theta convention of granmix.rheology.convention_study against the paper.

Usage (after the sweeps of this folder have run):

    NUMBA_NUM_THREADS=1 .venv/bin/python campaigns/investigation/conventions_table.py \
        inv-mu0.53 inv-mu0.25 inv-mu0.8 inv-rolling --out campaigns/investigation/results

For every run (SWEEP/runs/*/snapshots.h5) and every convention it writes one row of
``conventions.csv``: the value, its block-averaged standard error, the inertial number formed with
that convention's pressure, the paper's value at that I and the ratio paper / granmix. Paper mu,
phi: eqs. (8)-(15) for mu_p = 0.53 (the fitted monodisperse set), the friction law eqs. (16)-(21)
otherwise. Paper Theta at matched I: the paper's two scalings solved for Theta with the paper's
own mu(I) and phi(I): Theta_KK = (f_KK(I) / mu(I))^6 (eq. 34) and
Theta_mod = (f_mod(I) phi(I)^2 / mu(I))^6 (eq. 35). ``runs.csv`` has one row per run: phi and
the default measures from the same frames, with the wall time of the analysis.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pandas as pd

from granmix.rheology.convention_study import convention_rows, frame_series
from granmix.rheology.model import (
    MONODISPERSE,
    SCALING_EXPONENT,
    friction_law,
    kim_kamrin_scaling,
    modified_scaling,
)
from granmix.snapshots import open_snapshots


def paper_params(mu_p: float):
    return MONODISPERSE if abs(mu_p - 0.53) < 1e-9 else friction_law(mu_p)


def paper_theta(I, params, law: str) -> float:
    mu = params.mu(I)
    f = kim_kamrin_scaling(I) if law == "kk" else modified_scaling(I) * params.phi(I) ** 2
    return float((f / mu) ** (1.0 / SCALING_EXPONENT))


def analyse_run(run_dir: Path, sweep: str, cutoff: float = 2.0,
                cells: float = 2.0) -> tuple[list[dict], dict]:
    t0 = time.monotonic()
    with open_snapshots(run_dir / "snapshots.h5") as reader:
        attrs = dict(reader.attrs)
        series = frame_series(iter(reader), attrs, cutoff_d43=cutoff, cells_per_d43=cells)
    phases = attrs["config"]["mixture"]["phase"]
    mu_p = float(phases[0]["friction"])
    mew_r = float(attrs["config"].get("engine", {}).get("contact", {}).get("mew_r", 0.0))
    backend = attrs["config"].get("engine", {}).get("backend", "numba")
    params = paper_params(mu_p)
    rows = convention_rows(series, attrs)
    phi = float(series["phi"].mean())
    base = {"sweep": sweep, "job": run_dir.name, "mu_p": mu_p, "mew_r": mew_r,
            "backend": backend, "cutoff_D43": cutoff, "cells_per_D43": cells}
    out = []
    for r in rows:
        I = r["I"]
        if r["quantity"] == "mu":
            paper = float(params.mu(I))
            extra = {}
        else:
            paper = paper_theta(I, params, "kk")
            extra = {"paper_mod": paper_theta(I, params, "mod")}
        out.append({**base, **r, "paper": paper, "ratio_paper_over_granmix": paper / r["value"],
                    **extra})
    default = next(r for r in rows if r["name"] == "dev_2d/P_tr3")
    run = {**base, "n_frames": int(len(series["phi"])), "I": default["I"],
           "mu": default["value"], "mu_stderr": default["stderr"],
           "mu_paper": float(params.mu(default["I"])), "phi": phi,
           "phi_stderr_naive": float(series["phi"].std(ddof=1) / np.sqrt(len(series["phi"]))),
           "phi_paper": float(params.phi(default["I"])),
           "analysis_wall_s": time.monotonic() - t0}
    run["mu_ratio_paper_over_granmix"] = run["mu_paper"] / run["mu"]
    run["phi_paper_minus_granmix"] = run["phi_paper"] - phi
    return out, run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweeps", nargs="+", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--cutoff", type=float, default=2.0, help="Lucy cutoff [D43] (paper: 2)")
    ap.add_argument("--cells", type=float, default=2.0, help="3D grid cells per D43")
    ap.add_argument("--tag", default="", help="suffix of the output file names")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    rows, runs = [], []
    for sweep in args.sweeps:
        for run_dir in sorted((sweep / "runs").glob("*")):
            if not (run_dir / "snapshots.h5").exists():
                continue
            r, run = analyse_run(run_dir, sweep.name, args.cutoff, args.cells)
            rows += r
            runs.append(run)
            print(f"{sweep.name}/{run_dir.name}: I {run['I']:.4g} mu {run['mu']:.4f} "
                  f"(paper {run['mu_paper']:.4f}) phi {run['phi']:.4f} "
                  f"({run['analysis_wall_s']:.0f} s)", flush=True)
    tag = f"_{args.tag}" if args.tag else ""
    pd.DataFrame(rows).to_csv(args.out / f"conventions{tag}.csv", index=False,
                              float_format="%.6g")
    pd.DataFrame(runs).to_csv(args.out / f"runs{tag}.csv", index=False, float_format="%.6g")
    (args.out / f"command{tag}.json").write_text(json.dumps(
        {"command": "conventions_table.py " + " ".join(str(s) for s in args.sweeps)
         + f" --out {args.out} --cutoff {args.cutoff} --cells {args.cells} --tag {args.tag}",
         "analysis_wall_s": time.monotonic() - t_start}, indent=1) + "\n")


if __name__ == "__main__":
    main()
