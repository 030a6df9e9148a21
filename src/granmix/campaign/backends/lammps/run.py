"""One experiment of a RunConfig on LAMMPS: the same initial state, law, dt and protocol as the
numba engine, the same outputs (``snapshots.h5``, ``run.json``).

Both cells: the Lees-Edwards bulk cell (bulk_driver.py, box-height servo in segments) and the
plane-shear cell (plane_driver.py: frozen bottom plate, rigid top plate with granmix's damped
servo, gravity; script.py ``plane_setup_commands``). The job file carries the protocol spec
(:class:`granmix.protocol.ProtocolSpec`); the ranks run :class:`granmix.protocol.ProtocolRun`.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from granmix import __version__
from granmix.campaign.backends.lammps import script
from granmix.campaign.backends.lammps.dumps import ID_OFFSET, read_plane_snapshot, read_snapshot
from granmix.campaign.backends.lammps.env import lammps_status, mpiexec
from granmix.campaign.backends.lammps.script import pair_commands, setup_commands
from granmix.campaign.cells import build_cell_of
from granmix.campaign.cells.plane import SHEAR_DAMPING_FRACTION
from granmix.campaign.run.record import run_record
from granmix.config.run import RunConfig
from granmix.core.errors import GranmixError, InputError
from granmix.engine.boundary import BP_SERVO_GAIN
from granmix.protocol import ProtocolSpec, refusal
from granmix.setup.lammps_data import from_frame, write_lammps_data
from granmix.snapshots import SnapshotWriter
from granmix.snapshots.atomic import atomic_write_json, ensure_writable_dir

SERVO_SEGMENT_STEPS = 20  # servo segment of the Lees-Edwards box (bulk_driver.py)
TIMEOUT = 24 * 3600.0  # [s] for one LAMMPS job


def _write_state(cell, tmp: Path) -> tuple[Path, np.ndarray]:
    """The cell's initial state as a LAMMPS data file; (its path, grain mass per phase)."""
    frame = cell.simulation.frame()
    data_file = tmp / "initial.data"
    data = from_frame(frame, "granmix initial state")
    # LAMMPS atom IDs start at 1: ID = granmix id + 1 (dumps.py subtracts it again).
    write_lammps_data(data_file, replace(data, ids=data.ids + ID_OFFSET))
    phase = np.asarray(frame.particles.phase)
    masses = np.array([frame.particles.mass[phase == a][0] if np.any(phase == a) else 1.0
                       for a in range(cell.mixture.n_phases)])
    return data_file, masses


def _common(cfg: RunConfig, cell, tmp: Path) -> dict:
    """What every job holds: the protocol, the time step and the files."""
    (tmp / "dumps").mkdir()
    spec = ProtocolSpec.from_run_config(cfg, cell.D43, cell.rho_s)
    return {"cell": cfg.cell.kind, "protocol": spec.to_job(), "dt": cell.simulation.dt,
            "dump_folder": str(tmp / "dumps"), "log": str(tmp / "log.lammps"),
            "result": str(tmp / "result.json")}


def _plane_job(cfg: RunConfig, cell, tmp: Path) -> dict:
    """The job of a plane-shear cell (granmix's :class:`~granmix.campaign.cells.plane.Cell`)."""
    sim = cell.simulation
    data_file, masses = _write_state(cell, tmp)
    ids = sim.id
    groups = {script.BOTTOM: ids[sim.group == 0] + ID_OFFSET,
              script.TOP: ids[sim.group == 1] + ID_OFFSET,
              script.BOTTOM_FACE: np.asarray(cell.bottom_face_ids) + ID_OFFSET,
              script.TOP_FACE: np.asarray(cell.top_face_ids) + ID_OFFSET}
    compaction = cell.servo("compaction")
    pair_lines = pair_commands(sim.law, masses, per_pair=True)
    load = compaction.direction * compaction.pressure * compaction.area
    return {
        "commands": script.plane_setup_commands(
            data_file, pair_lines, dt=sim.dt, skin=cfg.engine.skin * cell.mixture.d_min,
            groups=groups, load=load, damping=compaction.damping, gravity=cell.gravity),
        "pair_lines": pair_lines, "area": cell.area, "n_top": len(groups[script.TOP]),
        "damping_shear": compaction.damping * SHEAR_DAMPING_FRACTION, **_common(cfg, cell, tmp),
    }


def _job(cfg: RunConfig, cell, tmp: Path) -> dict:
    """The job of a Lees-Edwards bulk cell."""
    sim = cell.simulation
    data_file, masses = _write_state(cell, tmp)
    return {
        "commands": setup_commands(data_file, pair_commands(sim.law, masses), dt=sim.dt,
                                   skin=cfg.engine.skin * cell.mixture.d_min),
        "segment_steps": SERVO_SEGMENT_STEPS,
        # d ln Ly / dt = gain (sigma_yy - P): the gain the numba engine's BoxServo resolved
        "servo_gain": float(sim.boundary.params[BP_SERVO_GAIN]),
        **_common(cfg, cell, tmp),
    }


def _launch(job_file: Path, mpi: int, timeout: float) -> None:
    argv = [sys.executable, "-m", "granmix.campaign.backends.lammps.rank", str(job_file)]
    exe = mpiexec()
    if mpi > 1:
        if exe is None:
            raise InputError("--mpi", mpi, "1 (no mpiexec beside this Python: install mpich)")
        argv = [exe, "-n", str(mpi)] + argv
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=env)
    if proc.returncode != 0:
        log = job_file.parent / "log.lammps"
        text = proc.stderr + proc.stdout + (log.read_text() if log.exists() else "")
        tail = "\n".join(text.splitlines()[-25:])
        raise GranmixError(f"LAMMPS run failed (exit {proc.returncode}):\n{tail}")


def run_lammps_experiment(cfg: RunConfig, out, *, mpi: int = 1, label: str = "",
                          timeout: float = TIMEOUT) -> dict:
    """Run ``cfg`` on LAMMPS into ``out`` (snapshots.h5, run.json); returns run.json's content.

    Parameters
    ----------
    cfg : a RunConfig, either cell (``plane_shear`` or ``lees_edwards``), with settings LAMMPS
        honours (the config validator checks them: granmix.protocol.capabilities)
    mpi : MPI ranks (``mpiexec -n mpi`` of the mpich wheel)
    """
    ok, why = lammps_status()
    if not ok:
        raise InputError("engine.backend", "lammps", f"an installed LAMMPS: {why}")
    if not (isinstance(mpi, int) and mpi >= 1):
        raise InputError("--mpi", mpi, "an integer >= 1")
    e = cfg.engine
    problem = refusal("lammps", integrator=e.integrator, history=e.contact.history,
                      mew_r=e.contact.mew_r, clamp_normal=e.contact.clamp_normal)
    if problem is not None:  # a config validated for the numba backend
        raise InputError("engine", problem, "settings LAMMPS honours")
    out = ensure_writable_dir(Path(out))
    wall0 = time.monotonic()
    plane = cfg.cell.kind == "plane_shear"
    cell = build_cell_of(cfg, threads=1)
    (out / "run.json").unlink(missing_ok=True)
    snapshots = out / "snapshots.h5"
    snapshots.unlink(missing_ok=True)
    with tempfile.TemporaryDirectory(prefix="granmix-lammps-") as tmp:
        tmp = Path(tmp)
        job = (_plane_job if plane else _job)(cfg, cell, tmp)
        (tmp / "job.json").write_text(json.dumps(job))
        _launch(tmp / "job.json", mpi, timeout)
        result = json.loads((tmp / "result.json").read_text())
        dumps = Path(job["dump_folder"])
        read = _plane_reader(cell) if plane else read_snapshot
        with SnapshotWriter(snapshots, cell.snapshot_attrs(cfg), mode="w") as writer:
            for k, meta in enumerate(result["frames"]):
                writer.write(read(dumps / f"atoms.{k}.txt", dumps / f"pairs.{k}.txt", meta))
    engine = {"backend": "lammps", "integrator": cfg.engine.integrator,
              "history": cfg.engine.contact.history, **result["engine"]}
    versions = {"granmix": __version__, "numpy": np.__version__,
                "lammps": str(result["lammps_version"]), "python": platform.python_version()}
    info = run_record(cfg, cell, result["measured"], label=label, versions=versions,
                      engine=engine, wall_time=time.monotonic() - wall0, restarts=0,
                      sampling_steps=result["sampling_steps"],
                      sampling_wall=result["sampling_wall"])
    info["resumed_from_step"] = None  # no checkpoints: every LAMMPS run starts at step 0
    atomic_write_json(out / "run.json", info)
    return info


def _plane_reader(cell):
    """read(atoms_file, pairs_file, meta) -> Frame for a plane-shear cell."""
    sim = cell.simulation
    box = sim.boundary.box()
    frozen_ids = sim.id[sim.frozen]
    faces = {"bottom": np.asarray(cell.bottom_face_ids), "top": np.asarray(cell.top_face_ids)}

    def read(atoms_file, pairs_file, meta):
        return read_plane_snapshot(atoms_file, pairs_file, meta, box, frozen_ids, faces)

    return read
