"""A sweep killed midway resumes: complete runs are kept untouched, missing and corrupt ones
are rerun, and the results table ends up with every point (real DEM runs, tiny cell)."""

import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
import tomli_w

from granmix.campaign.jobs import job_status
from granmix.campaign.sweep import plan, run_sweep
from granmix.config.sweep import load_sweep_config

TINY = {
    "sweep": {"inertial_numbers": [0.3, 0.45, 0.6], "label": "tiny"},
    "seed": 3,
    "cell": {"length_x": 4.0, "length_z": 4.0, "bed_height": 6.0},
    "state": {"pressure": 2000.0},
    "protocol": {"compaction_time": 10.0, "ramp_strain": 0.1, "steady_window_strain": 0.5,
                 "steady_rel_tol": 0.2, "max_transient_strain": 1.0},
    "sampling": {"interval_strain": 0.1, "window_strain": 0.5},
}


@pytest.fixture
def tiny_sweep(tmp_path):
    path = tmp_path / "sweep.toml"
    path.write_text(tomli_w.dumps(TINY))
    return path


def wait_for_rows(csv, n, proc, timeout=400):
    """Until the results table of a running sweep or campaign has n rows (or proc ended)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if proc.poll() is not None:
            return
        try:
            if len(pd.read_csv(csv)) >= n:
                return
        except (FileNotFoundError, pd.errors.EmptyDataError):
            pass
        time.sleep(0.2)
    raise TimeoutError(f"no {n} finished runs in {csv} within {timeout} s")


def test_killed_sweep_resumes_exactly_the_missing_and_corrupt_runs(tiny_sweep, tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
           "sys.exit(main(sys.argv[1:]))", "sweep", str(tiny_sweep), "--out", str(out),
           "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        wait_for_rows(out / "results.csv", 1, proc)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the whole group: the pool's workers too
        proc.wait()
    sweep = load_sweep_config(tiny_sweep)
    status = {p.name: s for p, _, s in plan(sweep, out)}
    complete = [n for n, s in status.items() if s == "complete"]
    assert 1 <= len(complete) < 3, status
    # Corrupt one more way: a complete run whose snapshot file is truncated counts as corrupt.
    kept = complete[0]
    mtime = (out / "runs" / kept / "snapshots.h5").stat().st_mtime_ns
    if len(complete) > 1:
        bad = out / "runs" / complete[1] / "snapshots.h5"
        bad.write_bytes(bad.read_bytes()[:1000])
        assert job_status(bad.parent) == "corrupt"
    table = run_sweep(sweep, out, workers=1, quiet=True)
    assert len(table) == 3 and table["mu"].notna().all()
    assert all(s == "complete" for _, _, s in plan(sweep, out))
    # what each run sampled (the 0.5 strain window, within one 0.1 snapshot interval) and cost
    assert table["sampling_strain"].between(0.4, 0.5 + 1e-9).all(), table["sampling_strain"]
    assert (table["wall_time"] > 0).all()
    # The run that was complete before was not rerun.
    assert (out / "runs" / kept / "snapshots.h5").stat().st_mtime_ns == mtime
    # A second resume has nothing to do and returns the same table.
    again = run_sweep(sweep, out, workers=1, quiet=True)
    pd.testing.assert_frame_equal(again, table)
