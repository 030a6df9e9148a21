"""The protocol of a Lees-Edwards bulk run, driven inside LAMMPS (every MPI rank runs this).

``[mpiexec -n R] python -m granmix.campaign.lammps_backend.protocol job.json``

(A job with ``"cell": "plane_shear"`` runs :mod:`granmix.campaign.lammps_backend.plane` instead.)

The same phases as :mod:`granmix.campaign.experiment` (compaction under P with the shear off,
a linear ramp of the shear rate, the transient until steady, sampling); every rank executes the
same commands and reads the same global values, so all ranks take the same decisions. Rank 0
writes the result JSON; snapshots are ``write_dump`` text files the parent process converts.

Constant pressure. ``fix deform/pressure`` with ``remap v`` is broken in the PyPI build
(LAMMPS 22 Jul 2025: the y rate is read in the wrong units and the box blows up), so the driver
closes the loop itself, in short segments of ``segment_steps`` steps: during a segment one
``fix deform 1 y vel Vy xy erate gammadot remap v`` (``remap x`` while unsheared, i.e. affine
compaction) moves the box height at the constant speed
Vy = Ly d ln Ly / dt asked for by the previous segment's mean sigma_yy, through the same
Berendsen law as granmix's :class:`granmix.engine.BoxServo`:
``d ln Ly / dt = (sigma_yy - P) / (modulus tau)`` with ``modulus = 10 P`` and ``tau = 50 t_c``.
(Rescaling the box affinely between fixed-volume segments, ``change_box ... remap``, was tried
first: the jumps in the overlaps biased the snapshots' sigma_yy by +25 % at kappa = 1e4.)
"""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

from granmix.campaign.lammps_backend.env import preload_mpi
from granmix.campaign.lammps_backend.script import PAIR_ATOMS, PAIR_LOCAL, STRESS_SUM

STEADY_CHUNKS = 10  # as granmix.campaign.experiment
COMPACTION_CHUNKS = 20
RAMP_CHUNKS = 10
MAX_LOG_SCALE = 0.01  # at most 1 % height change per segment (a loose gas compacts smoothly)
ATOM_COLUMNS = "id type radius mass x y z vx vy vz omegax omegay omegaz"


class BulkDriver:
    """LAMMPS handle plus the protocol state; ``job`` is the JSON written by run.py."""

    def __init__(self, lmp, job: dict):
        self.lmp, self.job = lmp, job
        self.P = job["pressure"]
        self.dt = job["dt"]
        self.seg = int(job["segment_steps"])
        # d ln Ly / dt = gain (sigma_yy - P), as granmix.engine.BoxServo
        self.gain = 1.0 / (job["servo_modulus"] * job["servo_time"])
        self.height_rate = 0.0  # [1/s]
        self._deforming = False
        self.rate = 0.0  # gammadot [1/s]
        self.strain = 0.0
        self.stress_log: list[float] = []  # segment means of sigma_yy [Pa]
        self.steps = 0
        every = max(1, self.seg // 10)
        lmp.command(f"fix granmix_avg all ave/time {every} {self.seg // every} {self.seg} "
                    f"c_{STRESS_SUM}[1] c_{STRESS_SUM}[2]")

    # -------------------------------------------------------------- box and stress
    def box(self) -> dict:
        lo, hi, xy, _, _, _, _ = self.lmp.extract_box()
        return {"lo": list(lo), "hi": list(hi), "xy": float(xy)}

    def gap(self) -> float:
        b = self.box()
        return b["hi"][1] - b["lo"][1]

    def volume(self) -> float:
        b = self.box()
        return math.prod(h - lo for lo, h in zip(b["lo"], b["hi"], strict=True))

    def segment(self) -> tuple[float, float]:
        """Run one segment with the box height changing at the rate the last segment's mean
        sigma_yy asks for; returns this segment's mean (sigma_yy, sigma_xy) [Pa] (compression
        positive: sigma = -P of LAMMPS)."""
        ly = self.gap()
        self._deform(ly * self.height_rate)
        self.lmp.command(f"run {self.seg} post no")
        self.steps += self.seg
        vol = self.volume()
        syy = -self.lmp.extract_fix("granmix_avg", 0, 1, 0) / vol
        sxy = -self.lmp.extract_fix("granmix_avg", 0, 1, 1) / vol
        self.stress_log.append(syy)
        limit = MAX_LOG_SCALE / (self.seg * self.dt)
        self.height_rate = max(-limit, min(limit, self.gain * (syy - self.P)))
        self.strain += self.rate * self.seg * self.dt
        return syy, sxy

    def _deform(self, height_velocity: float) -> None:
        """One fix deform for both motions: y at ``height_velocity`` [m/s], xy at the shear
        rate. Sheared: ``remap v`` (Lees-Edwards: a grain crossing y gets the image's
        velocity; the height change enters through the y boundary). Unsheared (compaction):
        ``remap x``, the affine rescaling of the numba engine's servo (through the boundary
        alone, a large loose box would compact as under a piston, densest at y = ylo)."""
        if self._deforming:
            self.lmp.command("unfix granmix_deform")
        motion = f"xy erate {self.rate!r} remap v flip yes" if self.rate > 0 else "remap x"
        self.lmp.command(f"fix granmix_deform all deform 1 y vel {height_velocity!r} {motion}")
        self._deforming = True

    def chunk(self, n_steps: int) -> dict:
        """About n_steps (whole segments); chunk means of sigma_yy and sigma_xy [Pa]."""
        n = max(1, round(n_steps / self.seg))
        values = [self.segment() for _ in range(n)]
        return {"normal_stress": sum(v[0] for v in values) / n,
                "shear_stress": sum(v[1] for v in values) / n}

    def set_rate(self, rate: float) -> None:
        """Lees-Edwards shear at gammadot = rate [1/s] from the next segment on."""
        self.rate = rate

    def fluctuation(self) -> float:
        """Mean squared velocity about the affine profile (zero at mid-height) [m^2/s^2]."""
        self.lmp.command(f"variable granmix_gd equal {self.rate!r}")
        self.lmp.command("variable granmix_fl atom "
                         "(vx-v_granmix_gd*(y-ylo-0.5*ly))^2+vy^2+vz^2")
        self.lmp.command("compute granmix_fla all reduce ave v_granmix_fl")
        value = self.lmp.extract_compute("granmix_fla", 0, 0)
        self.lmp.command("uncompute granmix_fla")
        return float(value)

    def contact_number(self) -> float:
        """Mean contacts per grain (thermo evaluates it on the last step of every run)."""
        return float(self.lmp.extract_variable("granmix_Z"))

    def steps_for_strain(self, strain: float) -> int:
        return max(1, round(strain / (self.rate * self.dt)))

    def snapshot(self, folder: Path, k: int) -> dict:
        write_snapshot_dumps(self.lmp, folder, k)
        return {"time": self.lmp.get_thermo("time"), **self.box(),
                "shear_velocity": self.rate * self.gap()}


def write_snapshot_dumps(lmp, folder: Path, k: int) -> None:
    """Snapshot ``k`` as text dumps (both cells): atoms sorted by id, and the touching pairs
    with their atom ids, in full precision; dumps.py reads them."""
    lmp.command(f"write_dump all custom {folder}/atoms.{k}.txt {ATOM_COLUMNS} "
                "modify sort id format float %.17g")
    lmp.command(f"write_dump all local {folder}/pairs.{k}.txt c_{PAIR_ATOMS}[1] "
                f"c_{PAIR_ATOMS}[2] c_{PAIR_LOCAL}[*] modify format float %.17g")


def steady(history: list[dict], rel_tol: float) -> bool:
    """granmix's criterion on the last STEADY_CHUNKS chunks (see granmix.campaign.experiment):
    every series but the gap within rel_tol (bulk cell: the velocity fluctuation; plane cell:
    the plate's shear stress and the bed velocity), the gap ten times tighter."""
    import numpy as np

    from granmix.rheology.steady_state import steady_start

    if len(history) < STEADY_CHUNKS:
        return False
    last = history[-STEADY_CHUNKS:]
    series = {k: np.array([h[k] for h in last]) for k in last[0]}
    gap = {"gap": series.pop("gap")}
    return (steady_start(series, STEADY_CHUNKS, rel_tol) is not None
            and steady_start(gap, STEADY_CHUNKS, rel_tol / 10) is not None)


def run_protocol(driver: BulkDriver, job: dict) -> dict:
    """Compaction, ramp, transient, sampling; returns what run.py writes into run.json."""
    p = job["protocol"]
    folder = Path(job["dump_folder"])
    compaction = max(1, round(p["compaction_time"] * job["t_p"] / driver.dt))
    for _ in range(COMPACTION_CHUNKS):
        driver.chunk(compaction // COMPACTION_CHUNKS)
    gap = driver.gap()
    V = job["inertial_number"] * gap * math.sqrt(driver.P / job["rho_s"]) / job["D43"]
    driver.strain = 0.0
    for k in range(1, RAMP_CHUNKS + 1):
        driver.set_rate(V * k / RAMP_CHUNKS / driver.gap())
        if p["ramp_strain"] > 0:
            driver.chunk(driver.steps_for_strain(p["ramp_strain"] / RAMP_CHUNKS))
    history, start, is_steady = [], driver.strain, False
    while driver.strain - start < p["max_transient_strain"]:
        driver.chunk(driver.steps_for_strain(p["steady_window_strain"] / STEADY_CHUNKS))
        history.append({"gap": driver.gap(), "fluctuation": driver.fluctuation()})
        if steady(history, p["steady_rel_tol"]):
            is_steady = True
            break
    steady_strain, steady_time = driver.strain, driver.lmp.get_thermo("time")
    s = job["sampling"]
    every = (driver.steps_for_strain(s["interval_strain"]) if s["interval_strain"] is not None
             else max(1, round(s["interval_time"] / driver.dt)))
    every = max(1, round(every / driver.seg)) * driver.seg
    window = (driver.steps_for_strain(s["window_strain"]) if s["window_strain"] is not None
              else max(1, round(s["window_time"] / driver.dt)))
    n_snap = max(2, round(window / every))
    frames = [driver.snapshot(folder, 0)]
    stresses, steps0, wall0 = [], driver.steps, time.perf_counter()
    for k in range(1, n_snap):
        stresses.append(driver.chunk(every))
        frames.append(driver.snapshot(folder, k))
    wall = time.perf_counter() - wall0
    normal = sum(x["normal_stress"] for x in stresses) / len(stresses)
    return {
        "steady": is_steady, "steady_strain": steady_strain, "steady_time": steady_time,
        "top_speed": V, "gap": driver.gap(), "shear_rate": driver.rate,
        "n_snapshots": n_snap, "frames": frames, "plate_normal_stress": normal,
        "pressure_error": abs(normal - driver.P) / driver.P,
        "box_friction": -sum(x["shear_stress"] for x in stresses) / len(stresses) / normal,
        "sampling_strain": (n_snap - 1) * every * driver.dt * driver.rate,
        "sampling_steps": driver.steps - steps0, "sampling_wall": wall,
        "mean_contact_number": driver.contact_number(), "stress_log": driver.stress_log,
        "segment_steps": driver.seg, "total_steps": driver.steps,
    }


def main(job_path: str) -> None:
    job = json.loads(Path(job_path).read_text())
    preload_mpi()
    import lammps

    lmp = lammps.lammps(cmdargs=["-screen", "none", "-nocite", "-log", job["log"]])
    try:
        lmp.commands_list(job["commands"])
        if job.get("cell") == "plane_shear":
            from granmix.campaign.lammps_backend.plane import PlaneDriver, run_plane_protocol

            out = run_plane_protocol(PlaneDriver(lmp, job), job)
        else:
            out = run_protocol(BulkDriver(lmp, job), job)
        out["ranks"] = lmp.extract_setting("world_size")
        out["lammps_version"] = lmp.version()
        rank = lmp.extract_setting("world_rank")
    finally:
        lmp.close()
    if rank == 0:
        Path(job["result"]).write_text(json.dumps(out))


if __name__ == "__main__":
    main(sys.argv[1])
