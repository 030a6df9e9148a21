"""One experiment of a RunConfig on LAMMPS: the same initial state, law, dt and protocol as the
numba engine, the same outputs (``snapshots.h5``, ``run.json``).

Both cells: the Lees-Edwards bulk cell (protocol.py, box-height servo in segments) and the
plane-shear cell (plane.py: frozen bottom plate, rigid top plate with granmix's damped servo,
gravity; script.py ``plane_setup_commands``).
"""

from __future__ import annotations

import json
import math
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
from granmix.campaign.bulk_cell import build_bulk_cell
from granmix.campaign.cell import build_cell
from granmix.campaign.lammps_backend import script
from granmix.campaign.lammps_backend.dumps import ID_OFFSET, read_plane_snapshot, read_snapshot
from granmix.campaign.lammps_backend.env import lammps_status, mpiexec
from granmix.campaign.lammps_backend.script import pair_commands, setup_commands
from granmix.config.run import RunConfig, inertial_time
from granmix.core.errors import GranmixError, InputError
from granmix.setup.lammps_data import from_frame, write_lammps_data
from granmix.snapshots import SnapshotWriter
from granmix.snapshots.atomic import atomic_write_json, ensure_writable_dir

SEGMENT_STEPS = 20  # fixed-volume segment between two box rescalings (see protocol.py)
SERVO_MODULUS = 10.0  # [P], as granmix.engine.BoxServo
SERVO_TIME = 50.0  # [t_c], as granmix.engine.BoxServo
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
    (tmp / "dumps").mkdir()
    return {"pressure": cfg.state.pressure, "dt": cell.simulation.dt,
            "t_p": inertial_time(cell.D43, cell.rho_s, cfg.state.pressure), "rho_s": cell.rho_s,
            "D43": cell.D43, "inertial_number": cfg.state.inertial_number,
            "top_speed": cfg.state.top_speed,
            "protocol": cfg.protocol.model_dump(), "sampling": cfg.sampling.model_dump(),
            "dump_folder": str(tmp / "dumps"), "log": str(tmp / "log.lammps"),
            "result": str(tmp / "result.json")}


def _plane_job(cfg: RunConfig, cell, tmp: Path) -> dict:
    """The job of a plane-shear cell (granmix's :class:`~granmix.campaign.cell.Cell`)."""
    sim = cell.simulation
    data_file, masses = _write_state(cell, tmp)
    ids = sim.id
    groups = {script.BOTTOM: ids[sim.group == 0] + ID_OFFSET,
              script.TOP: ids[sim.group == 1] + ID_OFFSET,
              script.BOTTOM_FACE: np.asarray(cell.bottom_face_ids) + ID_OFFSET,
              script.TOP_FACE: np.asarray(cell.top_face_ids) + ID_OFFSET}
    compaction, shear = cell.servo("compaction"), cell.servo("shear")
    pair_lines = pair_commands(sim.law, masses, per_pair=True)
    load = shear.direction * shear.pressure * shear.area
    return {
        "cell": "plane_shear",
        "commands": script.plane_setup_commands(
            data_file, pair_lines, dt=sim.dt, skin=cfg.engine.skin * cell.mixture.d_min,
            groups=groups, load=load, damping=compaction.damping, gravity=cell.gravity),
        "pair_lines": pair_lines, "area": cell.area, "n_top": len(groups[script.TOP]),
        "damping_shear": shear.damping, **_common(cfg, cell, tmp),
    }


def _job(cfg: RunConfig, cell, tmp: Path) -> dict:
    """The job of a Lees-Edwards bulk cell."""
    sim = cell.simulation
    data_file, masses = _write_state(cell, tmp)
    P = cfg.state.pressure
    (tmp / "dumps").mkdir()
    return {
        "commands": setup_commands(data_file, pair_commands(sim.law, masses), dt=sim.dt,
                                   skin=cfg.engine.skin * cell.mixture.d_min),
        "pressure": P, "dt": sim.dt, "segment_steps": SEGMENT_STEPS,
        "servo_modulus": SERVO_MODULUS * P, "servo_time": SERVO_TIME * sim.t_c,
        "t_p": inertial_time(cell.D43, cell.rho_s, P), "rho_s": cell.rho_s, "D43": cell.D43,
        "inertial_number": cfg.state.inertial_number,
        "protocol": cfg.protocol.model_dump(), "sampling": cfg.sampling.model_dump(),
        "dump_folder": str(tmp / "dumps"), "log": str(tmp / "log.lammps"),
        "result": str(tmp / "result.json"),
    }


def _launch(job_file: Path, mpi: int, timeout: float) -> None:
    argv = [sys.executable, "-m", "granmix.campaign.lammps_backend.protocol", str(job_file)]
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
                          quiet: bool = True, timeout: float = TIMEOUT) -> dict:
    """Run ``cfg`` on LAMMPS into ``out`` (snapshots.h5, run.json); returns run.json's content.

    Parameters
    ----------
    cfg : a RunConfig, either cell (``plane_shear`` or ``lees_edwards``)
    mpi : MPI ranks (``mpiexec -n mpi`` of the mpich wheel)
    quiet : kept for the signature of :func:`granmix.campaign.experiment.run_experiment`
        (LAMMPS runs silently; its log is not kept)
    """
    ok, why = lammps_status()
    if not ok:
        raise InputError("engine.backend", "lammps", f"an installed LAMMPS: {why}")
    if not (isinstance(mpi, int) and mpi >= 1):
        raise InputError("--mpi", mpi, "an integer >= 1")
    out = ensure_writable_dir(Path(out))
    wall0 = time.monotonic()
    plane = cfg.cell.kind == "plane_shear"
    cell = build_cell(cfg, threads=1) if plane else build_bulk_cell(cfg, threads=1)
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
            for k, meta in enumerate(result.pop("frames")):
                writer.write(read(dumps / f"atoms.{k}.txt", dumps / f"pairs.{k}.txt", meta))
    sim = cell.simulation
    engine = {"backend": "lammps", "mpi_ranks": result.pop("ranks"),
              "integrator": "velocity_verlet", "history": "projected"}
    if plane:
        engine.update(pair_style="granular", top_plate="fix rigid single + addforce + viscous")
        extra = {"chunk_stresses": result.pop("chunk_stresses")}
    else:
        engine["segment_steps"] = result.pop("segment_steps")
        extra = {"plate_friction": None, "servo_stress_tail": result.pop("stress_log")[-200:]}
    info = {
        "complete": True, "label": label, "config": cfg.resolved(),
        "versions": {"granmix": __version__, "numpy": np.__version__,
                     "lammps": str(result.pop("lammps_version")),
                     "python": platform.python_version()},
        "engine": engine,
        "seed": cfg.seed, "wall_time": time.monotonic() - wall0,
        "target_inertial_number": cfg.state.inertial_number, "pressure": cfg.state.pressure,
        "D43": cell.D43, "rho_s": cell.rho_s, "k_n": sim.law.k_n, "dt": sim.dt, "t_c": sim.t_c,
        "n_particles": cell.n_free, "n_wall_particles": cell.n_frozen,
        "geometry": cfg.cell.kind, "restarts": 0, "resumed_from_step": None,
        "particle_steps_per_second": cell.n_free * result.pop("sampling_steps")
        / max(result.pop("sampling_wall"), 1e-9),
        **extra, **result,
    }
    if not math.isfinite(info["pressure_error"]):
        raise GranmixError("run: the measured normal stress is not finite during sampling")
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
