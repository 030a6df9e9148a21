"""``granmix run`` as a batch job: run.log, plain progress lines without a terminal, ``--force``
replacing every output of the old run (never a folder half old, half new), JSON mode 0644.
One real 138-grain Lees-Edwards run of a few seconds, twice."""

import json
import os
import stat

import pytest
import tomli_w

from granmix.campaign import outputs, progress
from granmix.campaign.jobs import job_status
from granmix.campaign.outputs import discard_run_outputs
from granmix.cli.app import main

from .test_sweep_interrupt import SWEEP

RUN = {k: v for k, v in SWEEP.items() if k != "sweep"} | {
    "state": {"pressure": 2000.0, "inertial_number": 0.3}}


def _expected_mode() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def test_run_writes_its_log_plain_progress_and_force_replaces_everything(tmp_path, capsys):
    config = tmp_path / "run.toml"
    config.write_text(tomli_w.dumps(RUN))
    out = tmp_path / "run"
    assert main(["run", str(config), "--out", str(out), "--threads", "1"]) == 0
    err = capsys.readouterr().err
    # no terminal here: plain lines, one at least per phase, with an ETA
    for phase in ("compaction", "ramp", "transient", "sampling"):
        assert any(ln.startswith(phase) and "ETA <=" in ln for ln in err.splitlines()), err
    log = (out / "run.log").read_text()
    for needle in ("run started", "phase compaction from step", "phase sampling from step",
                   "chunk: step", "steady test:", "pressure error", "run finished"):
        assert needle in log, needle
    assert stat.S_IMODE((out / "run.json").stat().st_mode) == _expected_mode()

    # outputs of coarse graining and an export beside it, and a file of the user's
    (out / "summary.json").write_text("{}")
    (out / "vtk").mkdir()
    (out / "notes.txt").write_text("mine")
    first = json.loads((out / "run.json").read_text())
    assert main(["run", str(config), "--out", str(out), "--threads", "1", "--force",
                 "--quiet"]) == 0
    assert not (out / "summary.json").exists() and not (out / "vtk").exists()
    assert (out / "notes.txt").read_text() == "mine"
    assert (out / "run.log").read_text().count("run started") == 1  # the new run's log only
    assert json.loads((out / "run.json").read_text())["wall_time"] != first["wall_time"]
    assert not list(out.glob(".replaced-*"))


def test_a_replacement_cut_short_leaves_an_unfinished_run_not_a_mixed_one(tmp_path,
                                                                        monkeypatch):
    out = tmp_path / "run"
    out.mkdir()
    for name in ("run.json", "summary.json", "profiles.nc", "snapshots.h5"):
        (out / name).write_text("old")
    real = type(out).rename
    calls = []

    def crash_after_one(self, target):
        calls.append(self.name)
        if len(calls) == 2:
            raise KeyboardInterrupt  # killed between two renames
        return real(self, target)

    monkeypatch.setattr(type(out), "rename", crash_after_one)
    with pytest.raises(KeyboardInterrupt):
        discard_run_outputs(out)
    monkeypatch.undo()
    assert calls[0] == "run.json"  # the completion marker goes first
    assert not (out / "run.json").exists() and job_status(out) == "corrupt"
    assert sorted(discard_run_outputs(out)) == ["profiles.nc", "snapshots.h5", "summary.json"]
    assert sorted(p.name for p in out.iterdir()) == []  # the crashed trash folder went too
    assert outputs.RUN_OUTPUTS[0] == "run.json"


def test_the_compile_notice_appears_only_with_a_cold_kernel_cache(tmp_path, monkeypatch,
                                                                   capsys):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    progress.compile_notice(tmp_path / "x.log")
    assert "compiling kernels (first run only" in capsys.readouterr().err
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "granmix.engine.forces.kernel-10.py311.nbi").write_bytes(b"")
    progress.compile_notice(tmp_path / "x.log")
    assert capsys.readouterr().err == ""
    assert (tmp_path / "x.log").read_text().count("compiling kernels") == 1
