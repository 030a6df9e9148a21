"""Run every sweep config of a folder as one campaign: one job queue, one pool, resumable.

Layout of the campaign folder (docs/campaign.md)::

    DIR/campaign.json            profile, source folder, the sweeps (their config stems)
    DIR/sweeps/<stem>/           one sweep folder per config, as ``granmix sweep`` writes it
                                 (sweep.json, runs/<job>/..., results.parquet/.csv)
    DIR/sweeps/<stem>/runs/<job>/profile.json   the profile and what it changed, per run
    DIR/campaign.parquet, .csv   every run's row with its sweep label and mixture descriptors
    DIR/campaign_status.json     complete, ran, skipped, failed (per job), wall time

The jobs are the sweeps' own (:func:`granmix.campaign.sweep.plan`), run by
:func:`granmix.campaign.jobs.execute_job` on one executor; the resume rules are the sweep's: a
complete job whose config matches is kept, anything else is rerun, so a campaign killed at any
moment loses at most the jobs in flight. A folder started with one profile refuses another.
"""

from __future__ import annotations

import json
import os
import time
from concurrent.futures import FIRST_COMPLETED, Executor, wait
from pathlib import Path

import pandas as pd
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from granmix.campaign.chain import JobQueue
from granmix.campaign.interrupt import STOP_FILE, ParentSignals, StopRequest, SweepInterrupted
from granmix.campaign.jobs import execute_job, results_row
from granmix.campaign.profiles import apply_profile, profile_includes
from granmix.campaign.sweep import (
    POLL_SECONDS,
    job_arguments,
    kill_workers,
    local_executor,
    plan,
    stop_message,
    write_results,
)
from granmix.config.mixture import read_toml
from granmix.config.sweep import SweepConfig
from granmix.core.errors import GranmixError, InputError
from granmix.rheology.calibration_table import mixture_descriptors
from granmix.snapshots.atomic import atomic_write_bytes, atomic_write_json, ensure_writable_dir

SWEEPS = "sweeps"
PROFILE_FILE = "profile.json"


def load_campaign(folder) -> list[tuple[str, SweepConfig]]:
    """(config stem, sweep) for every ``*.toml`` with a ``[sweep]`` table in ``folder``."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError("FOLDER", str(folder), "a folder of sweep configs (*.toml)")
    out = []
    for path in sorted(folder.glob("*.toml")):
        data = read_toml(path)
        if "sweep" in data:
            out.append((path.stem, SweepConfig.from_dict(data, str(path))))
    if not out:
        raise InputError("FOLDER", str(folder), "a folder with sweep configs ([sweep] tables)")
    return out


def run_campaign_job(job_dir: str, config: dict, label: str, profile: dict,
                     stop_file: str | None = None, chained: bool = False,
                     start_from: str | None = None) -> dict:
    """One job of a campaign (executed in a worker): the sweep's job, then its profile echo."""
    row = execute_job(job_dir, config, label, 1, stop_file, chained=chained,
                      start_from=start_from)
    if "interrupted" not in row:  # a stopped job may have no folder yet
        atomic_write_json(Path(job_dir) / PROFILE_FILE, profile)
    return row


def _start_folder(out: Path, folder: Path, profile: str, stems: list[str]) -> None:
    try:
        meta = json.loads((out / "campaign.json").read_text())
    except (OSError, ValueError):
        meta = None  # a new folder (or an unreadable record: rewritten below)
    if isinstance(meta, dict) and meta.get("profile") != profile:
        raise InputError("--profile", profile, f"{meta.get('profile')!r}, the profile {out} "
                         "was started with (or another --out)")
    atomic_write_json(out / "campaign.json", {"profile": profile, "folder": str(folder),
                                              "sweeps": stems})


def write_campaign_table(out: Path, rows: list[dict]) -> pd.DataFrame:
    """DIR/campaign.parquet and .csv, sorted by sweep config and job."""
    table = pd.DataFrame(rows)
    if len(table):
        table = table.sort_values(["sweep_config", "job"]).reset_index(drop=True)
    atomic_write_bytes(out / "campaign.csv", table.to_csv(index=False).encode())
    atomic_write_bytes(out / "campaign.parquet", table.to_parquet(index=False))
    return table


def run_campaign(folder, out, *, profile: str = "paper", workers: int | None = None,
                 executor: Executor | None = None, quiet: bool = False,
                 max_retries: int = 1) -> pd.DataFrame:
    """Run (or resume) every sweep of ``folder`` into ``out``; returns the campaign table."""
    folder, out = Path(folder), ensure_writable_dir(Path(out))
    sweeps = []
    for stem, sweep in load_campaign(folder):
        if not profile_includes(profile, stem):
            continue
        shrunk, changes = apply_profile(sweep, profile)
        sweeps.append((stem, shrunk, changes))
    _start_folder(out, folder, profile, [s for s, _, _ in sweeps])

    jobs, extra = [], {}  # extra: the campaign columns of each sweep's rows
    after, chain_args = {}, {}  # chained sweeps: what each job starts from
    for stem, sweep, changes in sweeps:
        sdir = out / SWEEPS / stem
        (sdir / "runs").mkdir(parents=True, exist_ok=True)
        atomic_write_json(sdir / "sweep.json", sweep.model_dump(mode="json"))
        label = sweep.sweep.label or stem
        mixture = sweep.run_configs()[0][1].mixture.to_mixture(folder)
        extra[stem] = {"sweep": label, "sweep_config": stem, "profile": profile,
                       **mixture_descriptors(mixture)}
        echo = {"profile": profile, "changes": changes}
        starts = sweep.chain_starts()
        for name, start in starts.items():
            after[(stem, name)] = (stem, start) if start else None
        for path, cfg, status in plan(sweep, sdir):
            jobs.append((stem, label, path, cfg, status, echo))
            chain_args[(stem, path.name)] = job_arguments(sweep, starts, path)

    rows: dict[tuple[str, str], dict] = {
        (stem, p.name): results_row(p) for stem, _, p, _, s, _ in jobs if s == "complete"}
    skipped = sorted(f"{stem}/{name}" for stem, name in rows)
    todo = [j for j in jobs if j[4] != "complete"]
    n_slots = workers or os.cpu_count() or 1
    stop = StopRequest(out / STOP_FILE)
    stop.clear()  # of an earlier session killed before it could remove it
    failures: dict[str, str] = {}
    interrupted: dict[str, int | None] = {}
    ran: list[str] = []
    start = time.monotonic()
    at_once = False

    def write_tables(stem=None):
        for s in ([stem] if stem else extra):
            write_results(out / SWEEPS / s, [r for (k, _), r in rows.items() if k == s])
        return write_campaign_table(out, [{**extra[k], **r} for (k, _), r in rows.items()])

    # SIGINT / SIGTERM as for a sweep (granmix.campaign.interrupt): the first makes every
    # running job checkpoint and return, the second kills the workers at once.
    with ParentSignals() as signals:
        own = executor is None and bool(todo)
        pool = local_executor(workers) if own else executor
        attempts = {(j[0], j[2].name): 0 for j in todo}
        job_of = {(j[0], j[2].name): j for j in todo}
        queue = JobQueue(list(job_of), after, rows)
        pending = {}
        try:
            with Progress(TextColumn("[bold]campaign[/] {task.description}"), BarColumn(),
                          TextColumn("{task.completed}/{task.total} done"),
                          TimeElapsedColumn(), TimeRemainingColumn(),
                          disable=quiet) as progress:
                def describe(pending):
                    running = min(len(pending), n_slots)
                    return f"{running} running, {len(pending) - running} queued, " \
                           f"{len(failures)} failed"

                def submit(job):
                    return pool.submit(run_campaign_job, str(job[2]), job[3], job[1], job[5],
                                       str(stop.path), *chain_args[(job[0], job[2].name)])

                def submit_ready():
                    for key in queue.ready():
                        pending[submit(job_of[key])] = job_of[key]

                submit_ready()
                task = progress.add_task(describe(pending), total=len(jobs),
                                         completed=len(rows))
                while pending:
                    done, _ = wait(list(pending), timeout=POLL_SECONDS,
                                   return_when=FIRST_COMPLETED)
                    if signals.signum is not None and stop() is None:
                        stop.request(signals.signum)
                        for fut in list(pending):
                            if fut.cancel():
                                job = pending.pop(fut)
                                interrupted[f"{job[0]}/{job[2].name}"] = None
                    for fut in done:
                        if fut not in pending:
                            continue
                        job = pending.pop(fut)
                        stem, label, path, cfg, _, echo = job
                        key = (stem, path.name)
                        try:
                            row = fut.result()
                        except Exception as exc:  # a dead worker or a failed run: retry it
                            attempts[key] += 1
                            if attempts[key] <= max_retries and stop() is None:
                                pending[submit(job)] = job
                            else:
                                failures[f"{stem}/{path.name}"] = \
                                    f"{type(exc).__name__}: {exc}"
                                for later in queue.failed(key):
                                    failures[f"{later[0]}/{later[1]}"] = \
                                        f"not run: it starts from {path.name}"
                            continue
                        if "interrupted" in row:
                            interrupted[f"{stem}/{path.name}"] = row.get("step")
                            continue
                        rows[key] = row
                        ran.append(f"{stem}/{path.name}")
                        write_tables(stem)
                        queue.finished(key)
                        if stop() is None:
                            submit_ready()
                    progress.update(task, completed=len(rows), description=describe(pending))
        except KeyboardInterrupt:  # a second signal: stop at once
            at_once = True
            if own:
                kill_workers(pool)
            interrupted.update({f"{j[0]}/{j[2].name}": None for j in pending.values()})
        finally:
            if own:
                pool.shutdown(wait=not at_once, cancel_futures=True)
        if signals.signum is not None:  # chained jobs a stop kept from starting
            interrupted.update({f"{k[0]}/{k[1]}": None for k in queue.waiting
                                if f"{k[0]}/{k[1]}" not in failures})
    stop.clear()
    table = write_tables()
    atomic_write_json(out / "campaign_status.json", {
        "profile": profile, "complete": len(rows), "total": len(jobs), "ran": sorted(ran),
        "skipped": skipped, "failed": failures, "wall_seconds": time.monotonic() - start,
        "interrupted": interrupted if signals.signum is not None else {}})
    if signals.signum is not None:
        raise SweepInterrupted(signals.signum, stop_message(signals.signum, interrupted,
                                                            at_once), at_once=at_once)
    if failures:
        lines = [f"{name}: {why}" for name, why in failures.items()]
        raise GranmixError("campaign: these runs failed (rerun the same command to retry "
                           "them):\n" + "\n".join(lines))
    return table
