"""`granmix campaign`: every sweep of a folder as one resumable queue (real DEM runs, tiny
cells), and the quick profile applied to every config the same way (the paper's configs)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import tomli_w

from granmix.campaign.multi_sweep import SWEEPS, load_campaign, run_campaign
from granmix.campaign.profiles import (
    QUICK_BED,
    QUICK_LENGTH,
    QUICK_POINTS,
    QUICK_TRANSIENT_STRAIN,
    QUICK_WINDOW_STRAIN,
    apply_profile,
)
from granmix.campaign.sweep import plan
from granmix.config.sweep import load_sweep_config

from .test_sweep_resume import wait_for_rows

PAPER = Path(__file__).resolve().parents[2] / "campaigns" / "paper"


def _tiny(label, friction, seed):
    return {
        "sweep": {"inertial_numbers": [0.3, 0.5], "label": label},
        "seed": seed,
        "mixture": {"phase": [{"diameter_mm": 5.0, "friction": friction}]},
        "cell": {"length_x": 4.0, "length_z": 4.0, "bed_height": 6.0},
        "state": {"pressure": 2000.0},
        # Very short strains: this tests the queue, not the rheology.
        "protocol": {"compaction_time": 5.0, "ramp_strain": 0.05, "steady_window_strain": 0.3,
                     "steady_rel_tol": 0.2, "max_transient_strain": 0.4},
        "sampling": {"interval_strain": 0.1, "window_strain": 0.3},
    }


@pytest.fixture
def tiny_campaign(tmp_path):
    folder = tmp_path / "configs"
    folder.mkdir()
    (folder / "a_mu053.toml").write_text(tomli_w.dumps(_tiny("mu_p 0.53", 0.53, 3)))
    (folder / "b_mu025.toml").write_text(tomli_w.dumps(_tiny("mu_p 0.25", 0.25, 4)))
    (folder / "notes.toml").write_text('title = "not a sweep: skipped"\n')
    return folder


def _status(folder, out):
    status = {}
    for stem, sweep in load_campaign(folder):
        shrunk, _ = apply_profile(sweep, "quick")
        for path, _, s in plan(shrunk, out / SWEEPS / stem):
            status[f"{stem}/{path.name}"] = s
    return status


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


def _group_ends(pgid: int, bound: float = 60.0) -> bool:
    """Whether every process of the group is gone within ``bound`` seconds (the pool's
    resource tracker leaves just after its parent: a bound, not a timing claim)."""
    deadline = time.monotonic() + bound
    while _group_alive(pgid) and time.monotonic() < deadline:
        time.sleep(0.2)
    return not _group_alive(pgid)


def test_killed_campaign_resumes_exactly_the_missing_jobs(tiny_campaign, tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
           "sys.exit(main(sys.argv[1:]))", "campaign", str(tiny_campaign), "--out", str(out),
           "--profile", "quick", "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        wait_for_rows(out / "campaign.csv", 1, proc)
        # The parent alone, as `kill -9 PID` or the OOM killer does: its workers (which ignore
        # SIGTERM) must not outlive it.
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
        assert _group_ends(proc.pid), "a worker outlived the killed campaign"
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    status = _status(tiny_campaign, out)
    assert len(status) == 4
    complete = {k for k, s in status.items() if s == "complete"}
    assert 1 <= len(complete) < 4, status
    mtimes = {k: (out / SWEEPS / k.replace("/", "/runs/", 1) / "snapshots.h5").stat()
              .st_mtime_ns for k in complete}

    table = run_campaign(tiny_campaign, out, profile="quick", workers=1, quiet=True)
    record = json.loads((out / "campaign_status.json").read_text())
    assert set(record["ran"]) == set(status) - complete  # exactly the missing ones
    assert set(record["skipped"]) == complete and record["failed"] == {}
    for k, m in mtimes.items():
        assert (out / SWEEPS / k.replace("/", "/runs/", 1) / "snapshots.h5").stat() \
            .st_mtime_ns == m
    # One row per run, with its sweep label and mixture descriptors.
    assert len(table) == 4 and table["mu"].notna().all()
    assert sorted(table["sweep"].unique()) == ["mu_p 0.25", "mu_p 0.53"]
    assert set(table.groupby("sweep")["mu_p"].first()) == {0.25, 0.53}
    assert list(table["D43"]) == pytest.approx([5e-3] * 4) and (table["delta"] == 0).all()
    assert json.loads(table["phases"].iloc[0])[0]["fraction"] == 1.0
    pd.testing.assert_frame_equal(pd.read_parquet(out / "campaign.parquet"), table)
    for stem in ("a_mu053", "b_mu025"):  # each sweep folder is a sweep folder of its own
        assert len(pd.read_parquet(out / SWEEPS / stem / "results.parquet")) == 2
    for k in status:  # the profile is echoed beside every run's config
        echo = json.loads((out / SWEEPS / k.replace("/", "/runs/", 1) / "profile.json")
                          .read_text())
        assert echo["profile"] == "quick"
    # A second resume runs nothing; another profile on the same folder is refused.
    run_campaign(tiny_campaign, out, profile="quick", workers=1, quiet=True)
    assert json.loads((out / "campaign_status.json").read_text())["ran"] == []
    from granmix.core.errors import InputError

    with pytest.raises(InputError, match="--profile"):
        run_campaign(tiny_campaign, out, profile="paper", workers=1, quiet=True)


@pytest.mark.parametrize("path", sorted(PAPER.glob("*.toml")), ids=lambda p: p.stem)
def test_quick_profile_shrinks_every_paper_config_the_same_way(path):
    sweep = load_sweep_config(path)
    quick, changes = apply_profile(sweep, "quick")
    before = [c.resolved() for _, c in sweep.run_configs()]
    after = [c.resolved() for _, c in quick.run_configs()]
    speeds = sorted(c["state"]["top_speed"] for c in before)
    kept = [c["state"]["top_speed"] for c in after]
    assert len(kept) == QUICK_POINTS and kept == sorted(kept)
    assert kept[0] == speeds[0] and kept[-1] == speeds[-1] and set(kept) <= set(speeds)
    b, a = before[0], after[0]
    for section, key, cap in (("cell", "length_x", QUICK_LENGTH),
                              ("cell", "length_z", QUICK_LENGTH),
                              ("cell", "bed_height", QUICK_BED),
                              ("sampling", "window_strain", QUICK_WINDOW_STRAIN),
                              ("protocol", "max_transient_strain", QUICK_TRANSIENT_STRAIN)):
        assert a[section][key] == min(b[section][key], cap)
        if b[section][key] > cap:
            assert changes[f"{section}.{key}"] == [b[section][key], cap]
    # Nothing else changes: the mixture, the state's pressure, the protocol's other fields.
    for section in ("mixture", "engine", "analysis", "contact"):
        assert a.get(section) == b.get(section)
    assert a["state"]["pressure"] == b["state"]["pressure"]
    assert a["protocol"]["compaction_time"] == b["protocol"]["compaction_time"]
    assert apply_profile(quick, "quick")[1] == {}  # applying it twice changes nothing more
    assert apply_profile(sweep, "paper") == (sweep, {})


def test_reduced_profile_is_the_reproduction_subset_in_the_lees_edwards_box():
    """The sets the reproduction needs, each as 6 log-spaced I over 3e-3..0.5 in a cube box,
    the mixture and the pressure untouched, and the sampling window (one size: 3 strain, 12 at
    I >= 0.1 in four realisations, seeds 1-4; size mixtures 1 strain, one realisation)."""
    from granmix.campaign.profiles import REDUCED_SWEEPS, profile_includes

    stems = {p.stem for p in PAPER.glob("*.toml")}
    assert set(REDUCED_SWEEPS) <= stems  # every named set is shipped
    assert not profile_includes("reduced", "3_gravity_mono_5mm")
    assert profile_includes("quick", "3_gravity_mono_5mm")
    for stem in ("1a_density_1050", "2a_bidisperse_2-5mm"):
        sweep = load_sweep_config(PAPER / f"{stem}.toml")
        reduced, changes = apply_profile(sweep, "reduced")
        before = sweep.run_configs()[0][1].resolved()
        runs = [c.resolved() for _, c in reduced.run_configs()]
        one_size = stem.startswith("1a")
        points = sorted({c["state"]["inertial_number"] for c in runs})
        seeds = {I: sorted(c["seed"] for c in runs if c["state"]["inertial_number"] == I)
                 for I in points}
        assert seeds == {I: ([1, 2, 3, 4] if one_size and I >= 0.1 else [1]) for I in points}
        targets = points
        assert len(targets) == 6
        assert targets[0] == pytest.approx(3e-3) and targets[-1] == pytest.approx(0.5)
        assert np.allclose(np.diff(np.log(targets)), np.log(0.5 / 3e-3) / 5)
        for c in runs:
            assert c["cell"]["kind"] == "lees_edwards"
            assert c["cell"]["length_x"] == c["cell"]["length_z"] == c["cell"]["bed_height"]
            assert c["mixture"] == before["mixture"]
            assert c["state"]["pressure"] == before["state"]["pressure"]
            high = c["state"]["inertial_number"] >= 0.1
            assert c["sampling"]["window_strain"] == (
                (12.0 if high else 3.0) if one_size else 1.0)
        assert changes["cell"][0]["kind"] == "plane_shear"
    mono = apply_profile(load_sweep_config(PAPER / "1a_density_1050.toml"), "reduced")[0]
    bi = apply_profile(load_sweep_config(PAPER / "2a_bidisperse_2-5mm.toml"), "reduced")[0]
    assert (mono.run_configs()[0][1].cell.length_x > bi.run_configs()[0][1].cell.length_x)


def test_sigterm_stops_a_campaign_cleanly_and_it_resumes(tiny_campaign, tmp_path):
    """SIGTERM to the campaign's process: the running job checkpoints, none starts, the exit
    code is 143 with the resume command last, no worker is left; the rerun completes."""
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
           "sys.exit(main(sys.argv[1:]))", "campaign", str(tiny_campaign), "--out", str(out),
           "--profile", "quick", "--workers", "1", "--quiet"]
    proc = subprocess.Popen(cmd, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 300  # the first job has started: a bound
        while not list(out.glob("sweeps/*/runs/*/run.log")) and time.monotonic() < deadline:
            assert proc.poll() is None
            time.sleep(0.1)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=300)  # a bound, not a timing claim
        assert proc.returncode == 143, err
        assert err.strip().splitlines()[-1].startswith("continue with: granmix campaign")
        assert _group_ends(proc.pid), "a worker outlived the stopped campaign"
    finally:
        if _group_alive(proc.pid):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    record = json.loads((out / "campaign_status.json").read_text())
    assert record["interrupted"] and record["complete"] < 4
    assert record["complete"] + len(record["interrupted"]) == 4
    assert not (out / ".stop").exists()
    table = run_campaign(tiny_campaign, out, profile="quick", workers=1, quiet=True)
    assert len(table) == 4 and table["mu"].notna().all()
    again = json.loads((out / "campaign_status.json").read_text())
    assert set(again["ran"]) == set(record["interrupted"])
