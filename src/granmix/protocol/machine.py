"""The experiment protocol, written once for every cell and engine (docs/protocol.md).

1. **Compact** under P with the shear off for ``compaction_time`` t_p, in COMPACTION_CHUNKS
   chunks.
2. **Start shear** (the driver switches servo, springs, ...), then **ramp** the drive V
   linearly from 0 over ``ramp_strain`` in RAMP_CHUNKS chunks. A run chained to the steady
   state of a neighbouring state point (:meth:`ProtocolRun.start_chained`) skips compaction
   and ramps from the neighbour's V instead of 0.
3. **Transient**: chunks of ``steady_window_strain / STEADY_CHUNKS`` until the steady-state test
   (:mod:`granmix.protocol.steady`) passes on the last STEADY_CHUNKS, or until
   ``max_transient_strain`` (then ``steady`` is False). With ``match_inertial_number`` a
   steady window whose bulk I misses the target sends the protocol back to the ramp with a
   rescaled V (:mod:`granmix.protocol.rate_match`).
4. **Sample**: a snapshot at the start and after each chunk of one interval over the window;
   with target errors the window is extended until they are met or the strain cap
   (:mod:`granmix.protocol.target`).

V is given or follows from the target inertial number with the gap after compaction
(:meth:`ProtocolSpec.drive_speed`). The shear strain advances by V / gap x n dt per chunk of n
steps (the gap after the chunk); a protocol length in strain needs V / gap > 0.

The protocol advances by :meth:`ProtocolRun.step`, one chunk or one phase change at a time; a
chunk runs in ``driver.advance`` calls of at most ``driver.segment(n, segment_steps)`` steps,
and ``pause()`` (when set) is called between them and between steps: the safe points where a
run may checkpoint or stop. The whole progress between two safe points is
:meth:`checkpoint_state` plus the engine's state.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable

from granmix.core.errors import GranmixError, InputError
from granmix.protocol import rate_match
from granmix.protocol.driver import Driver
from granmix.protocol.result import ProtocolResult
from granmix.protocol.spec import ProtocolSpec
from granmix.protocol.steady import STEADY_CHUNKS, is_steady
from granmix.protocol.target import sampling_decision

COMPACTION_CHUNKS = 20
RAMP_CHUNKS = 10
#: Longest engine call inside a chunk [steps] (a driver with checkpoints; see Driver.segment).
#: The split is the same in every run: it leaves positions and velocities alone, but sums the
#: simulated time in other groupings (last-bit differences of the clock).
SEGMENT_STEPS = 1000
#: What the protocol carries across a restart besides the engine state (all JSON-able).
PROGRESS_FIELDS = ("phase", "chunk", "V", "V_target", "gap", "strain", "history",
                   "transient_start", "steady", "steady_strain", "steady_time", "every",
                   "n_snap", "n_written", "stresses", "sampling_steps", "sampling_wall",
                   "wall_time", "restarts", "sample_measures", "sampling_ended_by",
                   "max_snap", "sampling_errors", "ramp_from", "bulk_window", "matching")


class ProtocolRun:
    """The protocol's state machine around one :class:`~granmix.protocol.driver.Driver`.

    ``on_chunk(phase, strain, normal_stress / P - 1)`` (optional) is told after each chunk;
    ``pause()`` (optional) is called at every safe point; ``measure()`` (needed when the spec
    has target errors or matches the inertial number) returns the bulk measures of the cell's
    state now (at least ``mu``, ``phi``, ``gammadot`` [1/s] and ``P`` [Pa], as ``granmix cg``
    measures one frame).
    """

    def __init__(self, spec: ProtocolSpec, driver: Driver,
                 on_chunk: Callable[[str, float, float], None] | None = None,
                 measure: Callable[[], dict] | None = None):
        if spec.targeted and measure is None:
            raise InputError("sampling.target_mu_stderr / target_phi_stderr", "set",
                             "unset for this engine (it cannot measure its snapshots while "
                             "running)")
        if spec.match_inertial_number and (measure is None or spec.inertial_number is None):
            raise InputError("protocol.match_inertial_number", True,
                             "false here (it needs state.inertial_number and an engine that "
                             "measures the bulk while running)")
        self.spec, self.driver, self.on_chunk, self.measure = spec, driver, on_chunk, measure
        self.P = spec.pressure
        self.t_p = spec.t_p
        self.phase, self.chunk = "compaction", 0
        self.V = self.V_target = 0.0
        self.gap = driver.gap()
        self.history: list[dict] = []
        self.strain = self.transient_start = 0.0
        self.steady, self.steady_strain, self.steady_time = False, 0.0, 0.0
        self.every = self.n_snap = self.n_written = 0
        self.stresses: list[dict] = []
        self.sampling_steps, self.sampling_wall, self.wall_time = 0, 0.0, 0.0
        self.restarts = 0
        self.sample_measures: list[dict] = []
        self.sampling_ended_by: str | None = None
        self.max_snap = 0
        self.sampling_errors: dict | None = None
        self.ramp_from = 0.0  # drive V the ramp starts from [m/s] (a chained run: > 0)
        self.bulk_window: list[dict] = []  # matching: {"gammadot", "P"} per transient chunk
        self.matching: list[dict] = []  # matching: {"strain", "V", "steady", "I_bulk"} per window
        # A chunk cut at a safe point: {"n": steps, "done": steps, "cell": chunk_state()}
        self.pending: dict | None = None
        self.pause: Callable[[], None] | None = None
        self.segment_steps = SEGMENT_STEPS
        self._at_step_start: dict = {}

    @property
    def servo_phase(self) -> str:
        """Which servo the cell has now ('compaction' until start_shear)."""
        return "compaction" if self.phase == "compaction" else "shear"

    # ------------------------------------------------------------------ progress
    def progress_state(self) -> dict:
        return copy.deepcopy({k: getattr(self, k) for k in PROGRESS_FIELDS})

    def checkpoint_state(self) -> dict:
        """The progress to store now: between steps, the current one; inside a chunk, the one
        at the start of the step plus the chunk's own progress (the step is re-entered on
        resume and continues the chunk where it was cut)."""
        if self.pending is not None:
            return {**self._at_step_start, "pending": copy.deepcopy(self.pending)}
        return {**self.progress_state(), "pending": None}

    def load_progress(self, state: dict) -> None:
        # checkpoints from before chained runs and matching
        state = {"ramp_from": 0.0, "bulk_window": [], "matching": [], **state}
        for k in PROGRESS_FIELDS:
            setattr(self, k, state[k])
        self.pending = state.get("pending")

    # ------------------------------------------------------------------ helpers
    def steps_for_time(self, t: float) -> int:
        return max(1, int(round(t / self.driver.dt)))

    def shear_rate(self) -> float:
        """V / gap [1/s] (0 without a gap)."""
        return self.V / self.gap if self.gap > 0 else 0.0

    def steps_for_strain(self, strain: float) -> int:
        rate = self.shear_rate()
        if rate <= 0:
            raise InputError("state.top_speed / state.inertial_number", self.V,
                             f"a drive with V / gap > 0 (gap {self.gap!r} m): a protocol "
                             "length in strain needs a shear rate")
        return self.steps_for_time(strain / rate)

    def _whole(self, n_steps: int) -> int:
        """n_steps rounded to the driver's granularity (at least one unit)."""
        g = self.driver.granularity
        return n_steps if g == 1 else max(1, round(n_steps / g)) * g

    def _chunk(self, n_steps: int, phase: str) -> dict:
        """Run n_steps in segments (``pause()`` between them); the chunk-mean stresses [Pa]."""
        driver = self.driver
        if self.pending is not None:  # resumed inside this chunk
            if self.pending["n"] != n_steps:
                raise GranmixError(f"resume: the checkpoint's chunk has {self.pending['n']} "
                                   f"steps, the protocol now asks for {n_steps}")
            done = int(self.pending["done"])
            driver.load_chunk_state(n_steps, self.pending["cell"])
        else:
            done = 0
            driver.begin_chunk(n_steps)
        segment = driver.segment(n_steps, self.segment_steps)
        while done < n_steps:
            part = min(segment, n_steps - done)
            driver.advance(part)
            done += part
            if done < n_steps and self.pause is not None:
                self.pending = {"n": n_steps, "done": done, "cell": driver.chunk_state()}
                self.pause()
        self.pending = None
        stress = driver.end_chunk()
        self.gap = driver.gap()
        self.strain += self.shear_rate() * n_steps * driver.dt
        if self.on_chunk is not None:
            self.on_chunk(phase, self.strain, stress["normal_stress"] / self.P - 1.0)
        return stress

    # ------------------------------------------------------------------ phases
    def run_to_end(self) -> ProtocolResult:
        """Step until done (``pause()`` before each step); the measurement."""
        while self.phase != "done":
            if self.pause is not None:
                self.pause()
            self.step()
        return self.result()

    def step(self) -> None:
        """Advance the protocol by one chunk or one phase change."""
        self._at_step_start = self.progress_state()
        getattr(self, f"_step_{self.phase}")()

    def _step_compaction(self):
        if self.chunk < COMPACTION_CHUNKS:
            total = self.steps_for_time(self.spec.compaction_time * self.t_p)
            self._chunk(self._whole(max(1, total // COMPACTION_CHUNKS)), "compaction")
            self.chunk += 1
            return
        self.driver.start_shear()
        self.V_target = self.spec.drive_speed(self.gap)
        self.phase, self.chunk, self.strain = "ramp", 0, 0.0

    def start_chained(self, V_from: float) -> None:
        """Start at the ramp from a sheared steady state already in the driver (a chained
        sweep, docs/protocol.md#chained-sweeps): no compaction, no start_shear (the state
        carries the shear servo and the contact springs); the drive ramps from ``V_from``, the
        neighbour's V [m/s], to this run's V_target, derived from the neighbour's gap."""
        if self.phase != "compaction" or self.chunk != 0:
            raise GranmixError("a chained start needs a run that has not started")
        self.gap = self.driver.gap()
        self.V_target = self.spec.drive_speed(self.gap)
        self.V = self.ramp_from = float(V_from)
        self.phase, self.chunk, self.strain = "ramp", 0, 0.0

    def _step_ramp(self):
        """Ramp V linearly from ``ramp_from`` (0, or a chained run's neighbour's V) to
        V_target over ``ramp_strain`` in RAMP_CHUNKS steps."""
        ramp = self.spec.ramp_strain
        self.chunk += 1
        self.V = self.ramp_from + (self.V_target - self.ramp_from) * self.chunk / RAMP_CHUNKS
        if self.pending is None:  # resumed inside the chunk: the drive is in the engine state
            self.driver.set_drive(self.V)
        if ramp > 0:
            self._chunk(self._whole(self.steps_for_strain(ramp / RAMP_CHUNKS)), "ramp")
        if self.chunk == RAMP_CHUNKS:
            self.phase, self.transient_start = "transient", self.strain

    def _step_transient(self):
        """Shear one chunk; steady once the last STEADY_CHUNKS chunks pass the test."""
        s = self.spec
        if self.strain - self.transient_start >= s.max_transient_strain:
            if self._drive_matched(steady=False):
                self.phase, self.steady, self.steady_strain = "sampling_start", False, self.strain
            return
        n = self._whole(self.steps_for_strain(s.steady_window_strain / STEADY_CHUNKS))
        stress = self._chunk(n, "transient")
        self.history.append({"gap": self.gap, **self.driver.steady_series(stress)})
        if s.match_inertial_number:
            bulk = self.measure()
            self.bulk_window.append({"gammadot": float(bulk["gammadot"]), "P": float(bulk["P"])})
        if is_steady(self.history, s.steady_rel_tol) and self._drive_matched(steady=True):
            self.phase, self.steady, self.steady_strain = "sampling_start", True, self.strain

    def _drive_matched(self, steady: bool) -> bool:
        """Whether the last window's bulk I is accepted; if not, back to the ramp towards the
        rescaled drive (:mod:`granmix.protocol.rate_match`). A transient that reached its cap
        without passing the steady test is matched too (its last window is still the bed's
        response to V; the sampling after it is flagged not steady either way)."""
        s = self.spec
        if not s.match_inertial_number:
            return True
        I_bulk = rate_match.window_inertial_number(self.bulk_window[-STEADY_CHUNKS:], s.D43,
                                                   s.rho_s)
        self.matching.append({"strain": self.strain, "V": self.V, "steady": steady,
                              "I_bulk": I_bulk if math.isfinite(I_bulk) else None})
        new_V = rate_match.matched_drive(self.matching, s.inertial_number)
        if new_V is None:
            return True
        self.ramp_from, self.V_target = self.V, new_V
        self.phase, self.chunk, self.history, self.bulk_window = "ramp", 0, [], []
        return False

    def _step_sampling_start(self):
        s = self.spec
        self.steady_time = self.driver.time()
        every = (self.steps_for_strain(s.interval_strain) if s.interval_strain is not None
                 else self.steps_for_time(s.interval_time))
        self.every = self._whole(every)
        window_steps = (self.steps_for_strain(s.window_strain) if s.window_strain is not None
                        else self.steps_for_time(s.window_time))
        self.n_snap = max(2, int(round(window_steps / self.every)))
        self.max_snap = self.n_snap
        if s.targeted and s.max_window_strain is not None:
            cap_steps = self.steps_for_strain(s.max_window_strain)
            self.max_snap = max(self.n_snap, int(round(cap_steps / self.every)))
        self._take_snapshot()
        self.phase = "sampling"

    def _take_snapshot(self):
        self.driver.snapshot(self.n_written)
        self.n_written += 1
        if self.spec.targeted:
            bulk = self.measure()
            self.sample_measures.append({"mu": bulk["mu"], "phi": bulk["phi"],
                                         "stress": bulk.get("stress")})

    def _window_full(self) -> bool:
        """At the end of the window: stop (``sampling_ended_by``) or extend ``n_snap``."""
        if not self.spec.targeted:
            self.sampling_ended_by = "window"
            return True
        d = sampling_decision(self.sample_measures, self.n_snap, self.max_snap,
                              self.spec.target_mu_stderr, self.spec.target_phi_stderr)
        self.sampling_errors = d.report()
        if d.extra == 0:
            self.sampling_ended_by = d.ended_by
            return True
        self.n_snap += d.extra
        return False

    def _step_sampling(self):
        if self.n_written >= self.n_snap and self._window_full():
            self.phase = "done"
            return
        t0 = time.monotonic()
        self.stresses.append(self._chunk(self.every, "sampling"))
        self.sampling_steps += self.every
        self.sampling_wall += time.monotonic() - t0
        self._take_snapshot()

    def result(self) -> ProtocolResult:
        """The measurement (after the run is done)."""
        return ProtocolResult(
            surface=self.driver.surface, steady=self.steady, steady_strain=self.steady_strain,
            steady_time=self.steady_time, top_speed=self.V_target, gap=self.gap,
            n_snapshots=self.n_snap,
            sampling_strain=(self.n_snap - 1) * self.every * self.driver.dt * self.shear_rate(),
            chunk_stresses=self.stresses, mean_contact_number=self.driver.contact_number(),
            pressure=self.P, sampling_steps=self.sampling_steps,
            sampling_wall=self.sampling_wall, sampling_ended_by=self.sampling_ended_by,
            sampling_errors=self.sampling_errors,
            inertial_matching=self.matching if self.spec.match_inertial_number else None)
