"""Dask as the executor of a sweep (``granmix sweep --dask tcp://HOST:PORT | local:N``).

``Client.get_executor()`` is a ``concurrent.futures`` executor, so the sweep logic (resume,
results table, progress, retries) is the same code as with the local process pool. Dask itself
reschedules the tasks of a worker that dies (``distributed.scheduler.allowed-failures``, then
``KilledWorker``); the sweep retries a job once more on top of that, and a job that restarts
wipes its half-written folder first (:func:`granmix.campaign.jobs.execute_job`).

Threads: every job runs with one numba thread (``execute_job(threads=1)``), whatever the
cluster; a LocalCluster's workers also get one thread each and single-threaded BLAS/OpenMP in
their environment, so N workers use N cores and the results are bit-identical to the local pool
(the same kernels, the same seeds, the same summation order).
"""

from __future__ import annotations

from contextlib import contextmanager

from granmix.core.errors import InputError

# Environment of a LocalCluster's worker processes (set before numba is imported there).
WORKER_ENV = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
              "MKL_NUM_THREADS": "1"}
CONNECT_TIMEOUT = "20s"  # reaching a remote scheduler
CLOSE_TIMEOUT = 30  # [s] for the client and the cluster to shut down


def parse_local(spec: str) -> int:
    """N of ``local:N`` (N >= 1); InputError otherwise."""
    try:
        n = int(spec.split(":", 1)[1])
    except (IndexError, ValueError):
        n = 0
    if n < 1:
        raise InputError("--dask", spec, "local:N with N >= 1, or tcp://HOST:PORT")
    return n


@contextmanager
def dask_client(spec: str):
    """A ``dask.distributed.Client`` for ``spec``, closed (with its LocalCluster) on exit.

    ``local:N`` starts a LocalCluster of N single-threaded worker processes on the loopback
    interface (nannies restart a worker that dies); ``tcp://HOST:PORT`` connects to a running
    scheduler.
    """
    from dask.distributed import Client, LocalCluster

    cluster = None
    if spec.startswith("local:"):
        n = parse_local(spec)
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1", env=dict(WORKER_ENV))
        client = Client(cluster)
    elif spec.startswith("tcp://"):
        try:
            client = Client(spec, timeout=CONNECT_TIMEOUT)
        except OSError as exc:
            raise InputError("--dask", spec, f"a reachable Dask scheduler ({exc})") from None
    else:
        raise InputError("--dask", spec, "local:N or tcp://HOST:PORT")
    try:
        yield client
    finally:
        client.close(timeout=CLOSE_TIMEOUT)
        if cluster is not None:
            cluster.close(timeout=CLOSE_TIMEOUT)


@contextmanager
def dask_executor(spec: str):
    """Yield a ``concurrent.futures`` executor on the cluster of ``spec`` (see
    :func:`dask_client`); tasks are impure (every submission runs)."""
    with dask_client(spec) as client:
        yield client.get_executor(pure=False)
