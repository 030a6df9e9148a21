"""The run config of one shear-cell experiment (``granmix run CONFIG.toml``), by pydantic.

Every field carries its unit and range; unknown keys are refused (``extra="forbid"``). Lengths of
the cell are in units of D43, times of the protocol in units of the inertial time
t_p = D43 sqrt(rho_s / P) or in shear strain, so that one config fits any grain size. A run
writes its resolved config (every default filled in) into ``run.json``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from granmix.config.errors import format_validation_error
from granmix.config.mixture import ConfigFileError, MixtureConfig, read_toml
from granmix.protocol.capabilities import ENGINES, refusal
from granmix.setup.cells import MIN_CELL_SIZE_D43
from granmix.setup.packing import MAX_INSERTION_SOLID_FRACTION


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_default=True)


class CellConfig(_Section):
    """Geometry (docs/cells.md)."""

    kind: Literal["plane_shear", "lees_edwards"] = "plane_shear"
    length_x: float = Field(10.0, ge=MIN_CELL_SIZE_D43, le=1000.0, description="Lx [D43]")
    length_z: float = Field(10.0, ge=MIN_CELL_SIZE_D43, le=1000.0, description="Lz [D43]")
    bed_height: float = Field(20.0, ge=MIN_CELL_SIZE_D43, le=5000.0,
                              description="distance between the plates' grain layers [D43]; "
                                          "at least 4 D43 (thinner, no bulk between the "
                                          "wall layers)")
    plate_layers: Literal[1, 2] = Field(2, description="frozen grain layers per plate (2: no "
                                        "holes a grain can fall through, paper)")
    plate_grains: Literal["mixture", "d_max"] = "mixture"
    gravity: Literal["none", "vertical", "slope"] = "none"
    g: float = Field(9.81, ge=0.0, le=1000.0, description="gravitational acceleration [m/s^2]")
    slope_angle: float = Field(60.0, gt=0.0, lt=90.0,
                               description="tilt of g from -y towards +x [deg]")
    servo_mass: float = Field(
        1.0, gt=0.0, le=1e4,
        description="top-plate servo inertia M in shear [mass of the plate's grains]; "
                    "law and ranges: docs/servo.md")
    servo_damping_time: float = Field(
        0.1, gt=0.0, le=100.0,
        description="M / c of the shear servo [t_p]: how fast the plate's velocity relaxes "
                    "to its running mean")
    servo_filter_time: float = Field(
        0.25, gt=0.0, le=1000.0,
        description="averaging time of the running-mean plate velocity [t_p]")
    initial_solid_fraction: float = Field(
        0.30, gt=0.0, le=MAX_INSERTION_SOLID_FRACTION,
        description="of the loose random packing [-]; random sequential insertion jams "
                    "near 0.35 (docs/cells.md): denser states come from the compaction")

    @model_validator(mode="after")
    def _lees_edwards_has_no_gravity(self):
        if self.kind == "lees_edwards" and self.gravity != "none":
            raise ValueError("a Lees-Edwards cell has no walls: gravity must be 'none'")
        return self


class StateConfig(_Section):
    """State point: confining pressure and either the top-plate speed or a target I."""

    pressure: float = Field(2000.0, gt=0.0, le=1e9, allow_inf_nan=False,
                            description="confining pressure P [Pa]")
    top_speed: float | None = Field(None, gt=0.0, le=1e3, description="plate speed V [m/s]")
    inertial_number: float | None = Field(None, gt=0.0, le=10.0,
                                          description="target I = V/H D43 / sqrt(P/rho_s) [-]")

    @model_validator(mode="after")
    def _one_drive(self):
        if (self.top_speed is None) == (self.inertial_number is None):
            raise ValueError("give exactly one of top_speed [m/s] or inertial_number [-]")
        return self


class ProtocolConfig(_Section):
    """Compaction, ramp, steady-state detection (docs/protocol.md)."""

    compaction_time: float = Field(30.0, gt=0.0, le=1e6,
                                   description="compaction under P, shear off [t_p]")
    ramp_strain: float = Field(0.2, ge=0.0, le=100.0,
                               description="linear ramp of V from 0 [strain]")
    steady_window_strain: float = Field(1.0, gt=0.0, le=100.0,
                                        description="window of the drift criterion [strain]")
    steady_rel_tol: float = Field(0.05, gt=0.0, le=1.0,
                                  description="allowed half-window drift [-]")
    max_transient_strain: float = Field(10.0, gt=0.0, le=1e4,
                                        description="give up waiting for steady state [strain]")
    match_inertial_number: bool = Field(
        False, description="plane shear: rescale the drive until the bulk I of a window is "
                           "within 5 % of state.inertial_number (docs/protocol.md#matching-the-"
                           "target-inertial-number)")


class SamplingConfig(_Section):
    """Snapshots: an interval and a window, each in time [s] or in strain (one of each)."""

    interval_strain: float | None = Field(None, gt=0.0, le=100.0,
                                          description="between snapshots [strain]")
    interval_time: float | None = Field(None, gt=0.0, le=1e4,
                                        description="between snapshots [s]")
    window_strain: float | None = Field(None, gt=0.0, le=1e4,
                                        description="sampled after steady state [strain]")
    window_time: float | None = Field(None, gt=0.0, le=1e6,
                                      description="sampled after steady state [s]")
    target_mu_stderr: float | None = Field(
        None, gt=0.0, lt=1.0, description="sample until stderr(mu) / mu is below this [-] "
                                          "(docs/protocol.md#sampling-to-a-target-error)")
    target_phi_stderr: float | None = Field(
        None, gt=0.0, le=0.1, description="... and stderr(phi) below this [-]")
    max_window_strain: float | None = Field(
        None, gt=0.0, le=1e4, description="longest window with targets [strain] (default "
                                          "10 x window_strain, or 20)")

    @model_validator(mode="after")
    def _defaults_and_exclusive(self):
        if self.interval_strain is not None and self.interval_time is not None:
            raise ValueError("give interval_strain or interval_time, not both")
        if self.window_strain is not None and self.window_time is not None:
            raise ValueError("give window_strain or window_time, not both")
        if self.interval_strain is None and self.interval_time is None:
            self.interval_strain = 0.05
        if self.window_strain is None and self.window_time is None:
            self.window_strain = 2.0
        targeted = self.target_mu_stderr is not None or self.target_phi_stderr is not None
        if self.max_window_strain is not None and not targeted:
            raise ValueError("max_window_strain caps sampling to a target: set "
                             "target_mu_stderr and/or target_phi_stderr, or drop it")
        if targeted and self.max_window_strain is None:
            self.max_window_strain = (10.0 * self.window_strain
                                      if self.window_strain is not None else 20.0)
        if (targeted and self.window_strain is not None
                and self.max_window_strain < self.window_strain):
            raise ValueError(f"max_window_strain = {self.max_window_strain} must be >= "
                             f"window_strain = {self.window_strain} (the shortest window)")
        return self


class ContactConfig(_Section):
    """Contact law (docs/contact-law.md#defaults; MFIX-DEM defaults)."""

    normal: Literal["hooke", "hertz"] = "hooke"
    history: Literal["mfix", "projected"] = "mfix"
    clamp_normal: bool = False
    kt_factor: float = Field(2.0 / 7.0, gt=0.0, le=10.0, description="k_t / k_n [-]")
    etat_factor: float = Field(0.5, ge=0.0, le=10.0, description="eta_t / eta_n [-]")
    mew_r: float = Field(0.0, ge=0.0, le=1.0, description="rolling resistance length [m]")
    friction_rule: Literal["mean", "min", "geometric"] = "mean"
    restitution: float | None = Field(None, gt=0.0, le=1.0,
                                      description="one e for every pair [-] (default: "
                                                  "the phases' e)")
    kappa: float = Field(1e4, gt=0.0, le=1e9, description="k_n = kappa P d [-]")
    stiffness_diameter: Literal["D43", "d_min", "d_max"] = "D43"


class EngineConfig(_Section):
    """Numerics."""

    backend: Literal["numba", "lammps"] = Field(
        "numba", description="DEM engine: granmix's numba engine, or LAMMPS (the lammps extra; "
                             "either cell)")
    mpi: int = Field(1, ge=1, le=4096, description="MPI ranks of the lammps backend [-]")
    dt_factor: float = Field(50.0, ge=10.0, le=1e4,
                             description="dt = t_c / dt_factor [-]; at least 10: a time step "
                                         "above t_c / 10 resolves a contact in too few steps "
                                         "to be stable (MFIX's limit; the engine refuses it)")
    integrator: Literal["symplectic_euler", "velocity_verlet"] = "symplectic_euler"
    skin: float = Field(0.1, gt=0.0, le=1.0, description="Verlet skin [d_min]")
    threads: int | None = Field(None, ge=1, le=1024,
                                description="numba threads [-] (default: 1 per 2000 grains)")
    max_overlap_fraction: float = Field(0.05, gt=0.0, lt=0.5,
                                        description="instability guard [-] of the diameter")
    contact: ContactConfig = Field(default_factory=ContactConfig)


class AnalysisConfig(_Section):
    """Coarse-graining defaults written with the run (docs/coarse-graining.md)."""

    cutoff: float = Field(2.0, gt=0.0, le=100.0, description="Lucy cutoff c [D43]")
    wall_exclusion: float = Field(3.0, ge=0.0, le=100.0, description="[D43] from each wall")
    n_bins: int = Field(50, ge=4, le=10000, description="profile bins across the gap [-]")


class CheckpointConfig(_Section):
    """Checkpoints for an exact restart (``--resume``; docs/protocol.md#checkpoints-and-resume).

    A checkpoint is written at the first protocol chunk boundary after ``every_steps`` time
    steps or ``every_minutes`` of wall time since the previous one (whichever comes first; a
    field set to none is not used), and when the run receives SIGINT/SIGTERM.
    """

    every_steps: int | None = Field(None, ge=1, le=10**12,
                                    description="time steps between checkpoints [-]")
    every_minutes: float | None = Field(10.0, gt=0.0, le=1e5, allow_inf_nan=False,
                                        description="wall time between checkpoints [min]")
    keep: int = Field(2, ge=2, le=100,
                      description="newest checkpoints kept [-]; at least 2, so that a "
                                  "damaged newest one falls back to the previous")


class RunConfig(_Section):
    """One experiment: mixture, cell, state point, protocol, sampling, engine, seed."""

    seed: int = Field(1, ge=0, lt=2**63, description="of the initial packing [-]")
    mixture: MixtureConfig = Field(
        default_factory=lambda: MixtureConfig.model_validate({"phase": [{}]}))
    cell: CellConfig = Field(default_factory=CellConfig)
    state: StateConfig
    protocol: ProtocolConfig = Field(default_factory=ProtocolConfig)
    sampling: SamplingConfig = Field(default_factory=SamplingConfig)
    engine: EngineConfig = Field(default_factory=EngineConfig)
    analysis: AnalysisConfig = Field(default_factory=AnalysisConfig)
    checkpoint: CheckpointConfig = Field(default_factory=CheckpointConfig)

    @model_validator(mode="after")
    def _physically_safe(self):
        mix = self.mixture.to_mixture()
        if self.analysis.cutoff * mix.D43 < mix.d_max:
            raise ValueError(f"analysis.cutoff = {self.analysis.cutoff} D43 is smaller than the "
                             f"largest grain (d_max = {mix.d_max / mix.D43:.3g} D43)")
        for name in ("length_x", "length_z"):
            if getattr(self.cell, name) * mix.D43 < 2.0 * mix.d_max:
                raise ValueError(f"cell.{name} must hold at least 2 of the largest grains")
        if self.engine.contact.normal == "hertz":
            raise ValueError("engine.contact.normal = 'hertz' is available from the Python API "
                             "(granmix.engine.ContactLaw with youngs_modulus and an explicit dt), "
                             "not yet from a run config")
        if self.engine.backend == "numba" and self.engine.mpi != 1:
            raise ValueError("engine.mpi > 1 needs engine.backend = 'lammps' (the numba engine "
                             "uses threads: engine.threads)")
        e = self.engine
        targeted = (self.sampling.target_mu_stderr is not None
                    or self.sampling.target_phi_stderr is not None)
        problem = refusal(e.backend, integrator=e.integrator, history=e.contact.history,
                          mew_r=e.contact.mew_r, clamp_normal=e.contact.clamp_normal,
                          sampling_target=targeted)
        if problem is not None:
            raise ValueError(problem)
        self._matching_possible()
        return self

    def _matching_possible(self) -> None:
        """protocol.match_inertial_number needs plates that slip and an engine that measures
        the bulk while running."""
        if self.protocol.match_inertial_number and not (
                self.cell.kind == "plane_shear" and self.cell.gravity == "none"
                and self.state.inertial_number is not None
                and ENGINES[self.engine.backend].sampling_target):
            raise ValueError("protocol.match_inertial_number = true needs cell.kind = "
                             "'plane_shear', cell.gravity = 'none', state.inertial_number and "
                             "the numba engine (a Lees-Edwards box shears at V / Ly exactly)")

    def resolved(self) -> dict:
        """The config with every default filled in, JSON-ready."""
        return self.model_dump(mode="json", by_alias=True)


#: Options added after results were committed whose default is the behaviour before them: at
#: that default they are left out of a job's identity (its folder hash, the resume check), so
#: existing job folders keep their names and stay complete.
LATER_OPTIONS = {("protocol", "match_inertial_number"): False}


def job_identity(resolved: dict) -> dict:
    """A resolved run config as a job is identified by: ``LATER_OPTIONS`` at their default
    dropped (a copy; the input is left alone)."""
    out = json.loads(json.dumps(resolved))
    for (section, key), default in LATER_OPTIONS.items():
        if out.get(section, {}).get(key, default) == default:
            out.get(section, {}).pop(key, None)
    return out


def load_run_config(path: str | Path) -> RunConfig:
    """Read and validate a run config; every problem becomes one line naming its field."""
    path = Path(path)
    data = read_toml(path)
    try:
        return RunConfig.model_validate(data)
    except ValidationError as exc:
        raise ConfigFileError(path, format_validation_error(exc, str(path), RunConfig)) from None
