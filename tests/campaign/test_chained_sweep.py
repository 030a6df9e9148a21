"""Chained sweeps (docs/protocol.md#chained-sweeps): each state point starts from its
neighbour's final state instead of a freshly compacted packing. The physics must not change:
chained and independent runs of a small Lees-Edwards box agree on mu, phi and I within their
combined block-averaged errors; the steady-state test still guards every run; run.json says
where a run started from; a chained sweep stopped midway resumes and completes.

The sweeps run in this process on a one-thread executor (the kernels compiled once for the
whole test session, no worker start-up), as a Dask or process pool would run them."""

import json
import math
import os
import signal
import threading
import time
from concurrent.futures import Future, ThreadPoolExecutor

import pytest

import granmix.campaign.sweep
from granmix.campaign.interrupt import SweepInterrupted
from granmix.campaign.run.checkpoint import checkpoint_paths
from granmix.campaign.sweep import plan, run_sweep
from granmix.config.sweep import SweepConfig
from granmix.core.errors import GranmixError

BOX = {
    "seed": 3,
    "cell": {"kind": "lees_edwards", "length_x": 5.0, "length_z": 5.0, "bed_height": 5.0},
    "state": {"pressure": 2000.0},
    "protocol": {"compaction_time": 10.0, "ramp_strain": 0.1, "steady_window_strain": 0.5,
                 "steady_rel_tol": 0.2, "max_transient_strain": 2.0},
    "sampling": {"interval_strain": 0.05, "window_strain": 1.0},
}
#: Combined standard errors allowed between a chained and an independent run. Each error is a
#: block average of 20-60 snapshots, itself uncertain by ~30 %; 4 sigma keeps the chance that
#: one of the compared numbers fails by scatter alone under 1e-3 per test.
N_SIGMA = 4.0


def sweep(points, chain, chains=1, **change):
    doc = json.loads(json.dumps(BOX))
    for key, value in change.items():
        doc[key] = {**doc.get(key, {}), **value}
    return SweepConfig.from_dict({**doc, "sweep": {"inertial_numbers": points, "chain": chain,
                                                   "chains": chains,
                                                   "label": "chain" if chain else "indep"}})


def run(s, out):
    with ThreadPoolExecutor(1) as pool:
        return run_sweep(s, out, executor=pool, quiet=True)


def record(out, job):
    return json.loads((out / "runs" / job / "run.json").read_text())


def assert_same_within_errors(chained, independent, points):
    for I in points:
        a = chained[chained["target_inertial_number"] == I].iloc[0]
        b = independent[independent["target_inertial_number"] == I].iloc[0]
        assert a["steady"] and b["steady"]
        for m in ("mu", "phi", "I"):
            both = math.hypot(a[f"{m}_stderr"], b[f"{m}_stderr"])
            assert abs(a[m] - b[m]) <= N_SIGMA * both, (I, m, a[m], b[m], both)


def _check_chain(s, out, table):
    starts = s.chain_starts()
    for job, start in starts.items():
        assert record(out, job)["started_from"] == (start or "compaction")
    heads = [j for j, st in starts.items() if st is None]
    # the chains start at the highest inertial numbers
    top = sorted(table["target_inertial_number"], reverse=True)[:len(heads)]
    assert sorted(table.set_index("job").loc[heads, "target_inertial_number"],
                  reverse=True) == top


def test_a_chained_point_agrees_with_an_independent_one(tmp_path):
    """The default-suite size: one chained point (0.3, from 0.5) against its independent run;
    a chained run that kept the neighbour's drive would be ~0.015 off in phi (errors ~0.003)."""
    chained_sweep = sweep([0.5, 0.3], True)
    chained = run(chained_sweep, tmp_path / "chained")
    _check_chain(chained_sweep, tmp_path / "chained", chained)
    independent = run(sweep([0.3], False), tmp_path / "independent")
    assert_same_within_errors(chained, independent, [0.3])


def test_two_chains_run_side_by_side(tmp_path, monkeypatch):
    """chains = 2 with 4 workers: a local pool of two (one job per chain at a time; one chain
    used a pool of one), and every job starts from its own chain's neighbour."""
    sizes = []

    def pool_of(n):  # threads instead of processes: the kernels are compiled in this one
        sizes.append(n)
        return ThreadPoolExecutor(n)

    monkeypatch.setattr(granmix.campaign.sweep, "local_executor", pool_of)
    s = sweep([0.5, 0.4, 0.3], True, chains=2)
    out = tmp_path / "two"
    table = run_sweep(s, out, workers=4, quiet=True)
    assert sizes == [2]
    _check_chain(s, out, table)
    assert list(s.chain_starts().values()).count(None) == 2
    assert "chain steps of up to" not in (out / "sweep.log").read_text()  # 0.5 -> 0.3: 1.7x


class _RefusingExecutor:
    """Fails every job at once: a sweep's start-up without any DEM."""

    def submit(self, fn, *args, **kwargs):
        future = Future()
        future.set_exception(RuntimeError("not run in this test"))
        return future

    def shutdown(self, *args, **kwargs):
        pass


def test_a_chain_that_steps_far_down_says_so_before_its_first_job(tmp_path):
    with pytest.raises(GranmixError, match="not run in this test"):
        run_sweep(sweep([0.5, 0.05], True), tmp_path, executor=_RefusingExecutor(), quiet=True)
    log = (tmp_path / "sweep.log").read_text().splitlines()
    note = next(k for k, line in enumerate(log) if "chain steps of up to 10.0x" in line)
    assert "(I 0.5 -> 0.05)" in log[note]
    assert note < next(k for k, line in enumerate(log) if " start I0.5_" in line)


@pytest.mark.slow
def test_chained_and_independent_sweeps_agree_at_three_state_points(tmp_path):
    """~250 grains, 3 compared points, each chained (the chain starts one point above)."""
    points = [0.3, 0.2, 0.12]
    longer = dict(cell={"length_x": 6.0, "length_z": 6.0, "bed_height": 6.0},
                  sampling={"window_strain": 3.0})
    chained_sweep = sweep([0.45, *points], True, **longer)
    chained = run(chained_sweep, tmp_path / "chained")
    _check_chain(chained_sweep, tmp_path / "chained", chained)
    independent = run(sweep(points, False, **longer), tmp_path / "independent")
    assert_same_within_errors(chained, independent, points)


def test_a_chained_sweep_stopped_midway_resumes_and_completes(tmp_path):
    """SIGTERM while the chain's second job runs (after its first checkpoint): the sweep stops
    with the first job complete, the second checkpointed, the third not started; the same
    call again keeps the first, resumes the second from its checkpoint and runs the third from
    the second's final state."""
    # 5 strain of sampling: the second job must outlast the parent's poll for the signal
    # (POLL_SECONDS = 0.5 s) after its first checkpoint; with 1 strain it ran 0.5 s in all on
    # an idle 2-core machine and finished before the stop request was written.
    s = sweep([0.5, 0.4, 0.3], True, checkpoint={"every_steps": 1000},
              sampling={"window_strain": 5.0})
    out = tmp_path / "out"
    order = [j for j in s.chain_starts()]
    second = out / "runs" / order[1] / "checkpoints"

    def stop_when_the_second_job_checkpoints():
        t0 = time.monotonic()
        while not checkpoint_paths(second) and time.monotonic() - t0 < 300:
            time.sleep(0.02)
        os.kill(os.getpid(), signal.SIGTERM)

    # The sweep's own handler takes the signal; this one only guards the test process should
    # the signal come late (the sweep restores it when it ends).
    previous = signal.signal(signal.SIGTERM, lambda *_: None)
    try:
        watcher = threading.Thread(target=stop_when_the_second_job_checkpoints, daemon=True)
        watcher.start()
        with pytest.raises(SweepInterrupted) as info:
            run(s, out)
        watcher.join()
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert info.value.exit_code == 128 + signal.SIGTERM
    status = {p.name: st for p, _, st in plan(s, out)}
    assert status[order[0]] == "complete" and status[order[1]] != "complete"
    assert not (out / "runs" / order[2]).exists()  # never started: its neighbour did not end
    interrupted = json.loads((out / "sweep_status.json").read_text())["interrupted"]
    assert interrupted[order[2]] is None and interrupted[order[1]] > 0
    kept = (out / "runs" / order[0] / "snapshots.h5").stat().st_mtime_ns

    table = run(s, out)
    assert len(table) == 3 and table["mu"].notna().all()
    assert all(st == "complete" for _, _, st in plan(s, out))
    assert (out / "runs" / order[0] / "snapshots.h5").stat().st_mtime_ns == kept
    resumed = record(out, order[1])
    assert resumed["resumed_from_step"] == interrupted[order[1]] and resumed["restarts"] == 1
    _check_chain(s, out, table)


def test_a_chain_is_released_one_job_at_a_time_and_a_failure_stops_the_rest_of_it():
    from granmix.campaign.chain import JobQueue

    # chain a -> b -> c, an independent job d, and e chained to a job already complete
    queue = JobQueue(["a", "b", "c", "d", "e"], {"b": "a", "c": "b", "e": "z"}, ["z"])
    assert queue.ready() == ["a", "d", "e"]
    assert queue.ready() == []  # b waits for a
    queue.finished("a")
    assert queue.ready() == ["b"]
    assert queue.failed("b") == ["c"] and queue.waiting == []
