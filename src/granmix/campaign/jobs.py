"""Job folders of a sweep: layout, completeness check, and the job function workers execute.

A job folder holds ``config.json`` (the resolved run config), ``snapshots.h5`` and ``run.json``
(written by the run, ``run.json`` last and atomically, with ``"complete": true``), then
``profiles.nc`` and ``summary.json`` from coarse graining. A job is *complete* only when all of
them are present and readable and its config hash matches. An unfinished job whose folder holds
checkpoints of the same config continues from the newest valid one (run.json then records
``resumed_from_step``); anything else is rerun from scratch.

A job of a chained sweep (docs/protocol.md#chained-sweeps) also keeps ``final_state.h5``, the
state the next job of the chain starts from (part of being complete), and, when it is not the
chain's first, starts from its neighbour's (``start_from``) unless it resumes its own
checkpoints.
"""

from __future__ import annotations

import shutil
from pathlib import Path
from typing import Literal

from granmix.campaign.interrupt import StopRequest
from granmix.campaign.progress import log_run_summary
from granmix.campaign.run.checkpoint import FINAL_STATE, checkpoint_paths, read_checkpoint
from granmix.campaign.run.checkpoint import FOLDER as CHECKPOINTS
from granmix.campaign.run.resume import comparable_config
from granmix.rheology.quality import run_warnings
from granmix.snapshots import open_snapshots
from granmix.snapshots.atomic import atomic_write_json, read_json_object

JobStatus = Literal["complete", "missing", "corrupt"]
MEASURES = ("mu", "mu_3d", "tau_over_P", "P", "phi", "I", "Theta", "T", "gammadot")


def job_status(job_dir: Path, config: dict | None = None, chained: bool = False) -> JobStatus:
    """'complete', 'missing' (never started) or 'corrupt' (anything unfinished or unreadable;
    for a job of a chained sweep also: no readable final state)."""
    job_dir = Path(job_dir)
    if not job_dir.exists() or not any(job_dir.iterdir()):
        return "missing"
    run = read_json_object(job_dir / "run.json")
    summary = read_json_object(job_dir / "summary.json")
    if run is None or not run.get("complete") or summary is None:
        return "corrupt"
    if config is not None and comparable_config(run.get("config") or {}) != \
            comparable_config(config):
        return "corrupt"
    if any(not isinstance(summary.get(k), dict) for k in MEASURES):
        return "corrupt"
    try:
        with open_snapshots(job_dir / "snapshots.h5") as snaps:
            if len(snaps) != run.get("n_snapshots", -1):
                return "corrupt"
        if chained:
            read_checkpoint(job_dir / FINAL_STATE)
    except Exception:  # any unreadable file means: rerun this job
        return "corrupt"
    return "complete"


#: Results-table columns read from the wall clock: the only ones in which two runs of the same
#: job (another machine load, pool or resume) may differ.
TIMING_COLUMNS = ("particle_steps_per_second", "wall_time")


def results_row(job_dir: Path) -> dict:
    """One row of the results table from a complete job folder."""
    run = read_json_object(job_dir / "run.json") or {}
    summary = read_json_object(job_dir / "summary.json") or {}
    row = {"job": job_dir.name}
    for key in ("label", "top_speed", "target_inertial_number", "pressure", "pressure_error",
                "steady", "steady_time", "particle_steps_per_second", "n_particles",
                "sampling_ended_by", "sampling_strain", "transient_snapshots", "started_from",
                "seed", "wall_time"):
        row[key] = run.get(key)
    for k in MEASURES:
        entry = summary.get(k, {})
        row[k] = entry.get("value")
        row[f"{k}_stderr"] = entry.get("stderr")
    for k in ("mu", "phi"):  # how far the error bars hold (docs/measures.md#errors)
        row[f"{k}_effective_samples"] = summary.get(k, {}).get("effective_samples")
    # Structure measures (bond order, profile shape): optional, so that a folder coarse-grained
    # before they were measured stays complete.
    order = summary.get("q6_bar")
    row["q6_bar"] = order.get("value") if isinstance(order, dict) else None
    shape = summary.get("velocity_profile")
    row["profile_r2"] = shape.get("r2") if isinstance(shape, dict) else None
    row["warnings"] = "; ".join(run_warnings(row))
    return row


def resumable(job_dir: Path, config: dict) -> bool:
    """Whether an unfinished job folder holds checkpoints of this config (see
    :func:`granmix.campaign.run.resume.comparable_config`: the cadence may differ)."""
    stored = read_json_object(job_dir / "config.json")
    return (stored is not None and comparable_config(stored) == comparable_config(config)
            and bool(checkpoint_paths(job_dir / CHECKPOINTS)))


def _checkpoint_step(job_dir: Path) -> int | None:
    """Time step of the newest checkpoint in a job folder (None if there is none)."""
    import h5py

    found = checkpoint_paths(job_dir / CHECKPOINTS)
    if not found:
        return None
    with h5py.File(found[-1][1], "r") as fh:
        return int(fh["engine"].attrs["step_count"])


def execute_job(job_dir: str, config: dict, label: str = "", threads: int = 1,
                stop_file: str | None = None, chained: bool = False,
                start_from: str | None = None) -> dict:
    """Run one job to completion (DEM run, then coarse graining) unless already complete.

    Executed in worker processes (local pool or Dask): takes and returns plain data only.
    An unfinished job with checkpoints of this config resumes from the newest valid one. With
    ``stop_file`` (the sweep's :class:`~granmix.campaign.interrupt.StopRequest`), a stop asked
    for makes the run checkpoint at its next safe point and return
    ``{"job", "interrupted": signal number, "step": step saved}`` instead of a results row.
    ``chained``: a job of a chained sweep (keeps its final state); ``start_from``: the folder
    of the complete job it starts from (None: the chain's first, from compaction).
    """
    from granmix.campaign.run.experiment import run_experiment
    from granmix.campaign.run.signals import RunInterrupted
    from granmix.config.run import RunConfig
    from granmix.core.errors import InputError
    from granmix.rheology.measures import coarse_grain_run

    path = Path(job_dir)
    stop = StopRequest(stop_file) if stop_file else None
    if job_status(path, config, chained) == "complete":
        return results_row(path)
    if stop is not None and stop() is not None:
        return {"job": path.name, "interrupted": stop(), "step": _checkpoint_step(path)}
    resume = resumable(path, config)
    if not resume:
        _start_afresh(path, config)
    cfg = RunConfig.model_validate(config)
    run = dict(label=label, threads=threads, quiet=True, handle_signals=False,
               stop_request=stop, keep_final_state=chained)
    if start_from is not None:
        run.update(start_state=Path(start_from) / FINAL_STATE,
                   started_from=Path(start_from).name)
    try:
        try:
            run_experiment(cfg, path, resume=resume, **run)
        except InputError:
            if not resume:
                raise
            _start_afresh(path, config)  # no usable checkpoint after all: from its start
            run_experiment(cfg, path, **run)
    except RunInterrupted as exc:
        return {"job": path.name, "interrupted": exc.signum, "step": _checkpoint_step(path)}
    coarse_grain_run(path)
    row = results_row(path)
    log_run_summary(path / "run.log", read_json_object(path / "run.json") or {}, run_warnings(row))
    return row


def _start_afresh(path: Path, config: dict) -> None:
    if path.exists():
        shutil.rmtree(path)
    path.mkdir(parents=True)
    atomic_write_json(path / "config.json", config)
