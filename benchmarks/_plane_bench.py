"""Both engines on the same cell, side by side: particle-steps per second.

``python benchmarks/_plane_bench.py N [N ...] [--cores C]`` (Lees-Edwards cell,
full protocol). The plane-shear comparison (``benchmarks/vs_lammps_plane.py``) uses the
``plane_*`` helpers below: one sheared plane-shear state made by the numba engine's protocol,
tiled in x and z for larger N, run by both engines from the same state with the same law, dt,
servo and drive.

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
from typing import TYPE_CHECKING

from granmix.config.run import RunConfig

if TYPE_CHECKING:
    from granmix.campaign.cells.plane import Cell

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
        # what LAMMPS honours; the numba engine runs the same
        "engine": {"integrator": "velocity_verlet", "contact": {"history": "projected"}},
    })


def compare_engines(n: int, cores: int = 2) -> list[dict]:
    """One row per (engine, parallelism): particle-steps/s, N, wall time of the run."""
    from granmix.campaign.backends.lammps.run import run_lammps_experiment
    from granmix.campaign.run.experiment import run_experiment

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


def plane_bench_config(seed: int = 1) -> RunConfig:
    """The plane-shear cell of the benchmark: Lx = Lz = 14 D43 and 18.4 D43 of bed, about 4000
    flow grains of 5 mm (monodisperse, the default law), P = 2 kPa, I = 0.1, no gravity. Loose
    packing at phi 0.35 (the insertion limit; less plate travel than the default 0.3), 40 t_p
    of compaction (the plate travels ~13 D43 at v_c in ~30 t_p) and a 0.3 strain ramp: a
    sheared dense bed."""
    return RunConfig.model_validate({
        "seed": seed,
        "cell": {"kind": "plane_shear", "length_x": 14.0, "length_z": 14.0, "bed_height": 18.4,
                 "initial_solid_fraction": 0.35},
        "state": {"pressure": 2000.0, "inertial_number": 0.1},
        "protocol": {"compaction_time": 40.0, "ramp_strain": 0.3},
    })


def plane_bench_cell(cfg: RunConfig, threads: int = 2) -> tuple[Cell, float]:
    """The cell of ``cfg`` after the numba engine's compaction and ramp (the protocol's own
    phases), and the top-plate speed V [m/s]."""
    from granmix.campaign.cells.plane import build_cell
    from granmix.protocol import ProtocolRun, ProtocolSpec

    cell = build_cell(cfg, threads=threads)
    run = ProtocolRun(ProtocolSpec.from_run_config(cfg, cell.D43, cell.rho_s), cell)
    while run.phase != "transient":
        run.step()
    return cell, run.V_target


def tiled_plane_cell(cell: Cell, V: float, nx: int = 1, nz: int = 1,
                     threads: int | None = None) -> Cell:
    """A new cell: ``cell``'s current state copied nx x nz times in x and z (plates included,
    a periodic state stays periodic), its engine Simulation in the shear phase (the servo's
    shear damping, springs from zero, plate velocity (V, 0, 0))."""
    from dataclasses import replace

    import numpy as np

    from granmix.engine import Boundary, State

    f = cell.simulation.frame()
    p, box = f.particles, f.box
    n, length = len(p), box.hi - box.lo
    copies = [(a, b) for a in range(nx) for b in range(nz)]

    def tile(x, shift=None):
        if shift is None:
            return np.concatenate([x] * len(copies))
        return np.concatenate([x + shift * a * length[0] * np.array([1.0, 0.0, 0.0])
                               + shift * b * length[2] * np.array([0.0, 0.0, 1.0])
                               for a, b in copies])

    ids = np.concatenate([p.id + k * n for k in range(len(copies))])
    faces = [np.concatenate([np.asarray(x) + k * n for k in range(len(copies))])
             for x in (cell.bottom_face_ids, cell.top_face_ids)]
    group_of_id = tile(cell.group_of_id)
    state = State(position=tile(p.position, 1.0), velocity=tile(p.velocity),
                  omega=tile(p.omega), radius=tile(p.radius), mass=tile(p.mass),
                  phase=tile(p.phase), frozen=tile(p.frozen), id=ids, group=group_of_id[ids])
    hi = box.lo + length * np.array([nx, 1.0, nz])
    new = replace(cell, simulation=None, area=cell.area * nx * nz, bottom_face_ids=faces[0],
                  top_face_ids=faces[1], group_of_id=group_of_id,
                  threads=cell.threads if threads is None else threads)
    new.simulation = new.make_simulation(state, Boundary(box.lo, hi, y="bounded"), "shear")
    new.set_drive(V)
    return new


def plane_lammps_commands(cfg: RunConfig, cell: Cell, tmp: Path) -> list[str]:
    """The backend's LAMMPS set-up of ``cell``'s current state (script.plane_setup_commands
    via run.py), with the servo's shear-phase damping: the state the numba engine runs."""
    from granmix.campaign.backends.lammps.run import _plane_job
    from granmix.campaign.backends.lammps.script import SERVO_DAMPER, TOP

    job = _plane_job(cfg, cell, tmp)
    return job["commands"] + [
        f"unfix {SERVO_DAMPER}",
        f"fix {SERVO_DAMPER} {TOP} viscous {float(job['damping_shear'] / job['n_top'])!r}"]


def time_numba_plane(cell: Cell, V: float, *, threads: int, steps: int, repeats: int,
                     warmup: int) -> dict:
    """granmix on a copy of ``cell``'s state with ``threads`` threads: ``warmup`` steps
    (compilation, first lists), then ``repeats`` x ``steps``; rate = N_flow x steps / wall of
    the fastest repeat."""
    import time

    sim = tiled_plane_cell(cell, V, threads=threads).simulation
    sim.run(warmup)
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim.run(steps)
        walls.append(time.perf_counter() - t0)
    n = int((~sim.frozen).sum())
    return {"engine": "granmix", "n": n, "n_wall": int(sim.frozen.sum()), "threads": threads,
            "steps": steps, "wall_s": walls, "rate": n * steps / min(walls),
            "Z": sim.mean_contact_number()}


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
