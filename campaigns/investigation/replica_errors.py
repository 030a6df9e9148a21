"""Do a sweep's replicated points scatter as their error bars say? Rerun and compare.

Reruns the replicated state points of one committed sweep of the reduced campaign (the runs
whose job names start with the given targets, each from its own run.json config, with the code
of today), coarse-grains them, and prints per run the errors of mu and phi with their effective
samples (docs/measures.md#errors), then per point the standard deviation of the replicas, their
mean stated error and chi2/dof about their mean. Runs go to OUT/<sweep>/ (not committed):

    python campaigns/investigation/replica_errors.py 1a_density_1050 --out inv/replicas
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from granmix.campaign.run.experiment import run_experiment
from granmix.config.run import RunConfig
from granmix.rheology.measures import coarse_grain_run

SWEEPS = Path(__file__).resolve().parents[1] / "paper" / "results" / "reduced" / "sweeps"


def rerun(job: Path, out: Path) -> dict:
    """Run one committed job's config into ``out``; its summary's mu and phi entries."""
    cfg = json.loads((job / "run.json").read_text())["config"]
    run_experiment(RunConfig.model_validate(cfg), out, threads=1, quiet=True,
                   handle_signals=False, force=True)
    coarse_grain_run(out)
    summary = json.loads((out / "summary.json").read_text())
    return {key: summary[key] for key in ("mu", "phi")}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sweep", help="a folder name under campaigns/paper/results/reduced/sweeps")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--points", nargs="+", default=["I0.5", "I0.1797"],
                    help="job-name prefixes of the replicated points")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    jobs = sorted(p for p in (SWEEPS / args.sweep / "runs").iterdir()
                  if p.name.split("_")[0] in args.points)
    outs = [args.out / args.sweep / job.name for job in jobs]
    with ProcessPoolExecutor(args.workers) as pool:
        results = dict(zip((j.name for j in jobs), pool.map(rerun, jobs, outs), strict=True))
    for name, r in results.items():
        mu, phi = r["mu"], r["phi"]
        print(f"{name}: mu {mu['value']:.4f} +- {mu['stderr']:.4f} "
              f"({mu['effective_samples']:.0f} effective), phi {phi['value']:.4f} +- "
              f"{phi['stderr']:.4f} ({phi['effective_samples']:.1f} effective)")
    for point in args.points:
        group = [r for name, r in results.items() if name.split("_")[0] == point]
        if len(group) < 2:
            continue
        for key in ("mu", "phi"):
            v = np.array([r[key]["value"] for r in group])
            e = np.array([r[key]["stderr"] for r in group])
            chi2 = float(np.sum((v - v.mean()) ** 2 / e**2) / (len(v) - 1))
            print(f"{point} {key}: sd of {len(v)} replicas {v.std(ddof=1):.4f}, mean stated "
                  f"error {e.mean():.4f}, chi2/dof {chi2:.2f}")


if __name__ == "__main__":
    main()
