"""Build the engine system of a RunConfig: the plane-shear cell (docs/cells.md#plane-shear).

The geometry is :class:`granmix.setup.PlaneShearCell` (rough frozen-grain plates, a loose bed
sized so that the compacted bed is about ``bed_height`` thick); here it becomes an engine
Simulation: the bottom plate a fixed rigid group, the top plate a rigid group with the pressure
servo. Gravity: none, along -y, or tilted by the slope angle from -y towards +x.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from granmix.campaign.cells.base import NumbaCell, new_simulation
from granmix.config.run import RunConfig
from granmix.core.errors import InputError
from granmix.engine import Boundary, PressureServo, RigidGroup, Simulation, State
from granmix.materials import Mixture
from granmix.setup import PlaneShearCell
from granmix.setup.state import GROUP_BOTTOM_PLATE, GROUP_TOP_PLATE

APPROACH_SPEED_FACTOR = 0.5  # servo speed v_c = 0.5 sqrt(P / rho_s) (Cell.servo)
GROUP_BOTTOM, GROUP_TOP = 0, 1
# Disc area fraction of each plate layer: dense enough that no grain passes (holes are smaller
# than d_min), loose enough that random relaxation always converges in a small cell.
PLATE_COVERAGE = 0.75
SOFT_BED_MODULUS = 2.0  # -h dsigma_yy/dh / P of a sheared bed at I ~ 1 (see Cell.servo)
# The LAMMPS backend's shear servo (a plain damper, fix viscous): damping in shear / in
# compaction.
SHEAR_DAMPING_FRACTION = 0.1


def gravity_vector(cfg: RunConfig) -> np.ndarray:
    """g [m/s^2]: zero, (0, -g, 0), or tilted by the slope angle towards +x
    (docs/cells.md#gravity)."""
    c = cfg.cell
    if c.gravity == "none":
        return np.zeros(3)
    if c.gravity == "vertical":
        return np.array([0.0, -c.g, 0.0])
    theta = math.radians(c.slope_angle)
    return np.array([c.g * math.sin(theta), -c.g * math.cos(theta), 0.0])


@dataclass
class Cell(NumbaCell):
    """The built plane-shear system, a protocol driver (stresses on the top plate)."""

    surface = "plate"
    simulation: Simulation | None
    mixture: Mixture
    area: float
    bottom_face_ids: np.ndarray
    top_face_ids: np.ndarray
    gravity: np.ndarray
    cfg: RunConfig
    group_of_id: np.ndarray
    threads: int | None = None

    def servo(self, phase: str) -> PressureServo:
        """The top plate's pressure servo for a protocol phase.

        Compaction: the damped law with c = P A / v_c, so the plate approaches the loose bed at
        most at v_c = 0.5 sqrt(P / rho_s), with the plate's own mass. Shear: the "relative"
        law of :class:`granmix.engine.PressureServo` (docs/servo.md) with
        M = ``cell.servo_mass`` x the plate's grain mass, c = M / (``servo_damping_time`` t_p),
        the running mean over ``servo_filter_time`` t_p, and c_s the critical damping of the
        slow mode (mass M + c tau) on the softest bed expected, a collisional flow at I ~ 1
        of modulus B = -h dsigma_yy/dh = SOFT_BED_MODULUS P (phi(I) ~ phi_c - a I and
        P ~ (gammadot d / (phi_c - phi))^2 give B / P = 2 phi / (a I) ~ 2): c_s = 2 sqrt(K M_s)
        with K = B A / h, h the gap at the start of shear. Stiffer (denser) beds are then
        underdamped by the servo but damped by the grains' contacts.
        """
        P = self.cfg.state.pressure
        if phase == "compaction":
            v_c = APPROACH_SPEED_FACTOR * math.sqrt(P / self.mixture.rho_s)
            return PressureServo(pressure=P, area=self.area, direction=-1.0, mode="damped",
                                 damping=P * self.area / v_c)
        c = self.cfg.cell
        t_p = self.D43 * math.sqrt(self.rho_s / P)
        mass = c.servo_mass * float(self.simulation.mass[self.simulation.group == GROUP_TOP].sum())
        damping = mass / (c.servo_damping_time * t_p)
        filter_time = c.servo_filter_time * t_p
        # Critical damping of the plate's slow mode (mass M + c tau) on the softest bed, a
        # collisional flow at I ~ 1 of modulus B = 2 P over the gap h (docs/servo.md).
        stiffness = SOFT_BED_MODULUS * P * self.area / self.gap()
        slow = 2.0 * math.sqrt(stiffness * (mass + damping * filter_time))
        return PressureServo(pressure=P, area=self.area, direction=-1.0, mode="relative",
                             mass=mass, damping=damping, filter_time=filter_time,
                             slow_damping=slow)

    def make_simulation(self, state: State, boundary: Boundary, phase: str) -> Simulation:
        groups = [RigidGroup("bottom"), RigidGroup("top", servo=self.servo(phase))]
        return new_simulation(self.cfg, self.mixture, state, boundary, threads=self.threads,
                              gravity=self.gravity, groups=groups)

    def start_shear(self) -> Simulation:
        """Continue the compacted packing with the shear-phase servo.

        The system is rebuilt from the current positions, velocities and spins; tangential
        springs start again from zero (they are small in a packing at rest), a documented and
        deterministic break between compaction and shear.
        """
        f = self.simulation.frame()
        p = f.particles
        state = State(position=p.position, velocity=p.velocity, omega=p.omega,
                      radius=p.radius, mass=p.mass, phase=p.phase, frozen=p.frozen, id=p.id,
                      group=self.group_of_id[p.id])
        t = self.simulation.time
        self.simulation = self.make_simulation(state, self.simulation.boundary, "shear")
        self.simulation.time = t
        return self.simulation

    def restore_simulation(self, data: dict, phase: str, threads: int) -> Simulation:
        """Continue from ``Simulation.export_state()`` output (a checkpoint) with the servo of
        protocol ``phase``; bit-identical to the exported run for the same ``threads``."""
        sim = self.simulation
        groups = [RigidGroup("bottom"), RigidGroup("top", servo=self.servo(phase))]
        self.simulation = Simulation.from_state(
            data, sim.boundary, sim.law, gravity=self.gravity, threads=threads, groups=groups,
            max_overlap_fraction=self.cfg.engine.max_overlap_fraction)
        return self.simulation

    def _face_y(self, ids, all_ids, y) -> float:
        return float(y[np.isin(all_ids, ids)].mean())

    def gap(self) -> float:
        """Distance between the plates' flow-facing layers (centre planes) [m]."""
        s = self.simulation
        return (self._face_y(self.top_face_ids, s.id, s.x[:, 1])
                - self._face_y(self.bottom_face_ids, s.id, s.x[:, 1]))

    def bottom_face_y(self, frame) -> float:
        p = frame.particles
        return self._face_y(self.bottom_face_ids, p.id, p.position[:, 1])

    def top_face_y(self, frame) -> float:
        p = frame.particles
        return self._face_y(self.top_face_ids, p.id, p.position[:, 1])

    def set_drive(self, V: float) -> None:
        """Top-plate x velocity [m/s]; the bed's grains get the same change as a linear profile.

        A grain at height y gains dV (y - y_bottom) / (y_top - y_bottom) in x (clipped to
        [0, dV]), dV the change of the plate speed: the bed starts each ramp step on the
        steady state's linear profile instead of waiting for momentum to diffuse down from the
        plate, which takes (h/D43)^2 I^2 phi / mu strain units (~50 at I = 0.5 in a 13 D43
        gap: the profile looks localised under the moving plate meanwhile; docs/servo.md).
        """
        sim = self.simulation
        dV = V - float(sim.group_velocity("top")[0])
        bottom = self._face_y(self.bottom_face_ids, sim.id, sim.x[:, 1])
        top = self._face_y(self.top_face_ids, sim.id, sim.x[:, 1])
        free = ~sim.frozen
        share = np.clip((sim.x[free, 1] - bottom) / (top - bottom), 0.0, 1.0)
        sim.v[free, 0] += dV * share
        sim.set_group_velocity("top", vx=V)

    # The chunk's running force sum is the engine's group accumulator, part of its exported
    # state, so chunk_state() has nothing to add.
    def begin_chunk(self, n_steps: int) -> None:
        self.simulation.group_mean_force("top", reset=True)

    def end_chunk(self) -> dict:
        """Chunk means of the plate's normal and shear stress [Pa] (grains on the plate)."""
        force = self.simulation.group_mean_force("top", reset=True)
        return {"normal_stress": force[1] / self.area, "shear_stress": abs(force[0]) / self.area}

    def chunk_state(self) -> dict:
        return {}

    def load_chunk_state(self, n_steps: int, state: dict) -> None:
        """Continue a chunk begun before a checkpoint (its sums came back with the engine)."""

    def steady_series(self, stress: dict) -> dict:
        """Besides the gap: the plate's shear stress and the bed's mean x velocity (V/2 for a
        linear profile; it catches a velocity profile still diffusing into the bulk)."""
        sim = self.simulation
        return {"shear_stress": stress["shear_stress"],
                "bed_velocity": float(sim.v[~sim.frozen, 0].mean())}

    def snapshot_frame(self, frame):
        """The frame with the plates' flow-facing layer heights (core.Frame convention)."""
        walls = dict(frame.walls)
        walls["bottom_y"] = self.bottom_face_y(frame)
        walls["top_y"] = self.top_face_y(frame)
        return replace(frame, walls=walls)

    def snapshot_attrs(self, cfg: RunConfig) -> dict:
        return {"D43": self.D43, "rho_s": self.rho_s, "geometry": cfg.cell.kind,
                "gravity": self.gravity.tolist(), "config": cfg.resolved(),
                "pressure": cfg.state.pressure, "k_n": self.simulation.law.k_n}


def build_cell(cfg: RunConfig, *, threads: int | None = None) -> Cell:
    """The plane-shear cell of ``cfg`` as an engine Simulation (not yet compacted)."""
    if cfg.cell.kind != "plane_shear":
        raise InputError("cell.kind", cfg.cell.kind,
                         "'plane_shear' (build a Lees-Edwards box with build_bulk_cell)")
    mixture = cfg.mixture.to_mixture()
    c = cfg.cell
    D = mixture.D43
    initial = PlaneShearCell(
        mixture, Lx=c.length_x * D, Lz=c.length_z * D, bed_height=c.bed_height * D,
        plate_sizes=c.plate_grains, plate_layers=c.plate_layers, plate_coverage=PLATE_COVERAGE,
        phi_loose=c.initial_solid_fraction, seed=cfg.seed).build()
    # Engine rigid groups: 0 = bottom plate, 1 = top plate; bed grains belong to none.
    group = np.select([initial.group == GROUP_BOTTOM_PLATE, initial.group == GROUP_TOP_PLATE],
                      [GROUP_BOTTOM, GROUP_TOP], -1).astype(np.int32)
    face = {}
    for name, g in (("bottom", GROUP_BOTTOM_PLATE), ("top", GROUP_TOP_PLATE)):
        rows = initial.members(g)
        # The layer facing the flow lies exactly on the plate's centre plane.
        on_plane = np.abs(initial.position[rows, 1] - initial.walls[f"{name}_y"]) < 1e-9 * D
        face[name] = initial.id[rows[on_plane]]
    state = State.from_arrays(initial.position, initial.radius, mass=initial.mass,
                              phase=initial.phase, frozen=initial.frozen, ids=initial.id,
                              group=group)
    box = initial.box
    boundary = Boundary(box.lo, box.hi, y="bounded")
    group_of_id = np.empty(len(initial.id), np.int32)
    group_of_id[initial.id] = group
    cell = Cell(None, mixture, box.lengths[0] * box.lengths[2], face["bottom"], face["top"],
                gravity_vector(cfg), cfg, group_of_id, threads)
    cell.simulation = cell.make_simulation(state, boundary, phase="compaction")
    return cell

