"""Job folders of a sweep: layout, completeness check, and the job function workers execute.

A job folder holds ``config.json`` (the resolved run config), ``snapshots.h5`` and ``run.json``
(written by the run, ``run.json`` last and atomically, with ``"complete": true``), then
``profiles.nc`` and ``summary.json`` from coarse graining. A job is *complete* only when all of
them are present and readable and its config hash matches; anything else is rerun from scratch,
so an interrupted sweep loses at most the runs that were in flight.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Literal

from granmix.campaign.run.resume import comparable_config
from granmix.snapshots import open_snapshots
from granmix.snapshots.atomic import atomic_write_json

JobStatus = Literal["complete", "missing", "corrupt"]
MEASURES = ("mu", "mu_3d", "tau_over_P", "P", "phi", "I", "Theta", "T", "gammadot")


def _read_json(path: Path) -> dict | None:
    try:
        with open(path) as fh:
            data = json.load(fh)
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def job_status(job_dir: Path, config: dict | None = None) -> JobStatus:
    """'complete', 'missing' (never started) or 'corrupt' (anything unfinished or unreadable)."""
    job_dir = Path(job_dir)
    if not job_dir.exists() or not any(job_dir.iterdir()):
        return "missing"
    run = _read_json(job_dir / "run.json")
    summary = _read_json(job_dir / "summary.json")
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
    except Exception:  # any unreadable file means: rerun this job
        return "corrupt"
    return "complete"


def results_row(job_dir: Path) -> dict:
    """One row of the results table from a complete job folder."""
    run = _read_json(job_dir / "run.json") or {}
    summary = _read_json(job_dir / "summary.json") or {}
    row = {"job": job_dir.name}
    for key in ("label", "top_speed", "target_inertial_number", "pressure", "pressure_error",
                "steady", "steady_time", "particle_steps_per_second", "n_particles"):
        row[key] = run.get(key)
    for k in MEASURES:
        entry = summary.get(k, {})
        row[k] = entry.get("value")
        row[f"{k}_stderr"] = entry.get("stderr")
    return row


def execute_job(job_dir: str, config: dict, label: str = "", threads: int = 1) -> dict:
    """Run one job to completion (DEM run, then coarse graining) unless already complete.

    Executed in worker processes (local pool or Dask): takes and returns plain data only.
    """
    from granmix.campaign.run.experiment import run_experiment
    from granmix.config.run import RunConfig
    from granmix.rheology.measures import coarse_grain_run

    path = Path(job_dir)
    if job_status(path, config) == "complete":
        return results_row(path)
    if path.exists():
        shutil.rmtree(path)
    path.mkdir(parents=True)
    atomic_write_json(path / "config.json", config)
    cfg = RunConfig.model_validate(config)
    run_experiment(cfg, path, label=label, threads=threads, quiet=True)
    coarse_grain_run(path)
    return results_row(path)
