"""One experiment from a RunConfig on the numba engine, with checkpoints (docs/protocol.md).

The cell (:mod:`granmix.campaign.cells`: plane shear or Lees-Edwards box) is the protocol's
driver; :class:`granmix.protocol.ProtocolRun` runs the protocol on it. ``engine.backend =
"lammps"`` hands the run to :mod:`granmix.campaign.backends.lammps`.

Nothing lost (docs/protocol.md#checkpoints): at every safe point of the protocol (between
steps, and between the engine calls of at most SEGMENT_STEPS steps inside a chunk), when
``checkpoint.every_steps`` time steps or ``checkpoint.every_minutes`` have passed, the run
writes a checkpoint (:mod:`.checkpoint`: engine state, protocol progress and, inside a chunk,
the chunk's own progress); on SIGINT/SIGTERM it writes one and stops (:mod:`.signals`). A
checkpoint only reads the state, so a run with checkpoints follows the same trajectory as one
without; ``resume=True`` reloads the newest valid one (:mod:`.resume`), drops any snapshot
written after it, and continues bit-identically (same thread count).
"""

from __future__ import annotations

import json
import platform
import shutil
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granmix import __version__
from granmix.campaign.cells import SnapshotSink, build_cell_of
from granmix.campaign.progress import RunProgress
from granmix.campaign.run.chained import start_from_neighbour
from granmix.campaign.run.checkpoint import FOLDER as CHECKPOINTS
from granmix.campaign.run.checkpoint import (
    CheckpointSchedule,
    checkpoint_paths,
    write_checkpoint,
    write_final_state,
)
from granmix.campaign.run.record import run_record
from granmix.campaign.run.resume import resume_run
from granmix.campaign.run.signals import RunInterrupted, StopSignals
from granmix.config.run import RunConfig
from granmix.core.errors import InputError
from granmix.protocol import ProtocolRun, ProtocolSpec
from granmix.protocol.machine import SEGMENT_STEPS
from granmix.snapshots.atomic import atomic_write_json, ensure_writable_dir

SNAPSHOTS = "snapshots.h5"


@dataclass
class RunHooks:
    """Observers of a run (tests, tools): ``after_step(run)`` after each protocol step,
    ``after_checkpoint(path, protocol_state)`` after each checkpoint written."""

    after_step: Callable[[ProtocolRun], None] | None = None
    after_checkpoint: Callable[[Path, dict], None] | None = None


def _versions() -> dict:
    import numba

    return {"granmix": __version__, "numpy": np.__version__, "numba": numba.__version__,
            "python": platform.python_version()}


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
    """Writes the run's checkpoints (see :mod:`granmix.campaign.run.checkpoint`)."""

    def __init__(self, cfg: RunConfig, out: Path, run: ProtocolRun, sequence: int = 0,
                 hooks: RunHooks | None = None):
        self.cfg, self.folder, self.run, self.sequence = cfg, out / CHECKPOINTS, run, sequence
        self.hooks = hooks or RunHooks()
        c = cfg.checkpoint
        self.schedule = CheckpointSchedule(c.every_steps, c.every_minutes, self.sim.step_count)
        self.wall0 = time.monotonic()
        self.wall_before = run.wall_time

    @property
    def sim(self):
        return self.run.driver.simulation

    def elapsed(self) -> float:
        """Wall time of the run over all its sessions [s]."""
        return self.wall_before + time.monotonic() - self.wall0

    def write(self) -> Path:
        run = self.run
        run.wall_time = self.elapsed()
        self.sequence += 1
        protocol = {"servo_phase": run.servo_phase, **run.checkpoint_state()}
        path = write_checkpoint(self.folder, self.sequence, self.sim.export_state(), protocol,
                                self.cfg.resolved(), keep=self.cfg.checkpoint.keep)
        self.schedule.mark(self.sim.step_count)
        if self.hooks.after_checkpoint is not None:
            self.hooks.after_checkpoint(path, protocol)
        return path


def bulk_measure(cell, cfg: RunConfig):
    """The bulk measures of the cell's state now, as ``granmix cg`` measures one snapshot
    (:func:`granmix.rheology.measures.snapshot_bulk`): what sampling to a target error and
    matching the target inertial number watch."""
    from granmix.rheology.measures import snapshot_bulk

    attrs = cell.snapshot_attrs(cfg)

    def measure() -> dict:
        return snapshot_bulk(cell.snapshot_frame(cell.simulation.frame()), attrs)

    return measure


def _execute(run: ProtocolRun, checkpointer: _Checkpointer, stop: StopSignals, out: Path,
             hooks: RunHooks, stop_request=None) -> None:
    """Step the protocol to its end: checkpoints when due; on a signal (or when
    ``stop_request()`` returns a signal number: a sweep's stop request), one and stop."""
    sink = run.driver.sink

    def pause():
        """A safe point (between steps, or between the segments of a chunk)."""
        signum = stop.signum if stop.signum is not None or stop_request is None \
            else stop_request()
        if signum is not None:
            path = checkpointer.write()
            sink.close()
            name = signal.Signals(signum).name
            raise RunInterrupted(signum, (
                f"{name}: stopped at step {checkpointer.sim.step_count} ({run.phase}) after "
                f"writing {path}; continue with: granmix run CONFIG --out {out} --resume"))
        if checkpointer.schedule.due(checkpointer.sim.step_count):
            checkpointer.write()

    # Fixed, not from the checkpoint cadence: the same split in every session of a run.
    run.segment_steps = SEGMENT_STEPS
    run.pause = pause
    while run.phase != "done":
        pause()
        run.step()
        if hooks.after_step is not None:
            hooks.after_step(run)


def run_experiment(cfg: RunConfig, out, *, label: str = "", threads: int | None = None,
                   force: bool = False, resume: bool = False, quiet: bool = False,
                   handle_signals: bool = True, hooks: RunHooks | None = None,
                   stop_request=None, start_state=None, started_from: str = "compaction",
                   keep_final_state: bool = False) -> dict:
    """Run one experiment into ``out`` (snapshots.h5, run.json); returns run.json's content.

    Checkpoints go to ``out/checkpoints`` (``cfg.checkpoint``); ``resume=True`` continues from
    the newest valid one (bit-identical snapshots for the same thread count). With
    ``handle_signals`` (main thread only), SIGINT/SIGTERM write a checkpoint at the next safe
    point (at most SEGMENT_STEPS steps away), close the snapshot file and raise
    :class:`RunInterrupted`; so does a ``stop_request()`` that returns a signal number. The
    checkpoints are deleted once run.json (written last, atomically) marks the run complete.

    A chained sweep's run (docs/protocol.md#chained-sweeps) gives ``start_state``, the
    neighbour's ``final_state.h5``: without ``resume`` it starts there, at the ramp, instead of
    compacting a fresh packing; ``started_from`` (the neighbour's job name, "compaction"
    otherwise) goes into run.json; ``keep_final_state`` writes ``out/final_state.h5`` before
    run.json, for the next run of the chain.
    """
    hooks = hooks or RunHooks()
    if cfg.engine.backend == "lammps":
        if resume:
            raise InputError("--resume", True, "numba backend runs only (the lammps backend "
                                                "writes no checkpoints)")
        _check_output(ensure_writable_dir(Path(out)), force, resume)
        from granmix.campaign.backends.lammps.run import run_lammps_experiment

        return run_lammps_experiment(cfg, out, mpi=cfg.engine.mpi, label=label)
    out = ensure_writable_dir(Path(out))
    _check_output(out, force, resume)
    with StopSignals(handle_signals) as stop:  # a signal while building stops at step 0
        cell = build_cell_of(cfg, threads=threads)
        cell.sink = SnapshotSink(out / SNAPSHOTS, cell.snapshot_attrs(cfg))
        progress = RunProgress(quiet=quiet, log=out / "run.log", plan=cfg.resolved())

        def on_chunk(phase, strain, pressure_error):
            progress.update(phase, strain, pressure_error, cell.simulation)

        run = ProtocolRun(ProtocolSpec.from_run_config(cfg, cell.D43, cell.rho_s), cell,
                          on_chunk, measure=bulk_measure(cell, cfg))
        (out / "run.json").unlink(missing_ok=True)
        if resume:
            sequence = resume_run(run, cfg.resolved(), out / CHECKPOINTS, out / SNAPSHOTS,
                                  threads)
            resumed_from = cell.simulation.step_count
        else:
            shutil.rmtree(out / CHECKPOINTS, ignore_errors=True)
            (out / SNAPSHOTS).unlink(missing_ok=True)
            sequence, resumed_from = 0, None
            if start_state is not None:
                start_from_neighbour(run, cfg.resolved(), start_state, threads)
        checkpointer = _Checkpointer(cfg, out, run, sequence, hooks)
        try:
            with progress:
                _execute(run, checkpointer, stop, out, hooks, stop_request)
        finally:
            cell.sink.close()
    result = run.result()
    engine = {"backend": "numba", "integrator": cfg.engine.integrator,
              "history": cfg.engine.contact.history, "threads": cell.simulation.threads}
    info = run_record(cfg, cell, result.to_json(), label=label, versions=_versions(),
                      engine=engine, wall_time=checkpointer.elapsed(), restarts=run.restarts,
                      sampling_steps=result.sampling_steps, sampling_wall=result.sampling_wall,
                      started_from=started_from)
    info["resumed_from_step"] = resumed_from  # of this session (None: it ran from step 0)
    if keep_final_state:
        write_final_state(out, cell.simulation.export_state(),
                          {"servo_phase": run.servo_phase, **run.checkpoint_state()},
                          cfg.resolved())
    atomic_write_json(out / "run.json", info)
    shutil.rmtree(out / CHECKPOINTS, ignore_errors=True)  # the run is complete: not needed
    return info
