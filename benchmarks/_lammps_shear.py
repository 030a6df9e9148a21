"""shear-LE in LAMMPS: the input, a job runner (MPI ranks via the mpich wheel) and state builders.

The contact law is ``pair gran/hooke/history`` with the granmix parameters translated:
LAMMPS damps with ``m_eff * gamma`` (gamma per unit mass, 1/s), so ``gamma_n = eta_n / m*`` and
``gamma_t = eta_t / m*``; ``xmu = mu_p``; ``dampflag = 1`` (tangential dashpot on). Lees-Edwards
is the tilted box of ``fix deform 1 xy erate gammadot remap v flip yes`` with ghost velocities
(``comm_modify vel yes``); ``fix nve/sphere`` integrates (velocity Verlet).
"""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from _lammps_env import mpiexec
from granmix.campaign.bench import ShearLE

HERE = Path(__file__).resolve().parent
WORKER = HERE / "_lammps_worker.py"


def pair_style(problem: ShearLE) -> str:
    """``pair_style gran/hooke/history Kn Kt gamma_n gamma_t xmu dampflag`` of the problem."""
    ms = problem.effective_mass
    return (f"pair_style gran/hooke/history {problem.k_n!r} {problem.k_t!r} "
            f"{problem.eta_n / ms!r} {problem.eta_t / ms!r} {problem.friction!r} 1")


def base_commands(problem: ShearLE, data_file: str | os.PathLike, *, skin: float,
                  newton: str = "off") -> list[str]:
    """Read ``data_file`` and set up the sheared run (no ``run`` yet)."""
    return [
        "units si", "atom_style sphere", "atom_modify map array", "boundary p p p",
        f"newton {newton}", "comm_modify vel yes",
        f"read_data {os.fspath(data_file)}",
        pair_style(problem), "pair_coeff * *",
        f"neighbor {skin!r} bin", "neigh_modify delay 0 every 1 check yes",
        f"timestep {problem.dt!r}",
        "fix integrate all nve/sphere",
        f"fix shear all deform 1 xy erate {problem.shear_rate!r} remap v flip yes",
        "compute ncontact all contact/atom", "compute zsum all reduce sum c_ncontact",
        "variable Z equal c_zsum/atoms", "variable xy equal xy",
        "thermo_style custom step c_zsum", "thermo 1000000000", "thermo_modify norm no",
    ]


def run_job(commands: list[str], runs: list[dict], *, ranks: int = 1, omp_threads: int = 0,
            report: tuple[str, ...] = ("Z",), after: list[str] = (), timeout: float = 3600.0
            ) -> dict:
    """Run one LAMMPS job in a subprocess on ``ranks`` MPI ranks; returns the worker's result
    plus ``breakdown`` (the %total of Pair, Neigh, Comm, Modify, ... of the last run)."""
    exe = mpiexec()
    with tempfile.TemporaryDirectory(prefix="granmix-lmp-") as tmp:
        tmp = Path(tmp)
        cmdargs = ["-sf", "omp", "-pk", "omp", str(omp_threads)] if omp_threads else []
        job = {"commands": commands, "runs": runs, "report": list(report), "after": list(after),
               "cmdargs": cmdargs, "log": str(tmp / "log.lammps"), "result": str(tmp / "r.json")}
        (tmp / "job.json").write_text(json.dumps(job))
        argv = [sys.executable, os.fspath(WORKER), str(tmp / "job.json")]
        if ranks > 1 or exe is not None:
            argv = [exe, "-n", str(ranks)] + argv
        env = dict(os.environ, OMP_NUM_THREADS=str(max(omp_threads, 1)))
        proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout, env=env)
        log = (tmp / "log.lammps").read_text() if (tmp / "log.lammps").exists() else ""
        if proc.returncode != 0 or not (tmp / "r.json").exists():
            tail = "\n".join((proc.stderr + proc.stdout + log).splitlines()[-20:])
            raise RuntimeError(f"LAMMPS job failed (rc {proc.returncode}):\n{tail}")
        result = json.loads((tmp / "r.json").read_text())
    result["breakdown"] = parse_breakdown(log)
    result["loop_s"] = parse_loop_times(log)
    result["neighbor_builds"] = [int(m) for m in re.findall(r"^Neighbor list builds = (\d+)",
                                                             log, re.M)]
    return result


def parse_loop_times(log: str) -> list[tuple[float, int]]:
    """(T, steps) of each ``Loop time of T on P procs for S steps`` line, in order."""
    pattern = r"^Loop time of ([0-9.eE+-]+) on \d+ procs for (\d+) steps"
    return [(float(t), int(n)) for t, n in re.findall(pattern, log, re.M)]


def parse_breakdown(log: str) -> dict[str, float]:
    """%total per section of the last ``MPI task timing breakdown`` table in a LAMMPS log."""
    tables = log.split("MPI task timing breakdown:")
    if len(tables) < 2:
        return {}
    out = {}
    for line in tables[-1].splitlines()[3:12]:
        cols = [c.strip() for c in line.split("|")]
        if len(cols) == 6 and cols[0]:
            out[cols[0]] = float(cols[5])
    return out


def dense_state(problem: ShearLE, source: Path, target: Path, phi: float, *, ranks: int = 2,
                strain: float = 1.0, skin: float | None = None) -> dict:
    """Compress ``source`` affinely to ``phi`` (``change_box`` scale, tilt scaled too), shear it
    for ``strain`` at the problem's rate and write the state to ``target``."""
    from granmix.setup.lammps_data import read_lammps_data

    data = read_lammps_data(source)
    scale = float((data.volume_fraction / phi) ** (1.0 / 3.0))
    xy = float(data.tilt[0] * scale)
    skin = 0.05 * problem.diameter if skin is None else skin
    commands = base_commands(problem, source, skin=skin) + [
        f"change_box all x scale {scale!r} y scale {scale!r} z scale {scale!r} "
        f"xy final {xy!r} remap units box",
    ]
    steps = int(math.ceil(strain * problem.steps_per_strain))
    return run_job(commands, [{"label": "shear", "steps": steps}], ranks=ranks,
                   after=[f"write_data {os.fspath(target)} nocoeff"])


def small_state(problem: ShearLE, target: Path, n: int, *, seed: int = 12345, ranks: int = 1,
                phi_start: float = 0.20, compress_steps: int = 100_000, strain: float = 2.0
                ) -> dict:
    """A fresh shear-LE state of ``n`` grains: random (non-overlapping) grains at ``phi_start``,
    compressed isotropically (``fix deform ... final``, remap x) to the problem's phi in
    ``compress_steps``, given a linear shear profile, then sheared ``strain`` strain units."""
    d = problem.diameter
    solid = n * math.pi * d**3 / 6.0
    l0 = (solid / phi_start) ** (1.0 / 3.0)
    l1 = (solid / problem.phi) ** (1.0 / 3.0)
    v = 0.5 * problem.shear_rate * l1
    skin = 0.05 * d
    commands = [
        "units si", "atom_style sphere", "atom_modify map array", "boundary p p p",
        "newton off", "comm_modify vel yes",
        f"region cell prism 0 {l0!r} 0 {l0!r} 0 {l0!r} 0 0 0 units box", "create_box 1 cell",
        f"create_atoms 1 random {n} {seed} NULL overlap {1.001 * d!r} maxtry 10000",
        f"set type 1 diameter {d!r}", f"set type 1 density {problem.density!r}",
        pair_style(problem), "pair_coeff * *",
        f"neighbor {skin!r} bin", "neigh_modify delay 0 every 1 check yes",
        f"timestep {problem.dt!r}", "fix integrate all nve/sphere",
        f"fix squeeze all deform 1 x final 0 {l1!r} y final 0 {l1!r} z final 0 {l1!r} remap x",
        f"run {compress_steps}", "unfix squeeze",
        f"velocity all ramp vx {-v!r} {v!r} y 0 {l1!r} units box",
        f"fix shear all deform 1 xy erate {problem.shear_rate!r} remap v flip yes",
        "compute ncontact all contact/atom", "compute zsum all reduce sum c_ncontact",
        "variable Z equal c_zsum/atoms",
        "thermo_style custom step c_zsum", "thermo 1000000000",
    ]
    steps = int(math.ceil(strain * problem.steps_per_strain))
    return run_job(commands, [{"label": "shear", "steps": steps}], ranks=ranks,
                   after=[f"write_data {os.fspath(target)} nocoeff"])
