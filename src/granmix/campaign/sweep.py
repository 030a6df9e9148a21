"""Run a sweep: every state point in its own job folder, in parallel, resumable.

The executor is any ``concurrent.futures.Executor``: a local process pool by default (one numba
thread per worker), or a Dask cluster's ``Client.get_executor()``. Job folders are named by
content (``runs/I0.1_<config hash>``, see :meth:`granmix.config.sweep.SweepConfig.run_configs`):
re-running a sweep skips the jobs that are complete and valid
(:func:`granmix.campaign.jobs.job_status`), resumes unfinished ones from their checkpoints and
runs the new ones; folders of points no longer in the sweep are reported as stale and left
alone. The results table is rewritten atomically after every finished job; ``sweep.log``
records every job's start, end, warnings and time. SIGINT / SIGTERM stop the sweep cleanly
(:mod:`granmix.campaign.interrupt`). In a chained sweep (``[sweep] chain = true``) a job starts
only once the job it starts from is complete (:mod:`granmix.campaign.chain`).
"""

from __future__ import annotations

import os
import time
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, wait
from contextlib import contextmanager
from multiprocessing import get_context
from pathlib import Path

import pandas as pd

from granmix.campaign.chain import JobQueue
from granmix.campaign.interrupt import (
    STOP_FILE,
    ParentSignals,
    StopRequest,
    SweepInterrupted,
    ignore_stop_signals,
)
from granmix.campaign.jobs import execute_job, job_status, results_row
from granmix.campaign.progress import SweepProgress, compile_notice
from granmix.config.sweep import SweepConfig
from granmix.core.errors import GranmixError
from granmix.snapshots.atomic import atomic_write_bytes, atomic_write_json, ensure_writable_dir

RUNS = "runs"
POLL_SECONDS = 0.1  # how often the parent looks for a signal while jobs run (a job shorter
#                    than this after a signal completes instead of stopping)
KILL_WAIT_SECONDS = 10.0  # for killed workers to be reaped


@contextmanager
def _single_threaded_children():
    """Spawned workers inherit the environment: one numba / BLAS thread each."""
    keys = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")
    old = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: "1" for k in keys})
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def local_executor(workers: int | None = None) -> ProcessPoolExecutor:
    """A process pool of ``workers`` (default: the number of cores), spawned fresh; the workers
    ignore SIGINT / SIGTERM (the parent stops them through the stop request)."""
    workers = workers or os.cpu_count() or 1
    with _single_threaded_children():
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"),
                                   initializer=ignore_stop_signals)
        # Start the workers now, while the single-thread environment is in place.
        list(pool.map(int, range(workers)))
    return pool


def kill_workers(pool: ProcessPoolExecutor) -> None:
    """Second signal: kill the pool's worker processes and reap them (``_processes`` is the
    pool's own table of them: the only handle ProcessPoolExecutor has)."""
    procs = list(getattr(pool, "_processes", {}).values())
    for p in procs:
        p.kill()
    for p in procs:
        p.join(KILL_WAIT_SECONDS)


def write_results(out_dir: Path, rows: list[dict]) -> pd.DataFrame:
    """Write ``results.parquet`` and ``results.csv`` atomically; returns the table."""
    table = pd.DataFrame(rows)
    if len(table):
        table = table.sort_values("job").reset_index(drop=True)
    atomic_write_bytes(out_dir / "results.csv", table.to_csv(index=False).encode())
    atomic_write_bytes(out_dir / "results.parquet", table.to_parquet(index=False))
    return table


def plan(sweep: SweepConfig, out_dir: Path) -> list[tuple[Path, dict, str]]:
    """(job folder, resolved config, status) for every point of the sweep."""
    jobs = []
    for name, cfg in sweep.run_configs():
        path = out_dir / RUNS / name
        resolved = cfg.resolved()
        jobs.append((path, resolved, job_status(path, resolved, sweep.sweep.chain)))
    return jobs


def job_arguments(sweep: SweepConfig, starts: dict[str, str | None],
                  path: Path) -> tuple[bool, str | None]:
    """(chained, folder it starts from) of a job of ``sweep``: the last two arguments of
    :func:`granmix.campaign.jobs.execute_job`. ``starts`` is ``sweep.chain_starts()``, built
    once per sweep (it validates every point's config)."""
    start = starts.get(path.name)
    return sweep.sweep.chain, (str(path.parent / start) if start else None)


def stale_folders(out_dir: Path, jobs) -> list[str]:
    """Job folders under ``runs/`` that belong to no point of this sweep (an edited list, an
    edited config): reported, never read into the results, never deleted."""
    runs = Path(out_dir) / RUNS
    names = {p.name for p, _, _ in jobs}
    return sorted(p.name for p in runs.iterdir() if p.is_dir() and p.name not in names) \
        if runs.is_dir() else []


def stop_message(signum: int, interrupted: dict[str, int | None], at_once: bool) -> str:
    import signal

    name = signal.Signals(signum).name
    head = (f"{name} twice: stopped at once (workers killed); every checkpoint written "
            "before is intact" if at_once else f"{name}: the sweep stopped cleanly")
    lines = [head]
    for job, step in sorted(interrupted.items()):
        lines.append(f"  {job}: " + (f"checkpoint at step {step}" if step is not None
                                     else "not started"))
    return "\n".join(lines)


def run_sweep(sweep: SweepConfig, out_dir, *, workers: int | None = None,
              executor: Executor | None = None, quiet: bool = False,
              max_retries: int = 1) -> pd.DataFrame:
    """Run (or resume) a sweep into ``out_dir``; returns the results table.

    Parameters
    ----------
    workers : local pool size (default: number of cores); ignored when ``executor`` is given
    executor : any concurrent.futures executor (e.g. ``dask.distributed.Client.get_executor()``)
    max_retries : reruns of a job whose worker died or raised, before the sweep reports it

    Raises
    ------
    SweepInterrupted
        SIGINT / SIGTERM arrived (see :mod:`granmix.campaign.interrupt`); the table of the jobs
        finished so far is written.
    """
    out_dir = ensure_writable_dir(Path(out_dir))
    (out_dir / RUNS).mkdir(exist_ok=True)
    atomic_write_json(out_dir / "sweep.json", sweep.model_dump(mode="json"))
    jobs = plan(sweep, out_dir)
    stop = StopRequest(out_dir / STOP_FILE)
    stop.clear()  # of an earlier session killed before it could remove it
    rows = {p.name: results_row(p) for p, _, s in jobs if s == "complete"}
    todo = [(p, c) for p, c, s in jobs if s != "complete"]
    label = sweep.sweep.label
    starts = sweep.chain_starts()
    queue = JobQueue([p.name for p, _ in todo], starts, rows)
    cfg_of = {p.name: (p, c) for p, c in todo}
    n_slots = (workers or os.cpu_count() or 1) if executor is None else len(todo) or 1
    if starts:  # each chain runs one job at a time
        n_slots = min(n_slots, sweep.sweep.chains)
    failures: dict[str, str] = {}
    interrupted: dict[str, int | None] = {}
    start = time.monotonic()
    progress = SweepProgress(len(jobs), len(rows), n_slots, quiet=quiet,
                             log=out_dir / "sweep.log")
    stale = stale_folders(out_dir, jobs)
    at_once = False
    with ParentSignals() as signals, progress:
        progress.log(f"sweep {label!r}: {len(jobs)} points, {len(rows)} complete, "
                     f"{len(todo)} to run")
        for name in stale:
            progress.note(f"stale: {RUNS}/{name} is no point of this sweep (left as it is, "
                          "not in the results)")
        if todo and (wide := sweep.sweep.chain_step_note()):
            progress.note(wide)
        if todo:
            compile_notice(out_dir / "sweep.log", quiet=quiet)
        own = executor is None and bool(todo)
        pool = local_executor(n_slots if starts else workers) if own else executor
        try:
            attempts = {p.name: 0 for p, _ in todo}

            def submit(path, cfg):
                progress.log(f"start {path.name}")
                return pool.submit(execute_job, str(path), cfg, label, 1, str(stop.path),
                                   *job_arguments(sweep, starts, path))

            pending = {}

            def submit_ready():
                for name in queue.ready():
                    p, c = cfg_of[name]
                    pending[submit(p, c)] = (p, c, time.monotonic())

            submit_ready()
            while pending:
                done, _ = wait(list(pending), timeout=POLL_SECONDS,
                               return_when=FIRST_COMPLETED)
                if signals.signum is not None and stop() is None:
                    stop.request(signals.signum)
                    progress.note("stopping: every running job checkpoints at its next safe "
                                  "point")
                    for fut in list(pending):
                        if fut.cancel():
                            interrupted[pending.pop(fut)[0].name] = None
                for fut in done:
                    if fut not in pending:
                        continue
                    path, cfg, t0 = pending.pop(fut)
                    try:
                        row = fut.result()
                    except Exception as exc:  # a dead worker or a failed run: retry it
                        attempts[path.name] += 1
                        why = f"{type(exc).__name__}: {exc}"
                        progress.log(f"failed {path.name} (attempt {attempts[path.name]}): "
                                     f"{why}")
                        if attempts[path.name] <= max_retries and stop() is None:
                            pending[submit(path, cfg)] = (path, cfg, time.monotonic())
                        else:
                            failures[path.name] = why
                            for later in queue.failed(path.name):
                                failures[later] = f"not run: it starts from {path.name}"
                        continue
                    if "interrupted" in row:
                        interrupted[path.name] = row.get("step")
                        progress.log(f"interrupted {path.name} at step {row.get('step')}")
                        continue
                    rows[path.name] = row
                    took = time.monotonic() - t0
                    warn = f"; WARNING: {row['warnings']}" if row.get("warnings") else ""
                    progress.note(f"done {path.name} in {took:.0f} s{warn}")
                    write_results(out_dir, list(rows.values()))
                    queue.finished(path.name)
                    if stop() is None:
                        submit_ready()
                progress.update(len(rows), min(len(pending), n_slots), len(pending))
        except KeyboardInterrupt:  # a second signal: stop at once
            at_once = True
            if own:
                kill_workers(pool)
            interrupted.update({p.name: None for p, _, _ in pending.values()
                                if p.name not in interrupted})
        finally:
            if own:
                pool.shutdown(wait=not at_once, cancel_futures=True)
        # Chained jobs a stop kept from starting (their neighbour did not finish).
        interrupted.update({name: None for name in queue.waiting if name not in failures})
    stop.clear()
    table = write_results(out_dir, list(rows.values()))
    wall = time.monotonic() - start
    atomic_write_json(out_dir / "sweep_status.json", {
        "complete": len(rows), "failed": failures, "wall_seconds": wall, "stale": stale,
        "interrupted": interrupted if signals.signum is not None else {},
        "warnings": {r["job"]: r["warnings"] for r in rows.values() if r.get("warnings")}})
    progress.log(f"sweep ended after {wall:.1f} s: {len(rows)}/{len(jobs)} complete, "
                 f"{len(failures)} failed, {len(interrupted)} interrupted")
    if signals.signum is not None:
        message = stop_message(signals.signum, interrupted, at_once)
        progress.log(message.replace("\n", " |"))
        raise SweepInterrupted(signals.signum, message, at_once=at_once)
    if failures:
        lines = [f"{name}: {why}" for name, why in failures.items()]
        raise GranmixError("sweep: these runs failed (rerun the same command to retry them):\n"
                           + "\n".join(lines))
    return table
