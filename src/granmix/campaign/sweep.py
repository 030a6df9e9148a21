"""Run a sweep: every state point in its own job folder, in parallel, resumable.

The executor is any ``concurrent.futures.Executor``: a local process pool by default (one numba
thread per worker), or a Dask cluster's ``Client.get_executor()``. Re-running the same sweep
skips jobs that are complete and valid (:func:`granmix.campaign.jobs.job_status`) and reruns the
rest; the results table is rewritten atomically after every finished job.
"""

from __future__ import annotations

import os
import time
from concurrent.futures import FIRST_COMPLETED, Executor, ProcessPoolExecutor, wait
from contextlib import contextmanager
from multiprocessing import get_context
from pathlib import Path

import pandas as pd
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from granmix.campaign.jobs import execute_job, job_status, results_row
from granmix.config.sweep import SweepConfig
from granmix.core.errors import GranmixError
from granmix.snapshots.atomic import atomic_write_bytes, atomic_write_json, ensure_writable_dir

RUNS = "runs"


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
    """A process pool of ``workers`` (default: the number of cores), spawned fresh."""
    workers = workers or os.cpu_count() or 1
    with _single_threaded_children():
        pool = ProcessPoolExecutor(max_workers=workers, mp_context=get_context("spawn"))
        # Start the workers now, while the single-thread environment is in place.
        list(pool.map(int, range(workers)))
    return pool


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
        jobs.append((path, resolved, job_status(path, resolved)))
    return jobs


def run_sweep(sweep: SweepConfig, out_dir, *, workers: int | None = None,
              executor: Executor | None = None, quiet: bool = False,
              max_retries: int = 1) -> pd.DataFrame:
    """Run (or resume) a sweep into ``out_dir``; returns the results table.

    Parameters
    ----------
    workers : local pool size (default: number of cores); ignored when ``executor`` is given
    executor : any concurrent.futures executor (e.g. ``dask.distributed.Client.get_executor()``)
    max_retries : reruns of a job whose worker died or raised, before the sweep reports it
    """
    out_dir = ensure_writable_dir(Path(out_dir))
    (out_dir / RUNS).mkdir(exist_ok=True)
    atomic_write_json(out_dir / "sweep.json", sweep.model_dump(mode="json"))
    jobs = plan(sweep, out_dir)
    rows = {p.name: results_row(p) for p, _, s in jobs if s == "complete"}
    todo = [(p, c) for p, c, s in jobs if s != "complete"]
    label = sweep.sweep.label
    own = executor is None and bool(todo)
    pool = local_executor(workers) if own else executor
    n_slots = workers or os.cpu_count() or 1
    failures: dict[str, str] = {}
    start = time.monotonic()
    try:
        with Progress(TextColumn("[bold]sweep[/] {task.description}"), BarColumn(),
                      TextColumn("{task.completed}/{task.total} done"),
                      TimeElapsedColumn(), TimeRemainingColumn(), disable=quiet) as progress:
            task = progress.add_task(f"{min(len(todo), n_slots)} running, {len(todo)} left",
                                     total=len(jobs), completed=len(rows))
            attempts = {p.name: 0 for p, _ in todo}
            pending = {pool.submit(execute_job, str(p), c, label): (p, c) for p, c in todo}
            while pending:
                done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
                for fut in done:
                    path, cfg = pending.pop(fut)
                    try:
                        rows[path.name] = fut.result()
                    except Exception as exc:  # a dead worker or a failed run: retry it
                        attempts[path.name] += 1
                        if attempts[path.name] <= max_retries:
                            pending[pool.submit(execute_job, str(path), cfg, label)] = (path, cfg)
                        else:
                            failures[path.name] = f"{type(exc).__name__}: {exc}"
                        continue
                    write_results(out_dir, list(rows.values()))
                progress.update(task, completed=len(rows),
                                description=f"{min(len(pending), n_slots)} running, "
                                            f"{len(pending)} left")
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    table = write_results(out_dir, list(rows.values()))
    atomic_write_json(out_dir / "sweep_status.json", {
        "complete": len(rows), "failed": failures, "wall_seconds": time.monotonic() - start})
    if failures:
        lines = [f"{name}: {why}" for name, why in failures.items()]
        raise GranmixError("sweep: these runs failed (rerun the same command to retry them):\n"
                           + "\n".join(lines))
    return table
