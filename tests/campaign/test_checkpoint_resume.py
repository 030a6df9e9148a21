"""Nothing lost: a run killed with SIGKILL at a random step and resumed from its
checkpoints writes exactly the snapshots of an uninterrupted run; SIGTERM leaves a valid
checkpoint and a readable snapshot file; bad output folders fail cleanly (real DEM runs of a
138-grain Lees-Edwards box and a 106-grain plane-shear cell, about a second each)."""

import json
import random
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import tomli_w

from granmix.campaign.run.checkpoint import checkpoint_paths, read_checkpoint
from granmix.campaign.run.experiment import RunHooks, run_experiment
from granmix.config.run import RunConfig
from granmix.core.errors import InputError
from granmix.snapshots import OutputPathError, open_snapshots

# compaction chunks of 1534 steps (LE) and 2301 (plane): longer than a segment of
# granmix.protocol.machine.SEGMENT_STEPS, so checkpoints also fall inside chunks
PROTOCOL = {"compaction_time": 10.0, "ramp_strain": 0.1, "steady_window_strain": 0.3,
            "steady_rel_tol": 0.5, "max_transient_strain": 0.3}
TINY_LE = {"seed": 3, "cell": {"kind": "lees_edwards", "length_x": 5.0, "length_z": 5.0,
                               "bed_height": 5.0},
           "state": {"inertial_number": 0.3}, "protocol": PROTOCOL,
           "sampling": {"interval_strain": 0.05, "window_strain": 0.2},
           # about 12 checkpoints over the run's ~30000 steps, some inside compaction chunks
           "checkpoint": {"every_steps": 2500}}
TINY_PLANE = {**TINY_LE, "cell": {"length_x": 4.0, "length_z": 4.0, "bed_height": 6.0},
              "protocol": {**PROTOCOL, "compaction_time": 15.0},
              "checkpoint": {"every_steps": 2000}}
# Kills itself with SIGKILL right after its k-th protocol step (a chunk or a phase change) or
# its k-th checkpoint: the process dies with no clean-up at all, like kill -9.
DRIVER = """
import os, signal, sys
from granmix.campaign.run.experiment import RunHooks, run_experiment
from granmix.config.run import load_run_config
config, out, kill_after = sys.argv[1], sys.argv[2], sys.argv[3]
what, k = kill_after.split(":") if ":" in kill_after else ("step", kill_after)
calls = [0]
def then_maybe_die(*args):
    calls[0] += 1
    if calls[0] == int(k):
        os.kill(os.getpid(), signal.SIGKILL)
hooks = RunHooks(after_step=then_maybe_die) if what == "step" else \
    RunHooks(after_checkpoint=then_maybe_die)
print("started", flush=True)
run_experiment(load_run_config(config), out, threads=1, quiet=True, resume=len(sys.argv) > 4,
               hooks=hooks)
"""


def _config(tmp_path, data, name="c.toml"):
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data))
    return path


def _reference(tmp_path_factory, data):
    """An uninterrupted run, its protocol steps (phase after each) and its checkpoints
    (whether each fell inside a chunk)."""
    out = tmp_path_factory.mktemp("reference")
    calls, checkpoints = [], []
    hooks = RunHooks(
        after_step=lambda run: calls.append((run.phase, run.driver.simulation.step_count)),
        after_checkpoint=lambda path, protocol: checkpoints.append(
            protocol["pending"] is not None))
    info = run_experiment(RunConfig.model_validate(data), out, threads=1, quiet=True,
                          hooks=hooks)
    return out, info, calls, checkpoints


@pytest.fixture(scope="module")
def reference_le(tmp_path_factory):
    return _reference(tmp_path_factory, TINY_LE)


@pytest.fixture(scope="module")
def reference_plane(tmp_path_factory):
    return _reference(tmp_path_factory, TINY_PLANE)


def assert_same_snapshots(a, b):
    with open_snapshots(a) as ra, open_snapshots(b) as rb:
        assert len(ra) == len(rb) and ra.indices.tolist() == rb.indices.tolist()
        for fa, fb in zip(ra, rb, strict=True):
            assert fa.time == fb.time
            for name in ("id", "position", "velocity", "omega", "radius"):
                assert np.array_equal(getattr(fa.particles, name), getattr(fb.particles, name))
            for name in ("i", "j", "force"):
                assert np.array_equal(getattr(fa.contacts, name), getattr(fb.contacts, name))
            assert fa.box.lo.tolist() == fb.box.lo.tolist()
            assert fa.box.hi.tolist() == fb.box.hi.tolist()


def _kill_and_resume(tmp_path, data, kill_after):
    config = _config(tmp_path, data)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-c", DRIVER, str(config), str(out), str(kill_after)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert not (out / "run.json").exists()
    newest = read_checkpoint(checkpoint_paths(out / "checkpoints")[-1][1])
    on_disk = 0
    if (out / "snapshots.h5").exists():
        with open_snapshots(out / "snapshots.h5") as snaps:
            on_disk = len(snaps)
    info = run_experiment(RunConfig.model_validate(data), out, threads=1, quiet=True,
                          resume=True)
    # snapshots the resumed run dropped and wrote again; whether it resumed inside a chunk
    return out, info, on_disk - newest.protocol["n_written"], newest.protocol["pending"]


def _mid_chunk_kill(checkpoints, seed):
    """'checkpoint:k' for a seeded random checkpoint written inside a chunk."""
    inside = [k + 1 for k, pending in enumerate(checkpoints) if pending]
    assert inside, "no checkpoint fell inside a chunk"
    return f"checkpoint:{random.Random(seed).choice(inside)}"


_SLOW = pytest.mark.slow  # the default suite keeps the three that cover the most


@pytest.mark.parametrize("phase", [pytest.param("compaction", marks=_SLOW),
                                   pytest.param("ramp", marks=_SLOW), "transient",
                                   pytest.param("sampling", marks=_SLOW), "last",
                                   "inside_a_chunk"])
def test_sigkilled_lees_edwards_run_resumes_bit_identically(tmp_path, reference_le, phase):
    """Killed after a seeded random protocol step of each phase; "last": after the last
    snapshot, so that sampling wrote snapshots after the newest checkpoint, which the resumed
    run must drop and write again; "inside_a_chunk": right after a checkpoint written between
    two segments of a chunk (the box servo's sigma_yy readings so far carry over)."""
    ref_out, ref_info, calls, checkpoints = reference_le
    in_phase = [k + 1 for k, (ph, _) in enumerate(calls) if ph == phase]
    if phase == "inside_a_chunk":
        kill_after = _mid_chunk_kill(checkpoints, 8)
    else:
        kill_after = len(calls) - 1 if phase == "last" else random.Random(8).choice(in_phase)
    out, info, rewritten, pending = _kill_and_resume(tmp_path, TINY_LE, kill_after)
    assert_same_snapshots(ref_out / "snapshots.h5", out / "snapshots.h5")
    assert info["restarts"] == 1
    for key in ("steady", "pressure_error", "steady_strain", "steady_time", "gap", "top_speed",
                "sampling_strain", "n_snapshots", "mean_contact_number"):
        assert info[key] == ref_info[key], key
    if phase == "last":
        assert rewritten >= 1
    if phase == "inside_a_chunk":
        assert pending is not None and pending["cell"]["samples"]
    assert not (out / "checkpoints").exists()  # complete: the checkpoints are gone


def test_sigkilled_plane_shear_run_resumes_bit_identically(tmp_path, reference_plane):
    """Plate servo state, rigid-group force accumulators (inside a chunk) and the compaction ->
    shear servo switch all survive a restart."""
    ref_out, ref_info, calls, checkpoints = reference_plane
    kill_after = _mid_chunk_kill(checkpoints, 9)
    out, info, _, pending = _kill_and_resume(tmp_path, TINY_PLANE, kill_after)
    assert pending is not None
    assert_same_snapshots(ref_out / "snapshots.h5", out / "snapshots.h5")
    assert info["pressure_error"] == ref_info["pressure_error"]
    assert info["plate_friction"] == ref_info["plate_friction"]


def test_truncated_newest_checkpoint_falls_back_and_still_matches(tmp_path, reference_le):
    ref_out, _, calls, _ = reference_le
    config = _config(tmp_path, TINY_LE)
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-c", DRIVER, str(config), str(out), str(len(calls) - 1)],
                   capture_output=True, timeout=120)
    paths = checkpoint_paths(out / "checkpoints")
    assert len(paths) == 2
    newest = paths[-1][1]
    newest.write_bytes(newest.read_bytes()[:5000])
    with pytest.warns(RuntimeWarning, match="skipping checkpoint.*truncated"):
        run_experiment(RunConfig.model_validate(TINY_LE), out, threads=1, quiet=True,
                       resume=True)
    assert_same_snapshots(ref_out / "snapshots.h5", out / "snapshots.h5")


def _granmix(*args):
    return [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
            "sys.exit(main(sys.argv[1:]))", *args]


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_signal_writes_a_checkpoint_exits_128_plus_n_and_resume_finishes(tmp_path, reference_le,
                                                                         signum):
    ref_out, _, _, _ = reference_le
    config = _config(tmp_path, {**TINY_LE, "checkpoint": {"every_minutes": 60.0}})
    out = tmp_path / "run"
    proc = subprocess.Popen(_granmix("run", str(config), "--out", str(out), "--threads", "1",
                                     "--quiet"), stderr=subprocess.PIPE, text=True)
    t0 = time.monotonic()
    while not (out / "snapshots.h5").exists():  # stop it while it samples
        assert proc.poll() is None and time.monotonic() - t0 < 120, "finished too early"
        time.sleep(0.005)
    proc.send_signal(signum)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 128 + signum, err  # 143 for SIGTERM, 130 for SIGINT
    assert "--resume" in err and signal.Signals(signum).name in err and "Traceback" not in err
    (path,) = [p for _, p in checkpoint_paths(out / "checkpoints")]
    ckpt = read_checkpoint(path)  # valid: digest checked
    with open_snapshots(out / "snapshots.h5") as snaps:  # readable, as the checkpoint says
        assert len(snaps) == ckpt.protocol["n_written"] >= 1
        list(snaps)
    if signum == signal.SIGINT:
        return  # the rest is the same for both
    # A fresh run into the folder is refused (it would throw the checkpoint away)...
    again = subprocess.run(_granmix("run", str(config), "--out", str(out), "--quiet"),
                           capture_output=True, text=True, timeout=120)
    assert again.returncode == 2 and "--resume" in again.stderr
    # ... and --resume finishes it exactly.
    done = subprocess.run(_granmix("run", str(config), "--out", str(out), "--threads", "1",
                                   "--quiet", "--resume"), capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    assert_same_snapshots(ref_out / "snapshots.h5", out / "snapshots.h5")
    assert json.loads((out / "run.json").read_text())["restarts"] == 1


def test_resume_refuses_another_config_and_an_empty_folder(tmp_path, reference_le):
    _, _, calls, _ = reference_le
    with pytest.raises(InputError, match="valid checkpoint"):
        run_experiment(RunConfig.model_validate(TINY_LE), tmp_path / "empty", resume=True,
                       quiet=True)
    config = _config(tmp_path, TINY_LE)
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-c", DRIVER, str(config), str(out), str(len(calls) // 2)],
                   capture_output=True, timeout=120)
    other = {**TINY_LE, "state": {"inertial_number": 0.2}}
    with pytest.warns(RuntimeWarning), pytest.raises(InputError, match="differs in.*state"):
        run_experiment(RunConfig.model_validate(other), out, resume=True, quiet=True)


@pytest.fixture
def small_tmpfs(mount_tmpfs):
    """A real 3 MB file system (tests/conftest.py; skipped without root and mount rights)."""
    return mount_tmpfs("3m")


def test_full_disk_and_read_only_folder_fail_cleanly(small_tmpfs):
    """3 MB is less than the reserve a checkpoint or snapshot keeps free: the run stops with a
    clear error and leaves no file that looks complete (no run.json, no checkpoint, no temp)."""
    cfg = RunConfig.model_validate(TINY_LE)
    out = small_tmpfs / "run"
    with pytest.raises(OutputPathError, match="nearly full"):
        run_experiment(cfg, out, threads=1, quiet=True)
    left = [p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()]
    assert left in ([], ["run.log"])  # the log of what happened, nothing else
    subprocess.run(["mount", "-o", "remount,ro", str(small_tmpfs)], check=True)
    with pytest.raises(OutputPathError, match="read-only"):
        run_experiment(cfg, out, threads=1, quiet=True)
    with pytest.raises(OutputPathError, match="read-only"):
        run_experiment(cfg, small_tmpfs / "new", threads=1, quiet=True)


@pytest.mark.slow
def test_sigkill_at_random_wall_times_then_resume_is_exact(tmp_path, reference_le):
    """kill -9 from outside at seeded random moments (inside a numba kernel, a checkpoint
    write, a snapshot write, the resume itself): every resume ends bit-identical."""
    ref_out, _, _, _ = reference_le
    config = _config(tmp_path, {**TINY_LE, "checkpoint": {"every_steps": 1500}})
    rng = random.Random(88)
    for trial in range(12):
        out = tmp_path / f"run{trial}"
        for attempt in range(3):  # the first run, then resumes, each killed at random
            args = [str(config), str(out), "0"] + (["resume"] if attempt else [])
            proc = subprocess.Popen([sys.executable, "-c", DRIVER, *args],
                                    stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
            assert proc.stdout.readline().strip() == "started"
            time.sleep(rng.uniform(0.0, 1.2))
            proc.kill()
            proc.wait()
            if not checkpoint_paths(out / "checkpoints") or (out / "run.json").exists():
                break
        if (out / "run.json").exists():
            continue  # it finished before the kill
        if not checkpoint_paths(out / "checkpoints"):
            with pytest.raises(InputError):  # killed before its first checkpoint
                run_experiment(RunConfig.model_validate(TINY_LE), out, resume=True, quiet=True)
            continue
        run_experiment(RunConfig.model_validate(TINY_LE), out, threads=1, quiet=True,
                       resume=True)
        assert_same_snapshots(ref_out / "snapshots.h5", out / "snapshots.h5")


def test_checkpoint_of_another_engine_layout_falls_back(tmp_path, reference_le):
    """A checkpoint whose arrays do not fit this engine (another granmix version, or a bug)
    is refused with its path and the previous one used."""
    import h5py

    ref_out, _, calls, _ = reference_le
    config = _config(tmp_path, TINY_LE)
    out = tmp_path / "run"
    subprocess.run([sys.executable, "-c", DRIVER, str(config), str(out), str(len(calls) - 1)],
                   capture_output=True, timeout=120)
    newest = checkpoint_paths(out / "checkpoints")[-1][1]
    ckpt = read_checkpoint(newest)
    engine = dict(ckpt.engine, x=ckpt.engine["x"][:-1])  # one particle short
    newest.unlink()
    from granmix.campaign.run.checkpoint import write_checkpoint

    write_checkpoint(out / "checkpoints", ckpt.sequence, engine, ckpt.protocol, ckpt.config)
    with h5py.File(newest, "r") as fh:  # a valid file: only the content does not fit
        assert fh.attrs["format"] == "granmix-checkpoint"
    with pytest.warns(RuntimeWarning, match="does not fit this run"):
        run_experiment(RunConfig.model_validate(TINY_LE), out, threads=1, quiet=True,
                       resume=True)
    assert_same_snapshots(ref_out / "snapshots.h5", out / "snapshots.h5")


# Sends itself two SIGINTs while it opens its second checkpoint file (a user pressing Ctrl-C
# twice): the second one must stop it at once, with no temporary file and exit code 130.
DOUBLE_CTRL_C = """
import os, signal, sys
from granmix.campaign.run import checkpoint as ck
from granmix.cli.app import main
File, opened = ck.h5py.File, []
def opening(*args, **kwargs):
    opened.append(args[0])
    if len(opened) == 2:
        os.kill(os.getpid(), signal.SIGINT)
        os.kill(os.getpid(), signal.SIGINT)
    return File(*args, **kwargs)
ck.h5py.File = opening
sys.exit(main(sys.argv[1:]))
"""


def test_second_ctrl_c_stops_at_once_and_leaves_the_checkpoints_valid(tmp_path):
    config = _config(tmp_path, TINY_LE)
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-c", DOUBLE_CTRL_C, "run", str(config), "--out",
                           str(out), "--threads", "1", "--quiet"], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 130, proc.stderr
    assert "interrupted again" in proc.stderr and "--resume" in proc.stderr
    assert "Traceback" not in proc.stderr
    names = [p.name for p in (out / "checkpoints").iterdir()]
    assert names == ["ckpt-000001.h5"]  # the first one; nothing half-written
    read_checkpoint(out / "checkpoints" / names[0])
