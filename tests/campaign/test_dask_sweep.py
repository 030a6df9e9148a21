"""Sweeps on a real Dask LocalCluster (worker processes on the loopback interface).

- the results table equals the local process pool's, bit for bit, for the same seeds (every job
  runs with one numba thread in both: the same kernels in the same order give the same floats);
- a worker SIGKILLed while it runs a job is survived: the nanny restarts it, Dask reschedules
  the job, the job wipes its half-written folder and the sweep ends with every row.
"""

import os
import signal
import threading
import time

import numpy as np
import pandas as pd
import pytest
import tomli_w

pytest.importorskip("dask.distributed")

from granmix.campaign.dask_executor import dask_client, dask_executor  # noqa: E402
from granmix.campaign.jobs import MEASURES, TIMING_COLUMNS, job_status  # noqa: E402
from granmix.campaign.sweep import run_sweep  # noqa: E402
from granmix.config.sweep import load_sweep_config  # noqa: E402
from granmix.core.errors import InputError  # noqa: E402

from .test_sweep_resume import TINY  # noqa: E402

# Wall-clock measurements: the only columns allowed to differ between two runs.
TIMING = list(TIMING_COLUMNS)  # wall-clock: the only columns allowed to differ


def _sweep(tmp_path, doc):
    path = tmp_path / "sweep.toml"
    path.write_text(tomli_w.dumps(doc))
    return load_sweep_config(path)


def test_dask_sweep_equals_local_pool_bit_for_bit(tmp_path):
    sweep = _sweep(tmp_path, TINY)
    local = run_sweep(sweep, tmp_path / "local", workers=2, quiet=True)
    with dask_executor("local:2") as executor:
        remote = run_sweep(sweep, tmp_path / "dask", executor=executor, quiet=True)
    assert len(local) == len(TINY["sweep"]["inertial_numbers"])
    assert local[list(MEASURES)].notna().all().all()
    pd.testing.assert_frame_equal(local.drop(columns=TIMING), remote.drop(columns=TIMING),
                                  check_exact=True)


def test_dask_sweep_survives_a_killed_worker(tmp_path):
    # Two longer jobs (~6x TINY's compaction) so that one is surely running when we kill.
    doc = {**TINY, "sweep": {"inertial_numbers": [0.3, 0.6], "label": "kill"},
           "protocol": {**TINY["protocol"], "compaction_time": 60.0}}
    sweep = _sweep(tmp_path, doc)
    out = tmp_path / "out"
    with dask_client("local:2") as client:
        pids = client.run(os.getpid)  # {worker address: pid}, asked while idle
        result: dict = {}

        def go():
            try:
                result["table"] = run_sweep(sweep, out, executor=client.get_executor(pure=False),
                                            quiet=True)
            except Exception as exc:  # reported by the assertion below
                result["error"] = exc

        thread = threading.Thread(target=go)
        thread.start()
        victim = None
        t0 = time.monotonic()
        # A bound on the wait, not a timing claim: a loaded machine may take minutes to start
        # the workers' first job.
        while victim is None and time.monotonic() - t0 < 300:
            busy = [a for a, keys in client.processing().items() if keys and a in pids]
            # Wait until the job has started writing its folder: it is mid-run.
            started = any((out / "runs").glob("*/config.json")) if (out / "runs").exists() else 0
            if busy and started:
                victim = busy[0]
            else:
                time.sleep(0.05)
        assert victim is not None, "no job was seen running"
        os.kill(pids[victim], signal.SIGKILL)
        thread.join(timeout=600)
        assert not thread.is_alive(), "the sweep did not finish after the worker died"
        assert "error" not in result, result.get("error")
        # The nanny replaced the dead process.
        alive = set(client.run(os.getpid).values())
        assert pids[victim] not in alive
    table = result["table"]
    assert len(table) == 2 and np.isfinite(table["mu"]).all()
    assert all(job_status(p) == "complete" for p in (out / "runs").iterdir())


@pytest.mark.parametrize("spec", ["local:0", "local:x", "udp://a:1"])
def test_bad_dask_spec_is_an_input_error(spec):
    with pytest.raises(InputError):
        with dask_executor(spec):
            pass
