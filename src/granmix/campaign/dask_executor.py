"""Dask as the executor of a sweep (``granmix sweep --dask tcp://HOST:PORT | local:N``).

``Client.get_executor()`` is a ``concurrent.futures`` executor, so the sweep logic (resume,
results table, progress, retries) is the same code as with the local process pool. Dask itself
reschedules the tasks of a worker that dies (``distributed.scheduler.allowed-failures``); the
sweep retries a job once more on top of that.
"""

from __future__ import annotations

import os
from contextlib import contextmanager

from granmix.core.errors import InputError


@contextmanager
def dask_executor(spec: str):
    """Yield an executor for ``spec``: ``local:N`` starts a LocalCluster of N single-threaded
    worker processes on this machine; ``tcp://HOST:PORT`` connects to a running scheduler."""
    from dask.distributed import Client, LocalCluster

    cluster = None
    if spec.startswith("local:"):
        try:
            n = int(spec.split(":", 1)[1])
        except ValueError:
            n = 0
        if n < 1:
            raise InputError("--dask", spec, "local:N with N >= 1, or tcp://HOST:PORT")
        # Each worker runs one job at a time with one numba thread (as the local pool).
        os.environ.setdefault("NUMBA_NUM_THREADS", "1")
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                               dashboard_address=None, host="127.0.0.1")
        client = Client(cluster)
    elif spec.startswith("tcp://"):
        try:
            client = Client(spec, timeout="20s")
        except OSError as exc:
            raise InputError("--dask", spec, f"a reachable Dask scheduler ({exc})") from None
    else:
        raise InputError("--dask", spec, "local:N or tcp://HOST:PORT")
    try:
        yield client.get_executor(pure=False)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
