"""The Lees-Edwards box inside LAMMPS, as a protocol driver (every MPI rank runs it).

Every rank executes the same commands and reads the same global values, so all ranks take the
same decisions.

Constant pressure. ``fix deform/pressure`` with ``remap v`` is broken in the PyPI build
(LAMMPS 22 Jul 2025: the y rate is read in the wrong units and the box blows up), so the driver
closes the loop itself, in servo segments of ``segment_steps`` steps (the driver's
granularity): during a segment one ``fix deform 1 y vel Vy xy erate gammadot remap v``
(``remap x`` while unsheared, i.e. affine compaction) moves the box height at the constant
speed Vy = Ly d ln Ly / dt asked for by the previous segment's mean sigma_yy, through the
Berendsen law of granmix's :class:`granmix.engine.BoxServo`:
``d ln Ly / dt = (sigma_yy - P) / (modulus tau)`` with ``modulus = 10 P`` and ``tau = 50 t_c``.
(Rescaling the box affinely between fixed-volume segments, ``change_box ... remap``, was tried
first: the jumps in the overlaps biased the snapshots' sigma_yy by +25 % at kappa = 1e4.)
"""

from __future__ import annotations

import math
from pathlib import Path

from granmix.campaign.backends.lammps.script import STRESS_SUM, write_snapshot_dumps
from granmix.protocol import ENGINES

MAX_LOG_SCALE = 0.01  # at most 1 % height change per segment (a loose gas compacts smoothly)
STRESS_TAIL = 200  # servo segments of sigma_yy kept in run.json's engine section


class BulkDriver:
    """LAMMPS handle plus the servo state; ``job`` is the JSON written by run.py."""

    capabilities = ENGINES["lammps"]
    surface = "box"

    def __init__(self, lmp, job: dict):
        self.lmp, self.job = lmp, job
        self.P = job["protocol"]["pressure"]
        self.dt = job["dt"]
        self.seg = self.granularity = int(job["segment_steps"])
        self.gain = job["servo_gain"]  # d ln Ly / dt = gain (sigma_yy - P) [1/(Pa s)]
        self.folder = Path(job["dump_folder"])
        self.height_rate = 0.0  # [1/s]
        self._deforming = False
        self.rate = 0.0  # gammadot [1/s]
        self.stress_log: list[float] = []  # segment means of sigma_yy [Pa]
        self.steps = 0
        self.frames: list[dict] = []
        self._values: list[float] = []
        every = max(1, self.seg // 10)
        lmp.command(f"fix granmix_avg all ave/time {every} {self.seg // every} {self.seg} "
                    f"c_{STRESS_SUM}[1] c_{STRESS_SUM}[2]")

    # -------------------------------------------------------------- box and stress
    def box(self) -> dict:
        lo, hi, xy, _, _, _, _ = self.lmp.extract_box()
        return {"lo": list(lo), "hi": list(hi), "xy": float(xy)}

    def gap(self) -> float:
        """Box height Ly [m]."""
        b = self.box()
        return b["hi"][1] - b["lo"][1]

    def volume(self) -> float:
        b = self.box()
        return math.prod(h - lo for lo, h in zip(b["lo"], b["hi"], strict=True))

    def _segment(self) -> float:
        """Run one servo segment with the box height changing at the rate the last segment's
        mean sigma_yy asks for; returns this segment's mean sigma_yy [Pa] (compression
        positive: sigma = -P of LAMMPS)."""
        ly = self.gap()
        self._deform(ly * self.height_rate)
        self.lmp.command(f"run {self.seg} post no")
        self.steps += self.seg
        syy = -self.lmp.extract_fix("granmix_avg", 0, 1, 0) / self.volume()
        self.stress_log.append(syy)
        limit = MAX_LOG_SCALE / (self.seg * self.dt)
        self.height_rate = max(-limit, min(limit, self.gain * (syy - self.P)))
        return syy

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

    # -------------------------------------------------------------- the driver interface
    def set_drive(self, V: float) -> None:
        """Lees-Edwards shear at gammadot = V / Ly [1/s] from the next segment on."""
        self.rate = V / self.gap()

    def start_shear(self) -> None:
        """Nothing to switch: the servo runs through compaction and shear."""

    def segment(self, n_steps: int, at_most: int) -> int:
        return n_steps  # no checkpoints: a chunk in one piece

    def begin_chunk(self, n_steps: int) -> None:
        self._values = []

    def advance(self, n_steps: int) -> None:
        for _ in range(n_steps // self.seg):
            self._values.append(self._segment())

    def end_chunk(self) -> dict:
        """The chunk mean of the segments' sigma_yy [Pa]."""
        return {"normal_stress": sum(self._values) / len(self._values)}

    def steady_series(self, stress: dict) -> dict:
        """Besides the box height: the velocity fluctuation about the affine profile."""
        return {"fluctuation": self.fluctuation()}

    def fluctuation(self) -> float:
        """Mean squared velocity about the affine profile (zero at mid-height) [m^2/s^2]."""
        self.lmp.command(f"variable granmix_gd equal {self.rate!r}")
        self.lmp.command("variable granmix_fl atom "
                         "(vx-v_granmix_gd*(y-ylo-0.5*ly))^2+vy^2+vz^2")
        self.lmp.command("compute granmix_fla all reduce ave v_granmix_fl")
        value = self.lmp.extract_compute("granmix_fla", 0, 0)
        self.lmp.command("uncompute granmix_fla")
        return float(value)

    def snapshot(self, index: int) -> None:
        write_snapshot_dumps(self.lmp, self.folder, index)
        self.frames.append({"time": self.time(), **self.box(),
                            "shear_velocity": self.rate * self.gap()})

    def time(self) -> float:
        return float(self.lmp.get_thermo("time"))

    def contact_number(self) -> float:
        """Mean contacts per grain (thermo evaluates it on the last step of every run)."""
        return float(self.lmp.extract_variable("granmix_Z"))

    def engine_info(self) -> dict:
        """What run.json's ``engine`` section says of this driver."""
        return {"segment_steps": self.seg, "total_steps": self.steps,
                "servo_stress_tail": self.stress_log[-STRESS_TAIL:]}
