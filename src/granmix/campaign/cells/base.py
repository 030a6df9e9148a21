"""What every numba cell shares: the engine Simulation of a run config (contact law, integrator,
dt, skin) and the protocol-driver methods that do not depend on the geometry
(docs/design.md#cells).
"""

from __future__ import annotations

from granmix.config.run import RunConfig
from granmix.engine import (
    Boundary,
    ContactLaw,
    Simulation,
    State,
    compile_contact_law,
    normal_stiffness,
)
from granmix.engine.timestep import DT_FACTOR
from granmix.materials import Mixture
from granmix.protocol import ENGINES
from granmix.snapshots import SnapshotWriter

_INTEGRATORS = {"symplectic_euler": "euler", "velocity_verlet": "verlet"}


def stiffness_diameter(cfg: RunConfig, mixture: Mixture) -> float:
    choice = cfg.engine.contact.stiffness_diameter
    return {"D43": mixture.D43, "d_min": mixture.d_min, "d_max": mixture.d_max}[choice]


def contact_law(cfg: RunConfig, mixture: Mixture):
    c = cfg.engine.contact
    # MEW_R > 0 switches MFIX's rolling resistance on (the engine's rolling slot).
    spec = ContactLaw(normal=c.normal, history=c.history, clamp_normal=c.clamp_normal,
                      kt_factor=c.kt_factor, etat_factor=c.etat_factor, mew_r=c.mew_r,
                      rolling="mfix" if c.mew_r > 0 else "none")
    k_n = normal_stiffness(cfg.state.pressure, stiffness_diameter(cfg, mixture), c.kappa)
    return compile_contact_law(spec, mixture, k_n, friction_rule=c.friction_rule,
                               restitution=c.restitution)


def new_simulation(cfg: RunConfig, mixture: Mixture, state: State, boundary: Boundary, *,
                   threads: int | None, **extra) -> Simulation:
    """The engine Simulation of a run config: its contact law, integrator, skin, guard, and
    dt = t_c / engine.dt_factor (``extra``: gravity, groups, box_servo)."""
    e = cfg.engine
    law = contact_law(cfg, mixture)
    kwargs = dict(integrator=_INTEGRATORS[e.integrator], threads=threads,
                  max_overlap_fraction=e.max_overlap_fraction, skin=e.skin * mixture.d_min,
                  **extra)
    sim = Simulation(state, boundary, law, **kwargs)
    if e.dt_factor != DT_FACTOR:  # the engine's default dt is t_c / DT_FACTOR
        sim = Simulation(state, boundary, law, dt=sim.t_c / e.dt_factor, **kwargs)
    return sim


class SnapshotSink:
    """Writes a run's snapshots to ``path``: snapshot 0 starts the file (``attrs`` on it), a
    later first one (a run resumed during sampling) appends to it."""

    def __init__(self, path, attrs: dict):
        self.path, self.attrs = path, attrs
        self.writer: SnapshotWriter | None = None

    def write(self, index: int, frame) -> None:
        if self.writer is None:
            first = index == 0
            self.writer = SnapshotWriter(self.path, self.attrs if first else None,
                                         mode="w" if first else "a")
        self.writer.write(frame)

    def close(self) -> None:
        if self.writer is not None:
            writer, self.writer = self.writer, None
            writer.close()


class NumbaCell:
    """What every numba cell offers the protocol besides its geometry (a
    :class:`granmix.protocol.Driver`; needs ``mixture``, ``simulation`` and, to take
    snapshots, ``sink``)."""

    capabilities = ENGINES["numba"]
    granularity = 1
    sink: SnapshotSink | None = None

    @property
    def dt(self) -> float:
        return self.simulation.dt

    def time(self) -> float:
        return self.simulation.time

    def contact_number(self) -> float:
        return self.simulation.mean_contact_number()

    def snapshot(self, index: int) -> None:
        self.sink.write(index, self.snapshot_frame(self.simulation.frame()))

    # A chunk in parts (checkpoints inside long chunks): begin, advance(k) any number of times
    # by segment(n) steps at most, end.
    def segment(self, n_steps: int, at_most: int) -> int:
        return at_most

    def advance(self, n_steps: int) -> None:
        self.simulation.run(n_steps)

    @property
    def D43(self) -> float:
        return self.mixture.D43

    @property
    def rho_s(self) -> float:
        return self.mixture.rho_s

    @property
    def n_free(self) -> int:
        return int((~self.simulation.frozen).sum())

    @property
    def n_frozen(self) -> int:
        return int(self.simulation.frozen.sum())
