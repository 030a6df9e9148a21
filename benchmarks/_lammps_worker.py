"""One LAMMPS job, run as ``[mpiexec -n R] python _lammps_worker.py job.json``.

The job file (JSON) holds ``commands`` (LAMMPS input lines run once, the set-up), ``runs`` (a list
of ``{"label", "steps", "pre", "report"}``: each is one ``run`` command timed on its own, after
the commands in ``pre``; its own ``report`` replaces the job's), optional ``cmdargs``
(e.g. ``["-sf", "omp", "-pk", "omp", "2"]``), ``log`` (LAMMPS log file) and ``result`` (JSON
written by rank 0: per run, wall seconds around ``run`` and the equal-style variables named in
``report``, evaluated after the run). Kept free of granmix so it runs under any Python that has
``lammps``.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _lammps_env import preload_mpi  # noqa: E402

preload_mpi()
import lammps  # noqa: E402


def main(job_path: str) -> None:
    job = json.loads(Path(job_path).read_text())
    args = ["-screen", "none", "-nocite", "-log", job.get("log", "none")] + job.get("cmdargs", [])
    lmp = lammps.lammps(cmdargs=args)
    rank = lmp.extract_setting("world_rank")
    t0 = time.perf_counter()
    lmp.commands_list(job["commands"])
    out = {"ranks": lmp.extract_setting("world_size"), "setup_s": time.perf_counter() - t0,
           "natoms": lmp.get_natoms(), "runs": []}
    for run in job.get("runs", []):
        lmp.commands_list(run.get("pre", []))
        t0 = time.perf_counter()
        lmp.command(f"run {int(run['steps'])}")
        wall = time.perf_counter() - t0
        values = {name: lmp.extract_variable(name)
                  for name in run.get("report", job.get("report", []))}
        out["runs"].append({"label": run["label"], "steps": int(run["steps"]), "wall_s": wall,
                            **values})
    for line in job.get("after", []):
        lmp.command(line)
    if rank == 0 and job.get("result"):
        # Before close(): a rank lost while MPI shuts down must not lose the measurement.
        tmp = Path(job["result"] + ".part")
        tmp.write_text(json.dumps(out, indent=1))
        tmp.replace(job["result"])
    lmp.close()


if __name__ == "__main__":
    main(sys.argv[1])
