"""One shear-cell experiment from a RunConfig: build, compact, ramp, reach steady state, sample.

Protocol (SPEC.md section 4; every number is a config field):

1. **Build** the cell (:mod:`granmix.campaign.cell`): rough frozen-grain plates, a loose random
   bed between them, the top plate as a rigid group with a pressure servo.
2. **Compact** under P with the shear off for ``protocol.compaction_time`` t_p
   (t_p = D43 sqrt(rho_s / P)). The servo is the damped rigid-body law
   ``M dv_y/dt = F_y + P A - c v_y`` with ``c = P A / v_c`` and ``v_c = 0.5 sqrt(P / rho_s)``:
   the plate approaches the loose bed at most at v_c, slow enough that no impact overlaps the
   grains by more than ~0.4 % of d (v_c sqrt(m / k_n) / d = 0.5 / sqrt(kappa) for k_n =
   kappa P d), and the mean force on it equals P A whenever its mean velocity vanishes (steady
   state), whatever c: over a window, <F_y> / (P A) - 1 = <v_y> / v_c.
3. **Ramp** the plate's x velocity linearly from 0 to V over ``ramp_strain``.
4. **Transient**: shear in chunks of a tenth of ``steady_window_strain``, recording the chunk
   mean of the plate's shear force, the plate gap and the bed's mean x velocity; steady once
   :func:`granmix.rheology.steady_state.steady_start` passes on the last 10 chunks (or after
   ``max_transient_strain``: then run.json says ``"steady": false``).
5. **Sample** a snapshot every interval (strain or time) over the window (strain or time).

V comes from ``state.top_speed`` or from the target inertial number:
V = I H sqrt(P / rho_s) / D43 with H the plate gap after compaction.

Nothing lost (issue 8): the protocol advances in steps of one chunk (20 for compaction, 10 for
the ramp, then transient and sampling chunks) or one phase change, and a chunk runs in engine
calls of at most SEGMENT_STEPS steps. Between two calls, when ``checkpoint.every_steps`` time
steps or ``checkpoint.every_minutes`` have passed, the run writes a checkpoint
(:mod:`granmix.campaign.checkpoint`: engine state, protocol progress and, inside a chunk, the
chunk's own progress); on SIGINT/SIGTERM it writes one and stops. A checkpoint only reads the
state, so a run with checkpoints follows the same trajectory as one without; ``resume=True``
reloads the newest valid one, drops any snapshot written after it, and continues
bit-identically (same thread count).
"""

from __future__ import annotations

import copy
import json
import math
import platform
import shutil
import signal
import time
from pathlib import Path

import numpy as np

from granmix import __version__
from granmix.campaign.bulk_cell import build_bulk_cell
from granmix.campaign.cell import build_cell
from granmix.campaign.checkpoint import (
    FOLDER as CHECKPOINTS,
)
from granmix.campaign.checkpoint import (
    CheckpointSchedule,
    RunInterrupted,
    StopSignals,
    checkpoint_paths,
    resume_run,
    write_checkpoint,
)
from granmix.campaign.progress import RunProgress
from granmix.config.run import RunConfig, inertial_time
from granmix.core.errors import GranmixError, InputError
from granmix.rheology.steady_state import steady_start
from granmix.snapshots import SnapshotWriter
from granmix.snapshots.atomic import atomic_write_json, ensure_writable_dir

STEADY_CHUNKS = 10  # chunks per steady window (the criterion's sample count)
SNAPSHOTS = "snapshots.h5"


def _versions() -> dict:
    import numba

    return {"granmix": __version__, "numpy": np.__version__, "numba": numba.__version__,
            "python": platform.python_version()}


#: What the protocol must carry across a restart besides the engine state (all JSON-able).
PROGRESS_FIELDS = ("phase", "chunk", "V", "V_target", "gap", "strain", "history",
                   "transient_start", "steady", "steady_strain", "steady_time", "every",
                   "n_snap", "n_written", "stresses", "sampling_steps", "sampling_wall",
                   "wall_time", "restarts")
COMPACTION_CHUNKS = 20
RAMP_CHUNKS = 10
#: Longest engine run call inside a chunk [steps]: between two, the run may checkpoint or stop
#: (a signal waits at most this long). Splitting a run does not change positions, velocities or
#: forces (tests/campaign/test_checkpoint_files.py); sim.time, a sum of steps x dt per engine
#: call, can differ in its last bit, which is why the split is the same in every run.
SEGMENT_STEPS = 1000


class ShearRun:
    """The protocol's state machine around one cell (see the module docstring).

    A cell (plane-shear :class:`~granmix.campaign.cell.Cell` or Lees-Edwards
    :class:`~granmix.campaign.bulk_cell.BulkCell`) provides ``simulation``, ``gap()`` (plate gap or
    box height [m]), ``set_drive(V)`` (velocity difference across the gap [m/s]),
    ``run_chunk(n)`` -> ``{"normal_stress", "shear_stress"}`` chunk means [Pa],
    ``steady_series()`` (what must stop drifting besides the gap), ``start_shear()``,
    ``restore_simulation(data, phase, threads)`` and ``snapshot_frame(frame)``.

    The protocol advances by :meth:`step`, one chunk (or one phase change) at a time; between
    two steps its whole progress is :meth:`progress_state` plus the engine's exported state,
    which is what a checkpoint stores. A checkpoint only reads, so a run that writes them
    follows the same trajectory as one that does not.
    """

    def __init__(self, cfg: RunConfig, cell, progress: RunProgress):
        self.cfg, self.cell, self.progress = cfg, cell, progress
        self.P = cfg.state.pressure
        self.t_p = inertial_time(cell.D43, cell.rho_s, self.P)
        self.phase, self.chunk = "compaction", 0
        self.V = self.V_target = 0.0
        self.gap = cell.gap()
        self.history: list[dict] = []
        self.strain = self.transient_start = 0.0
        self.steady, self.steady_strain, self.steady_time = False, 0.0, 0.0
        self.every = self.n_snap = self.n_written = 0
        self.stresses: list[dict] = []
        self.sampling_steps, self.sampling_wall, self.wall_time = 0, 0.0, 0.0
        self.restarts = 0
        self.writer: SnapshotWriter | None = None
        # A chunk cut by a checkpoint: {"n": steps, "done": steps, "cell": cell.chunk_state()}
        self.pending: dict | None = None
        self.pause = None  # called between the segments of a chunk (checkpoint, stop)
        self.segment_steps = SEGMENT_STEPS
        self._at_step_start: dict = {}

    @property
    def sim(self):
        return self.cell.simulation

    @property
    def servo_phase(self) -> str:
        """Which servo the cell's top plate has now ('compaction' until start_shear)."""
        return "compaction" if self.phase == "compaction" else "shear"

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
        for k in PROGRESS_FIELDS:
            setattr(self, k, state[k])
        self.pending = state.get("pending")

    # ------------------------------------------------------------------ helpers
    def steps_for_time(self, t: float) -> int:
        return max(1, int(round(t / self.sim.dt)))

    def shear_rate(self) -> float:
        return self.V / self.gap if self.gap > 0 else 0.0

    def steps_for_strain(self, strain: float) -> int:
        rate = self.shear_rate()
        if rate <= 0:
            raise InputError("top_speed", self.V, "> 0 m/s for a strain-based interval")
        return self.steps_for_time(strain / rate)

    def _chunk(self, n_steps: int, phase: str) -> dict:
        """Run n_steps in segments (``pause()`` between them); return the chunk-mean stresses
        on the cell's boundary [Pa]."""
        cell = self.cell
        if self.pending is not None:  # resumed inside this chunk
            if self.pending["n"] != n_steps:
                raise GranmixError(f"resume: the checkpoint's chunk has {self.pending['n']} "
                                   f"steps, the protocol now asks for {n_steps}")
            done = int(self.pending["done"])
            cell.load_chunk_state(n_steps, self.pending["cell"])
        else:
            done = 0
            cell.begin_chunk(n_steps)
        segment = cell.segment(n_steps, self.segment_steps)
        while done < n_steps:
            part = min(segment, n_steps - done)
            cell.advance(part)
            done += part
            if done < n_steps and self.pause is not None:
                self.pending = {"n": n_steps, "done": done, "cell": cell.chunk_state()}
                self.pause()
        self.pending = None
        stress = cell.end_chunk()
        self.gap = self.cell.gap()
        self.strain += self.shear_rate() * n_steps * self.sim.dt
        self.progress.update(phase, self.strain, stress["normal_stress"] / self.P - 1.0,
                             self.sim)
        return stress

    def drive_speed(self) -> float:
        """V [m/s]: given, or from the target I = V/H D43 / sqrt(P/rho_s) with H the gap."""
        s = self.cfg.state
        if s.top_speed is not None:
            return s.top_speed
        return s.inertial_number * self.gap * math.sqrt(self.P / self.cell.rho_s) / self.cell.D43

    # ------------------------------------------------------------------ phases
    def step(self, open_writer) -> None:
        """Advance the protocol by one chunk or one phase change; ``open_writer(mode)`` gives
        the snapshot writer when sampling starts."""
        self._at_step_start = self.progress_state()
        getattr(self, f"_step_{self.phase}")(open_writer)

    def _step_compaction(self, _):
        if self.chunk < COMPACTION_CHUNKS:
            total = self.steps_for_time(self.cfg.protocol.compaction_time * self.t_p)
            self._chunk(max(1, total // COMPACTION_CHUNKS), "compaction")
            self.chunk += 1
            return
        self.cell.start_shear()
        self.V_target = self.drive_speed()
        self.phase, self.chunk, self.strain = "ramp", 0, 0.0

    def _step_ramp(self, _):
        """Ramp V linearly from 0 over ``ramp_strain`` in RAMP_CHUNKS steps."""
        ramp = self.cfg.protocol.ramp_strain
        self.chunk += 1
        self.V = self.V_target * self.chunk / RAMP_CHUNKS
        if self.pending is None:  # resumed inside the chunk: the drive is in the engine state
            self.cell.set_drive(self.V)
        if ramp > 0:
            self._chunk(self.steps_for_strain(ramp / RAMP_CHUNKS), "ramp")
        if self.chunk == RAMP_CHUNKS:
            self.phase, self.transient_start = "transient", self.strain

    def _step_transient(self, _):
        """Shear one chunk; steady once the last STEADY_CHUNKS chunks pass the criterion."""
        p = self.cfg.protocol
        if self.strain - self.transient_start >= p.max_transient_strain:
            self.phase, self.steady, self.steady_strain = "sampling_start", False, self.strain
            return
        stress = self._chunk(self.steps_for_strain(p.steady_window_strain / STEADY_CHUNKS),
                             "transient")
        self.history.append({"gap": self.gap, **self.cell.steady_series(stress)})
        if len(self.history) >= STEADY_CHUNKS:
            last = self.history[-STEADY_CHUNKS:]
            series = {k: np.array([h[k] for h in last]) for k in last[0]}
            gap = series.pop("gap")
            # The gap must settle ten times tighter than the rest: the pressure error of
            # the sampling window is <v_y> / v_c, i.e. the gap's drift (see cell.servo).
            rest_ok = steady_start(series, STEADY_CHUNKS, p.steady_rel_tol) is not None
            gap_ok = steady_start({"gap": gap}, STEADY_CHUNKS,
                                  p.steady_rel_tol / 10) is not None
            if rest_ok and gap_ok:
                self.phase, self.steady, self.steady_strain = "sampling_start", True, self.strain

    def _step_sampling_start(self, open_writer):
        s = self.cfg.sampling
        self.steady_time = self.sim.time
        self.every = (self.steps_for_strain(s.interval_strain) if s.interval_strain is not None
                      else self.steps_for_time(s.interval_time))
        window_steps = (self.steps_for_strain(s.window_strain) if s.window_strain is not None
                        else self.steps_for_time(s.window_time))
        self.n_snap = max(2, int(round(window_steps / self.every)))
        self.writer = open_writer("w")
        self.writer.write(self.cell.snapshot_frame(self.sim.frame()))
        self.n_written, self.phase = 1, "sampling"

    def _step_sampling(self, open_writer):
        if self.n_written >= self.n_snap:
            self.phase = "done"
            return
        if self.writer is None:  # resumed during sampling
            self.writer = open_writer("a")
        steps0, t0 = self.sim.step_count, time.monotonic()
        self.stresses.append(self._chunk(self.every, "sampling"))
        self.sampling_steps += self.sim.step_count - steps0
        self.sampling_wall += time.monotonic() - t0
        self.writer.write(self.cell.snapshot_frame(self.sim.frame()))
        self.n_written += 1

    def close_writer(self) -> None:
        if self.writer is not None:
            writer, self.writer = self.writer, None
            writer.close()

    def sampled(self) -> dict:
        normal = float(np.mean([x["normal_stress"] for x in self.stresses]))
        shear = float(np.mean([x["shear_stress"] for x in self.stresses]))
        return {"n_snapshots": self.n_snap, "plate_normal_stress": normal,
                "pressure_error": abs(normal - self.P) / self.P,
                # Shear stress / normal stress on the top plate (None without plates).
                "plate_friction": shear / normal if math.isfinite(shear) and normal else None,
                "sampling_strain": (self.n_snap - 1) * self.every * self.sim.dt
                * self.shear_rate()}


def _check_output(out: Path, force: bool, resume: bool) -> None:
    run_json = out / "run.json"
    if run_json.exists() and not force:
        try:
            done = json.loads(run_json.read_text()).get("complete", False)
        except (OSError, ValueError):
            done = False
        if done:
            raise InputError("--out", str(out), "a folder without a complete run "
                                                "(use --force to overwrite)")
    if not resume and not force and checkpoint_paths(out / CHECKPOINTS):
        raise InputError("--out", str(out), "a folder without checkpoints of an unfinished run "
                                            "(use --resume to continue it, --force to start "
                                            "over)")


class _Checkpointer:
    """Writes the run's checkpoints (see :mod:`granmix.campaign.checkpoint`)."""

    def __init__(self, cfg: RunConfig, out: Path, run: ShearRun, sequence: int = 0):
        self.cfg, self.folder, self.run, self.sequence = cfg, out / CHECKPOINTS, run, sequence
        c = cfg.checkpoint
        self.schedule = CheckpointSchedule(c.every_steps, c.every_minutes, run.sim.step_count)
        self.wall0 = time.monotonic()
        self.wall_before = run.wall_time

    def elapsed(self) -> float:
        """Wall time of the run over all its sessions [s]."""
        return self.wall_before + time.monotonic() - self.wall0

    def write(self) -> Path:
        run = self.run
        run.wall_time = self.elapsed()
        self.sequence += 1
        path = write_checkpoint(self.folder, self.sequence, run.sim.export_state(),
                                {"servo_phase": run.servo_phase, **run.checkpoint_state()},
                                self.cfg.resolved(), keep=self.cfg.checkpoint.keep)
        self.schedule.mark(run.sim.step_count)
        return path


def _execute(run: ShearRun, checkpointer: _Checkpointer, stop: StopSignals, out: Path,
             stop_request=None) -> None:
    """Step the protocol to its end: checkpoints when due; on a signal (or when
    ``stop_request()`` returns a signal number: a sweep's stop request), one and stop."""
    attrs = run.cell.snapshot_attrs(run.cfg)

    def open_writer(mode):
        return SnapshotWriter(out / SNAPSHOTS, attrs if mode == "w" else None, mode=mode)

    def pause():
        """A safe point (between steps, or between the segments of a chunk)."""
        signum = stop.signum if stop.signum is not None or stop_request is None \
            else stop_request()
        if signum is not None:
            path = checkpointer.write()
            run.close_writer()
            name = signal.Signals(signum).name
            raise RunInterrupted(signum, (
                f"{name}: stopped at step {run.sim.step_count} ({run.phase}) after writing "
                f"{path}; continue with: granmix run CONFIG --out {out} --resume"))
        if checkpointer.schedule.due(run.sim.step_count):
            checkpointer.write()

    # Fixed, not from the checkpoint cadence: the split leaves the trajectory alone but adds
    # dt's to sim.time in other groupings (last-bit differences of the clock), so it must be the
    # same in every session of a run.
    run.segment_steps = SEGMENT_STEPS
    run.pause = pause
    while run.phase != "done":
        pause()
        run.step(open_writer)


def run_experiment(cfg: RunConfig, out, *, label: str = "", threads: int | None = None,
                   force: bool = False, resume: bool = False, quiet: bool = False,
                   handle_signals: bool = True, stop_request=None) -> dict:
    """Run one experiment into ``out`` (snapshots.h5, run.json); returns run.json's content.

    Checkpoints go to ``out/checkpoints`` (``cfg.checkpoint``); ``resume=True`` continues from
    the newest valid one (bit-identical snapshots for the same thread count). With
    ``handle_signals`` (main thread only), SIGINT/SIGTERM write a checkpoint at the next safe
    point (at most SEGMENT_STEPS steps away), close the snapshot file and raise
    :class:`RunInterrupted`; so does a ``stop_request()`` that returns a signal number. The
    checkpoints are
    deleted once run.json (written last, atomically) marks the run complete.
    """
    if cfg.engine.backend == "lammps":
        if resume:
            raise InputError("--resume", True, "numba backend runs only (LAMMPS has no "
                                                "granmix checkpoints)")
        _check_output(ensure_writable_dir(Path(out)), force, resume)
        from granmix.campaign.lammps_backend.run import run_lammps_experiment

        return run_lammps_experiment(cfg, out, mpi=cfg.engine.mpi, label=label, quiet=quiet)
    out = ensure_writable_dir(Path(out))
    _check_output(out, force, resume)
    with StopSignals(handle_signals) as stop:  # a signal while building stops at step 0
        cell = (build_bulk_cell(cfg, threads=threads) if cfg.cell.kind == "lees_edwards"
                else build_cell(cfg, threads=threads))
        progress = RunProgress(quiet=quiet, log=out / "run.log", plan=cfg.resolved())
        run = ShearRun(cfg, cell, progress)
        (out / "run.json").unlink(missing_ok=True)
        if resume:
            sequence = resume_run(run, cfg.resolved(), out / CHECKPOINTS, out / SNAPSHOTS,
                                  threads)
            resumed_from = run.sim.step_count
        else:
            shutil.rmtree(out / CHECKPOINTS, ignore_errors=True)
            (out / SNAPSHOTS).unlink(missing_ok=True)
            sequence, resumed_from = 0, None
        checkpointer = _Checkpointer(cfg, out, run, sequence)
        try:
            with progress:
                _execute(run, checkpointer, stop, out, stop_request)
        finally:
            run.close_writer()
    sampled = run.sampled()
    speed = cell.n_free * run.sampling_steps / max(run.sampling_wall, 1e-9)
    info = {
        "complete": True,
        "label": label,
        "config": cfg.resolved(),
        "versions": _versions(),
        "seed": cfg.seed,
        "wall_time": checkpointer.elapsed(),
        "restarts": run.restarts,
        "resumed_from_step": resumed_from,  # of this session (None: it ran from step 0)
        "steady": run.steady,
        "steady_time": run.steady_time,
        "steady_strain": run.steady_strain,
        "top_speed": run.V_target,
        "target_inertial_number": cfg.state.inertial_number,
        "pressure": run.P,
        "gap": run.gap,
        "D43": cell.D43,
        "rho_s": cell.rho_s,
        "k_n": cell.simulation.law.k_n,
        "dt": run.sim.dt,
        "t_c": run.sim.t_c,
        "n_particles": cell.n_free,
        "n_wall_particles": cell.n_frozen,
        "geometry": cfg.cell.kind,
        "mean_contact_number": run.sim.mean_contact_number(),
        "particle_steps_per_second": speed,
        **sampled,
    }
    if not math.isfinite(info["pressure_error"]):
        raise GranmixError("run: the top plate lost contact with the bed during sampling")
    atomic_write_json(out / "run.json", info)
    shutil.rmtree(out / CHECKPOINTS, ignore_errors=True)  # the run is complete: not needed
    return info
