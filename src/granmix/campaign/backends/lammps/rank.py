"""The in-rank entry point of a LAMMPS run: every MPI rank runs this.

``[mpiexec -n R] python -m granmix.campaign.backends.lammps.rank job.json``

It sets LAMMPS up from the job's commands and runs :class:`granmix.protocol.ProtocolRun` on the
cell's driver (bulk_driver.py, plane_driver.py). Rank 0 writes the result JSON; snapshots are
``write_dump`` text files the parent process (run.py) converts.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from granmix.campaign.backends.lammps.bulk_driver import BulkDriver
from granmix.campaign.backends.lammps.env import preload_mpi
from granmix.campaign.backends.lammps.plane_driver import PlaneDriver
from granmix.protocol import ProtocolRun, ProtocolSpec

DRIVERS = {"lees_edwards": BulkDriver, "plane_shear": PlaneDriver}


def main(job_path: str) -> None:
    job = json.loads(Path(job_path).read_text())
    preload_mpi()
    import lammps

    lmp = lammps.lammps(cmdargs=["-screen", "none", "-nocite", "-log", job["log"]])
    try:
        lmp.commands_list(job["commands"])
        driver = DRIVERS[job["cell"]](lmp, job)
        result = ProtocolRun(ProtocolSpec.from_job(job["protocol"]), driver).run_to_end()
        out = {"measured": result.to_json(), "frames": driver.frames,
               "sampling_steps": result.sampling_steps, "sampling_wall": result.sampling_wall,
               "engine": {**driver.engine_info(), "mpi_ranks": lmp.extract_setting("world_size")},
               "lammps_version": lmp.version()}
        rank = lmp.extract_setting("world_rank")
    finally:
        lmp.close()
    if rank == 0:
        Path(job["result"]).write_text(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
