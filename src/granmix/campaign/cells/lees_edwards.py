"""The Lees-Edwards bulk cell at constant pressure (docs/cells.md#lees-edwards, the wall-free
alternative): homogeneous simple shear of a fully periodic box whose height a
:class:`granmix.engine.BoxServo` rescales affinely to hold sigma_yy = P.

It measures bulk rheology without wall layers and with fewer grains. The "gap" of the protocol
is the box height Ly, the drive V the velocity jump across it (gammadot = V / Ly), so the target
inertial number gives the same V as in the wall cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granmix.campaign.cells.base import NumbaCell, new_simulation
from granmix.config.run import RunConfig
from granmix.core.errors import InputError
from granmix.engine import Boundary, BoxServo, Simulation, State
from granmix.materials import Mixture
from granmix.setup import LeesEdwardsCell

SERVO_SAMPLES_PER_CHUNK = 50  # sigma_yy read this many times per chunk for its chunk mean


@dataclass
class BulkCell(NumbaCell):
    """The built Lees-Edwards system, a protocol driver (stresses of the box servo)."""

    surface = "box"
    simulation: Simulation
    mixture: Mixture
    cfg: RunConfig

    area: float = 0.0  # no plates

    def gap(self) -> float:
        """Box height Ly [m]."""
        return float(self.simulation.boundary.lengths[1])

    def set_drive(self, V: float) -> None:
        """Velocity jump V across the box height: gammadot = V / Ly [1/s]."""
        self.simulation.boundary.shear_rate = V / self.gap()

    def start_shear(self) -> None:
        """Nothing to rebuild: the box servo runs through compaction and shear."""

    def restore_simulation(self, data: dict, phase: str, threads: int) -> Simulation:
        """Continue from ``Simulation.export_state()`` output (a checkpoint; the box servo's
        state is in its boundary parameters); bit-identical for the same ``threads``."""
        sim = self.simulation
        self.simulation = Simulation.from_state(
            data, sim.boundary, sim.law, threads=threads,
            max_overlap_fraction=self.cfg.engine.max_overlap_fraction,
            box_servo=BoxServo(pressure=self.cfg.state.pressure))
        return self.simulation

    # A chunk in parts (checkpoints inside long chunks): begin, advance(k) by segment(n)
    # steps at most, end. Parts are whole multiples of the sampling interval, so sigma_yy is
    # read after the same steps as in one run(n) call; the readings so far are chunk_state().
    def begin_chunk(self, n_steps: int) -> None:
        self._samples: list[float] = []
        self._every = max(1, n_steps // SERVO_SAMPLES_PER_CHUNK)

    def segment(self, n_steps: int, at_most: int) -> int:
        every = max(1, n_steps // SERVO_SAMPLES_PER_CHUNK)
        return every * max(1, at_most // every)

    def advance(self, n_steps: int) -> None:
        self.simulation.run(n_steps, callback=lambda s: self._samples.append(s.sigma_yy),
                            every=self._every)

    def end_chunk(self) -> dict:
        """The chunk mean of the servo's measured sigma_yy [Pa]."""
        return {"normal_stress": float(np.mean(self._samples))}

    def chunk_state(self) -> dict:
        return {"samples": list(self._samples)}

    def load_chunk_state(self, n_steps: int, state: dict) -> None:
        """Continue a chunk begun before a checkpoint with its sigma_yy readings so far."""
        self.begin_chunk(n_steps)
        self._samples = [float(x) for x in state["samples"]]

    def steady_series(self, stress: dict) -> dict:
        """Besides the box height: the grains' velocity fluctuation about the affine profile."""
        sim = self.simulation
        y = sim.x[:, 1] - sim.boundary.lo[1] - 0.5 * self.gap()
        dvx = sim.v[:, 0] - sim.boundary.shear_rate * y
        return {"fluctuation": float(np.mean(dvx**2 + sim.v[:, 1] ** 2 + sim.v[:, 2] ** 2))}

    def snapshot_frame(self, frame):
        return frame

    def snapshot_attrs(self, cfg: RunConfig) -> dict:
        return {"D43": self.D43, "rho_s": self.rho_s, "geometry": "lees_edwards",
                "gravity": [0.0, 0.0, 0.0], "config": cfg.resolved(),
                "pressure": cfg.state.pressure, "k_n": self.simulation.law.k_n}


def build_bulk_cell(cfg: RunConfig, *, threads: int | None = None) -> BulkCell:
    """A loose periodic box of the mixture under the constant-pressure Lees-Edwards servo.

    The box is ``length_x x bed_height x length_z`` D43 once compacted (``bed_height`` is its
    expected height Ly).
    """
    if cfg.state.top_speed is not None:
        raise InputError("state.top_speed", cfg.state.top_speed,
                         "not used by a Lees-Edwards cell: give state.inertial_number")
    mixture = cfg.mixture.to_mixture()
    c = cfg.cell
    D = mixture.D43
    initial = LeesEdwardsCell(mixture, Lx=c.length_x * D, Ly=c.bed_height * D,
                              Lz=c.length_z * D, phi_loose=c.initial_solid_fraction,
                              seed=cfg.seed).build()
    state = State.from_arrays(initial.position, initial.radius, mass=initial.mass,
                              phase=initial.phase, ids=initial.id)
    boundary = Boundary(initial.box.lo, initial.box.hi, y="lees_edwards")
    sim = new_simulation(cfg, mixture, state, boundary, threads=threads,
                         box_servo=BoxServo(pressure=cfg.state.pressure))
    return BulkCell(sim, mixture, cfg)
