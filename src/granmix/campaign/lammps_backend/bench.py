"""Both engines on the same Lees-Edwards cell, side by side: particle-steps per second.

``python -m granmix.campaign.lammps_backend.bench N [N ...] [--cores C]``

Each engine runs the full protocol of the same RunConfig (same initial state, law, dt); the
rate is run.json's ``particle_steps_per_second``, measured over the sampling window (snapshot
writing included, as for the numba engine). The numba engine runs on 1 and C threads, LAMMPS
on 1 and C MPI ranks.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

from granmix.config.run import RunConfig

PHI = 0.58  # about the compacted solid fraction at I = 0.1


def bench_config(n: int, seed: int = 1) -> RunConfig:
    """A cube Lees-Edwards cell of about ``n`` 5 mm grains at I = 0.1, P = 2 kPa; a short
    protocol (5 t_p compaction, 0.5 strain to steady, 0.3 strain sampled)."""
    side = (n * math.pi / 6.0 / PHI) ** (1.0 / 3.0)  # [D43]
    return RunConfig.model_validate({
        "seed": seed,
        "cell": {"kind": "lees_edwards", "length_x": side, "length_z": side, "bed_height": side},
        "state": {"pressure": 2000.0, "inertial_number": 0.1},
        "protocol": {"compaction_time": 5.0, "ramp_strain": 0.1, "steady_window_strain": 0.5,
                     "steady_rel_tol": 0.2, "max_transient_strain": 0.5},
        "sampling": {"interval_strain": 0.1, "window_strain": 0.3},
    })


def compare_engines(n: int, cores: int = 2) -> list[dict]:
    """One row per (engine, parallelism): particle-steps/s, N, wall time of the run."""
    from granmix.campaign.experiment import run_experiment
    from granmix.campaign.lammps_backend.run import run_lammps_experiment

    cfg = bench_config(n)
    rows = []
    with tempfile.TemporaryDirectory(prefix="granmix-bench-") as tmp:
        for par in sorted({1, cores}):
            out = Path(tmp) / f"numba{par}"
            info = run_experiment(cfg, out, threads=par, quiet=True)
            rows.append({"engine": "numba", "threads_or_ranks": par, **_row(info)})
            out = Path(tmp) / f"lammps{par}"
            info = run_lammps_experiment(cfg, out, mpi=par)
            rows.append({"engine": "lammps", "threads_or_ranks": par, **_row(info)})
    return rows


def _row(info: dict) -> dict:
    return {"n_particles": info["n_particles"],
            "particle_steps_per_second": info["particle_steps_per_second"],
            "wall_time": info["wall_time"], "mean_contact_number": info["mean_contact_number"]}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("n", type=int, nargs="+", help="particle numbers")
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args(argv)
    for n in args.n:
        for row in compare_engines(n, args.cores):
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
