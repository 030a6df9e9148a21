"""The plane-shear cell inside LAMMPS, as a protocol driver (every MPI rank runs it).

The servo runs inside LAMMPS on every step (script.py: ``fix rigid`` + ``addforce`` +
``viscous``); the driver only changes the drive between chunks. At the start of shear the
servo's damping is divided by ten and the tangential springs restart from zero, as the numba
cell does (``pair_style none`` and the pair lines again; measured: the mean tangential force of
a compacted bed drops from 1.4e-2 N to 2e-4 N, the dashpot alone). A chunk's stresses are the
means over its steps of the contact force on the top plate (``fix ave/time`` every step,
``ave running``), as granmix's ``group_mean_force``; LAMMPS' ``fix ave/time`` also takes the
sample of the run's set-up (the chunk's first state, forces re-evaluated): n + 1 samples for n
steps, where granmix takes n (measured; a 1 / n weight, n >= several hundred steps per chunk).
"""

from __future__ import annotations

from pathlib import Path

from granmix.campaign.backends.lammps.script import (
    FREEZE,
    SERVO_DAMPER,
    TOP,
    TOP_FORCE,
    write_snapshot_dumps,
)
from granmix.protocol import ENGINES

_MEAN = "granmix_topmean"


class PlaneDriver:
    """LAMMPS handle of a plane-shear cell; ``job`` is the JSON written by run.py."""

    capabilities = ENGINES["lammps"]
    surface = "plate"
    granularity = 1

    def __init__(self, lmp, job: dict):
        self.lmp, self.job = lmp, job
        self.dt, self.area = job["dt"], job["area"]
        self.folder = Path(job["dump_folder"])
        self.steps = 0
        self.frames: list[dict] = []
        lmp.command("run 0 post no")  # computes are current from here on

    def scalar(self, compute: str, index: int | None = None) -> float:
        if index is None:
            return float(self.lmp.extract_compute(compute, 0, 0))
        return float(self.lmp.extract_compute(compute, 0, 1)[index])

    def gap(self) -> float:
        """Distance between the plates' flow-facing layers [m] (unweighted means, as granmix)."""
        return self.scalar("granmix_topy") - self.scalar("granmix_boty")

    def set_drive(self, V: float) -> None:
        """Top-plate x velocity [m/s] (fix rigid takes the body's velocity from its atoms at
        the next run's set-up)."""
        self.lmp.command(f"velocity {TOP} set {V!r} NULL NULL")

    def start_shear(self) -> None:
        """Servo damping / 10; tangential springs from zero (pair style rebuilt, its history
        fix with it)."""
        self.lmp.command(f"unfix {SERVO_DAMPER}")
        self.lmp.command(f"fix {SERVO_DAMPER} {TOP} viscous "
                         f"{self.job['damping_shear'] / self.job['n_top']!r}")
        self.lmp.commands_list(["pair_style none", *self.job["pair_lines"]])

    def segment(self, n_steps: int, at_most: int) -> int:
        return n_steps  # no checkpoints: a chunk in one run

    def begin_chunk(self, n_steps: int) -> None:
        self.lmp.command(f"fix {_MEAN} all ave/time 1 1 1 c_{TOP_FORCE}[1] c_{TOP_FORCE}[2] "
                         "ave running")

    def advance(self, n_steps: int) -> None:
        self.lmp.command(f"run {n_steps} post no")
        self.steps += n_steps

    def end_chunk(self) -> dict:
        """The means over the chunk of the top plate's normal and shear stress [Pa]."""
        fx = self.lmp.extract_fix(_MEAN, 0, 1, 0)
        fy = self.lmp.extract_fix(_MEAN, 0, 1, 1)
        self.lmp.command(f"unfix {_MEAN}")
        return {"normal_stress": fy / self.area, "shear_stress": abs(fx) / self.area}

    def steady_series(self, stress: dict) -> dict:
        """Besides the gap: the plate's shear stress and the bed's mean x velocity."""
        return {"shear_stress": stress["shear_stress"],
                "bed_velocity": self.scalar("granmix_bedvx")}

    def snapshot(self, index: int) -> None:
        write_snapshot_dumps(self.lmp, self.folder, index)
        top = [self.scalar(TOP_FORCE, a) for a in range(3)]
        bottom = [float(self.lmp.extract_fix(FREEZE, 0, 1, a)) for a in range(3)]
        velocity = [self.scalar("granmix_topv", a) for a in range(3)]
        self.frames.append({"time": self.time(), "top_force": top, "bottom_force": bottom,
                            "top_velocity": velocity})

    def time(self) -> float:
        return float(self.lmp.get_thermo("time"))

    def contact_number(self) -> float:
        return float(self.lmp.extract_variable("granmix_Z"))

    def engine_info(self) -> dict:
        """What run.json's ``engine`` section says of this driver."""
        return {"pair_style": "granular", "total_steps": self.steps,
                "top_plate": "fix rigid single + addforce + viscous"}
