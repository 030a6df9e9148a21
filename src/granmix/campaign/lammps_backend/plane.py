"""The protocol of a plane-shear run, driven inside LAMMPS (every MPI rank runs this).

The same phases, chunk lengths and decisions as :class:`granmix.campaign.experiment.ShearRun`
on the plane-shear :class:`granmix.campaign.cell.Cell`: compaction under P with the shear off
(``COMPACTION_CHUNKS`` chunks), the servo's damping divided by ten and the tangential springs
restarted from zero at the start of shear (as ``Cell.start_shear``), a linear ramp of the top
plate's x velocity in ``RAMP_CHUNKS`` chunks, the transient until the plate's shear stress and
the bed's mean x velocity stop drifting and the gap ten times tighter, sampling. The servo runs
inside LAMMPS on every step (script.py: ``fix rigid`` + ``addforce`` + ``viscous``); Python only
changes the drive between chunks. A chunk's stresses are the means over its steps of the contact
force on the top plate (``fix ave/time`` every step, ``ave running``), as granmix's
``group_mean_force``; LAMMPS' ``fix ave/time`` also takes the sample of the run's set-up (the
chunk's first state, forces re-evaluated): n + 1 samples for n steps, where granmix takes n
(measured; a 1 / n weight, n >= several hundred steps per chunk).
The tangential springs restart from zero by ``pair_style none`` and the pair lines again
(measured: the mean tangential force of a compacted bed drops from 1.4e-2 N to 2e-4 N, the
dashpot alone).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

from granmix.campaign.lammps_backend.protocol import (
    COMPACTION_CHUNKS,
    RAMP_CHUNKS,
    STEADY_CHUNKS,
    steady,
    write_snapshot_dumps,
)
from granmix.campaign.lammps_backend.script import (
    FREEZE,
    SERVO_DAMPER,
    TOP,
    TOP_FORCE,
)

_MEAN = "granmix_topmean"


class PlaneDriver:
    """LAMMPS handle plus the protocol state; ``job`` is the JSON written by run.py."""

    def __init__(self, lmp, job: dict):
        self.lmp, self.job = lmp, job
        self.P, self.dt, self.area = job["pressure"], job["dt"], job["area"]
        self.V = 0.0
        self.steps = 0
        lmp.command("run 0 post no")  # computes are current from here on
        self.gap = self.face_gap()

    def scalar(self, compute: str, index: int | None = None) -> float:
        if index is None:
            return float(self.lmp.extract_compute(compute, 0, 0))
        return float(self.lmp.extract_compute(compute, 0, 1)[index])

    def face_gap(self) -> float:
        """Distance between the plates' flow-facing layers [m] (unweighted means, as granmix)."""
        return self.scalar("granmix_topy") - self.scalar("granmix_boty")

    def run(self, n_steps: int) -> dict:
        """Run n_steps; the means over them of the top plate's normal and shear stress [Pa]."""
        self.lmp.command(f"fix {_MEAN} all ave/time 1 1 1 c_{TOP_FORCE}[1] c_{TOP_FORCE}[2] "
                         "ave running")
        self.lmp.command(f"run {n_steps} post no")
        fx = self.lmp.extract_fix(_MEAN, 0, 1, 0)
        fy = self.lmp.extract_fix(_MEAN, 0, 1, 1)
        self.lmp.command(f"unfix {_MEAN}")
        self.steps += n_steps
        return {"normal_stress": fy / self.area, "shear_stress": abs(fx) / self.area}

    def chunk(self, n_steps: int, strain: list) -> dict:
        """One protocol chunk (granmix's ShearRun._chunk): run, update the gap, add the strain
        V / gap * n dt to ``strain[0]``."""
        stress = self.run(n_steps)
        self.gap = self.face_gap()
        strain[0] += self.shear_rate() * n_steps * self.dt
        return stress

    def shear_rate(self) -> float:
        return self.V / self.gap if self.gap > 0 else 0.0

    def steps_for_time(self, t: float) -> int:
        return max(1, int(round(t / self.dt)))

    def steps_for_strain(self, strain: float) -> int:
        return self.steps_for_time(strain / self.shear_rate())

    def set_drive(self, V: float) -> None:
        """Top-plate x velocity [m/s] (fix rigid takes the body's velocity from its atoms at
        the next run's set-up)."""
        self.V = V
        self.lmp.command(f"velocity {TOP} set {V!r} NULL NULL")

    def start_shear(self) -> None:
        """Servo damping / 10; tangential springs from zero (pair style rebuilt, its history
        fix with it), as granmix's Cell.start_shear."""
        self.lmp.command(f"unfix {SERVO_DAMPER}")
        self.lmp.command(f"fix {SERVO_DAMPER} {TOP} viscous "
                         f"{self.job['damping_shear'] / self.job['n_top']!r}")
        self.lmp.commands_list(["pair_style none", *self.job["pair_lines"]])

    def bed_velocity(self) -> float:
        return self.scalar("granmix_bedvx")

    def contact_number(self) -> float:
        return float(self.lmp.extract_variable("granmix_Z"))

    def snapshot(self, folder: Path, k: int) -> dict:
        write_snapshot_dumps(self.lmp, folder, k)
        top = [self.scalar(TOP_FORCE, a) for a in range(3)]
        bottom = [float(self.lmp.extract_fix(FREEZE, 0, 1, a)) for a in range(3)]
        velocity = [self.scalar("granmix_topv", a) for a in range(3)]
        return {"time": self.lmp.get_thermo("time"), "top_force": top, "bottom_force": bottom,
                "top_velocity": velocity}


def run_plane_protocol(driver: PlaneDriver, job: dict) -> dict:
    """Compaction, ramp, transient, sampling; returns what run.py writes into run.json."""
    p, s = job["protocol"], job["sampling"]
    folder = Path(job["dump_folder"])
    strain = [0.0]
    total = driver.steps_for_time(p["compaction_time"] * job["t_p"])
    for _ in range(COMPACTION_CHUNKS):
        driver.chunk(max(1, total // COMPACTION_CHUNKS), strain)
    driver.start_shear()
    V = job["top_speed"]
    if V is None:
        V = job["inertial_number"] * driver.gap * math.sqrt(driver.P / job["rho_s"]) / job["D43"]
    strain = [0.0]
    for k in range(1, RAMP_CHUNKS + 1):
        driver.set_drive(V * k / RAMP_CHUNKS)
        if p["ramp_strain"] > 0:
            driver.chunk(driver.steps_for_strain(p["ramp_strain"] / RAMP_CHUNKS), strain)
    history, start, is_steady = [], strain[0], False
    while strain[0] - start < p["max_transient_strain"]:
        stress = driver.chunk(driver.steps_for_strain(p["steady_window_strain"] / STEADY_CHUNKS),
                              strain)
        history.append({"gap": driver.gap, "shear_stress": stress["shear_stress"],
                        "bed_velocity": driver.bed_velocity()})
        if steady(history, p["steady_rel_tol"]):
            is_steady = True
            break
    steady_strain, steady_time = strain[0], driver.lmp.get_thermo("time")
    every = (driver.steps_for_strain(s["interval_strain"]) if s["interval_strain"] is not None
             else driver.steps_for_time(s["interval_time"]))
    window = (driver.steps_for_strain(s["window_strain"]) if s["window_strain"] is not None
              else driver.steps_for_time(s["window_time"]))
    n_snap = max(2, int(round(window / every)))
    frames = [driver.snapshot(folder, 0)]
    stresses, steps0, wall0 = [], driver.steps, time.perf_counter()
    for k in range(1, n_snap):
        stresses.append(driver.chunk(every, strain))
        frames.append(driver.snapshot(folder, k))
    wall = time.perf_counter() - wall0
    normal = sum(x["normal_stress"] for x in stresses) / len(stresses)
    shear = sum(x["shear_stress"] for x in stresses) / len(stresses)
    return {
        "steady": is_steady, "steady_strain": steady_strain, "steady_time": steady_time,
        "top_speed": V, "gap": driver.gap, "n_snapshots": n_snap, "frames": frames,
        "plate_normal_stress": normal, "pressure_error": abs(normal - driver.P) / driver.P,
        "plate_friction": shear / normal if normal else None,
        "sampling_strain": (n_snap - 1) * every * driver.dt * driver.shear_rate(),
        "sampling_steps": driver.steps - steps0, "sampling_wall": wall,
        "mean_contact_number": driver.contact_number(), "chunk_stresses": stresses,
        "total_steps": driver.steps,
    }
