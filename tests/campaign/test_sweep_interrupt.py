"""A 2-worker sweep stopped with SIGTERM / SIGINT, sent to the parent alone or to its whole
process group, stops cleanly: exit code 128 + signal, the last line is the command that resumes,
no process of the command survives (checked by PID); the resumed sweep continues every
interrupted job from its checkpoint (run.json says from which step) and ends with the same
results and snapshots as an uninterrupted sweep, bit for bit (same machine, one thread per job).
Real DEM runs of a 138-grain Lees-Edwards box, a few seconds each."""

import json
import os
import re
import signal
import subprocess
import sys
import time

import pandas as pd
import psutil
import pytest
import tomli_w

from granmix.campaign.jobs import TIMING_COLUMNS
from granmix.campaign.run.checkpoint import checkpoint_paths
from granmix.campaign.sweep import run_sweep
from granmix.config.sweep import load_sweep_config

from .test_checkpoint_resume import assert_same_snapshots

SWEEP = {
    "sweep": {"inertial_numbers": [0.02, 0.03], "label": "interrupt"},
    "seed": 3,
    "cell": {"kind": "lees_edwards", "length_x": 5.0, "length_z": 5.0, "bed_height": 5.0},
    "state": {"pressure": 2000.0},
    "protocol": {"compaction_time": 4.0, "ramp_strain": 0.1, "steady_window_strain": 0.3,
                 "steady_rel_tol": 0.5, "max_transient_strain": 0.3},
    "sampling": {"interval_strain": 0.05, "window_strain": 0.2},
    # Low I: a job takes 2.5x the steps of one at I = 0.05-0.08 (about 3 s on an idle core of
    # the 2-core AMD EPYC), so both jobs still run together after the two workers' start-up
    # skew, and a resumed job is still running when the test has seen its next checkpoint and
    # sends the next signal. At I = 0.05 and 0.08 (1.1-1.9 s a job) a loaded CI machine once
    # finished both before the test saw them checkpoint at the same time.
    "checkpoint": {"every_steps": 2000},
}
TIMING = list(TIMING_COLUMNS)  # wall-clock: the only columns allowed to differ
CLI = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
       "sys.exit(main(sys.argv[1:]))"]


@pytest.fixture(scope="module")
def config(tmp_path_factory):
    path = tmp_path_factory.mktemp("cfg") / "sweep.toml"
    path.write_text(tomli_w.dumps(SWEEP))
    return path


@pytest.fixture(scope="module")
def reference(config, tmp_path_factory):
    out = tmp_path_factory.mktemp("reference")
    return out, run_sweep(load_sweep_config(config), out, workers=2, quiet=True)


def _group(pgid: int) -> list[int]:
    """Live processes of process group ``pgid`` (zombies count as gone: they are reaped)."""
    alive = []
    for p in psutil.process_iter(["pid", "status"]):
        try:
            if os.getpgid(p.pid) == pgid and p.info["status"] != psutil.STATUS_ZOMBIE:
                alive.append(p.pid)
        except (ProcessLookupError, psutil.Error):
            pass
    return alive


def _newest(job_dir) -> int:
    found = checkpoint_paths(job_dir / "checkpoints")
    return found[-1][0] if found else 0


def _interrupt(config, out, signum, to_group, wait_for_all=True):
    """Start the sweep, wait until both jobs (or, ``wait_for_all=False``, one of them: a resumed
    job may be near its end) have checkpointed in this session, send the signal; returns
    (exit code, stderr lines, PIDs seen in the group while it ran)."""
    cmd = CLI + ["sweep", str(config), "--out", str(out), "--workers", "2", "--quiet"]
    jobs = [out / "runs" / n for n, _ in load_sweep_config(config).run_configs()]
    before = {j: _newest(j) for j in jobs}
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    seen: set[int] = set()
    try:
        t0 = time.monotonic()
        enough = all if wait_for_all else any
        while not enough(_newest(j) > before[j] for j in jobs):
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() - t0 < 180, "the jobs wrote no checkpoint in time"
            seen.update(_group(proc.pid))
            time.sleep(0.1)
        seen.update(_group(proc.pid))
        (os.killpg if to_group else os.kill)(proc.pid, signum)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    # The parent is reaped; its workers and the resource tracker must be gone with it.
    t0 = time.monotonic()
    while _group(proc.pid) and time.monotonic() - t0 < 5:
        time.sleep(0.1)
    assert _group(proc.pid) == [], "processes outlived the command"
    return proc.returncode, err.strip().splitlines(), seen - {proc.pid}


def _chain(config, out, reference, stops):
    """Stop and resume a 2-job sweep once per entry of ``stops``. The first stop must catch both
    jobs running; a job may finish between the stop request and its next safe point (a resumed
    job near its end), or not have started yet, so each job is checked against the stops that
    caught it running (a new checkpoint step): its last checkpoint step is where run.json says
    it resumed, and its restarts lie between the stops that caught it with a new checkpoint and
    the stops that reported it at all (a session that resumed it and was stopped before its next
    checkpoint reports the old step; under load that happens)."""
    last_step: dict[str, int] = {}
    caught: dict[str, int] = {}
    reported: dict[str, int] = {}
    for k, (signum, to_group) in enumerate(stops):
        code, lines, children = _interrupt(config, out, signum, to_group, wait_for_all=k == 0)
        assert len(children) >= 2, children  # two workers (+ the resource tracker) ran
        assert code == 128 + signum, lines
        assert lines[-1] == f"continue with: granmix sweep {config} --out {out} --workers 2"
        assert "Traceback" not in "\n".join(lines)
        steps = {m[1]: int(m[2]) for m in
                 (re.match(r"\s+(\S+): checkpoint at step (\d+)", ln) for ln in lines) if m}
        # The first stop comes while both jobs run. A later one waits for one job's new
        # checkpoint only: both may reach their end before the stop reaches them (seen on CI:
        # "stopped cleanly" with no job to checkpoint); the counts below then stay as they are.
        assert steps or k > 0, lines
        if not steps:  # then no job was left to stop: both are complete
            for name, _ in load_sweep_config(config).run_configs():
                assert json.loads((out / "runs" / name / "run.json").read_text())["complete"]
        for job, step in steps.items():
            # A job the stop found not yet started in this session (its worker still starting)
            # reports its earlier checkpoint: that stop did not catch it running.
            if step != last_step.get(job):
                caught[job] = caught.get(job, 0) + 1
            reported[job] = reported.get(job, 0) + 1
            last_step[job] = step
        assert not (out / ".stop").exists()
    assert len(last_step) == 2  # each job was stopped mid-run at least once
    done = subprocess.run(CLI + ["sweep", str(config), "--out", str(out), "--workers", "2",
                                 "--quiet"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    ref_out, ref_table = reference
    table = pd.read_parquet(out / "results.parquet")
    pd.testing.assert_frame_equal(table.drop(columns=TIMING), ref_table.drop(columns=TIMING),
                                  check_exact=True)
    for job, step in last_step.items():  # resumed from its last checkpoint, not restarted
        run = json.loads((out / "runs" / job / "run.json").read_text())
        assert run["resumed_from_step"] == step > 0
        assert caught[job] <= run["restarts"] <= reported[job]
        assert_same_snapshots(ref_out / "runs" / job / "snapshots.h5",
                              out / "runs" / job / "snapshots.h5")


def test_sigterm_to_the_parent_then_sigint_to_the_group_stop_and_resume_exactly(
        config, reference, tmp_path):
    _chain(config, tmp_path / "out", reference,
           [(signal.SIGTERM, False), (signal.SIGINT, True)])


@pytest.mark.slow
def test_sigint_to_the_parent_then_sigterm_to_the_group_stop_and_resume_exactly(
        config, reference, tmp_path):
    _chain(config, tmp_path / "out", reference,
           [(signal.SIGINT, False), (signal.SIGTERM, True)])


def test_editing_the_list_reruns_only_new_points_and_reports_stale_folders(
        config, reference, tmp_path, capsys):
    import shutil

    from granmix.campaign.sweep import plan
    from granmix.config.sweep import SweepConfig

    ref_out, ref_table = reference
    out = tmp_path / "out"
    shutil.copytree(ref_out, out)
    stale = out / "runs" / "00_I0.05_0123456789"  # e.g. a folder of the position-named layout
    stale.mkdir()
    (stale / "run.json").write_text("{}")
    mtimes = {p.name: (p / "snapshots.h5").stat().st_mtime_ns
              for p in (out / "runs").iterdir() if p != stale}

    def edited(**change):
        doc = json.loads(json.dumps(SWEEP))
        for key, value in change.items():
            doc[key] = {**doc[key], **value}
        return SweepConfig.from_dict(doc)

    # a point inserted in front, the others reordered: only the new one is to run
    low, high = SWEEP["sweep"]["inertial_numbers"]
    status = {p.name: s for p, _, s in plan(edited(sweep={"inertial_numbers": [
        0.5 * (low + high), high, low]}), out)}
    assert sorted(status.values()) == ["complete", "complete", "missing"]
    # another checkpoint cadence computes the same: nothing to run
    assert {s for _, _, s in plan(edited(checkpoint={"every_steps": 5000}), out)} == \
        {"complete"}
    table = run_sweep(edited(sweep={"inertial_numbers": [high, low]}), out, workers=2)
    err = capsys.readouterr().err
    assert f"stale: runs/{stale.name} is no point of this sweep" in err
    assert json.loads((out / "sweep_status.json").read_text())["stale"] == [stale.name]
    assert f"stale: runs/{stale.name}" in (out / "sweep.log").read_text()
    assert (stale / "run.json").read_text() == "{}"  # left as it was
    pd.testing.assert_frame_equal(table, ref_table)  # nothing rerun, stale not read
    assert {p.name: (p / "snapshots.h5").stat().st_mtime_ns
            for p in (out / "runs").iterdir() if p != stale} == mtimes
