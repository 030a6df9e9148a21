"""Sampling to a target error in a real run: a small Lees-Edwards box samples past its shortest
window until the mu error is below target (or its cap), and the errors it stopped on are the
ones ``granmix cg`` then reports for the same snapshots."""

import json

import pytest

from granmix.config.run import RunConfig

from .test_shear_cell import granmix

TARGETED = """
seed = 2
[cell]
kind = "lees_edwards"
length_x = 5.0
length_z = 5.0
bed_height = 5.0
[state]
inertial_number = 0.1
[protocol]
compaction_time = 20.0
max_transient_strain = 3.0
[sampling]
interval_strain = 0.05
window_strain = 0.5
target_mu_stderr = 0.03
max_window_strain = 8.0
"""


def test_a_run_samples_to_its_target_and_cg_reports_the_same_error(tmp_path):
    cfg = tmp_path / "t.toml"
    cfg.write_text(TARGETED)
    out = tmp_path / "t"
    granmix("run", str(cfg), "--out", str(out), "--quiet")
    granmix("cg", str(out))
    info = json.loads((out / "run.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert info["sampling_ended_by"] in ("target", "cap")
    shortest = round(0.5 / 0.05)
    assert info["n_snapshots"] > shortest  # 10 snapshots give ~6 % here: it had to extend
    assert info["n_snapshots"] <= round(8.0 / 0.05)
    # The run-time series is the per-snapshot bulk measure of cg: the same block average,
    # relative to the same mu (of the mean stress). Each snapshot's grid follows its own box
    # height, cg's the mean one: 0.2 % apart here (relative to the mean of the snapshots' mu
    # instead, 1.5 %).
    run_err = info["sampling_errors"]["mu_rel_stderr"]
    cg_err = summary["mu"]["stderr"] / abs(summary["mu"]["value"])
    assert run_err == pytest.approx(cg_err, rel=0.01)
    # cg analyses the snapshots after those the run set aside as transient, and says so.
    transient = info["transient_snapshots"]
    assert transient == info["sampling_errors"]["transient_snapshots"]
    assert summary["transient_snapshots"] == transient
    assert summary["n_frames"] == info["n_snapshots"] - transient
    if info["sampling_ended_by"] == "target":
        assert cg_err <= 0.03 and summary["mu"]["block_converged"]


def test_sampling_target_settings_are_checked_by_name():
    base = {"state": {"inertial_number": 0.1}}
    with pytest.raises(ValueError, match="max_window_strain caps sampling to a target"):
        RunConfig.model_validate({**base, "sampling": {"max_window_strain": 4.0}})
    with pytest.raises(ValueError, match="must be >= window_strain"):
        RunConfig.model_validate({**base, "sampling": {"target_mu_stderr": 0.02,
                                                       "window_strain": 2.0,
                                                       "max_window_strain": 1.0}})
    cfg = RunConfig.model_validate({**base, "sampling": {"target_phi_stderr": 0.001}})
    assert cfg.sampling.max_window_strain == pytest.approx(20.0)  # 10 x the default 2
    with pytest.raises(ValueError, match="not available with engine.backend = 'lammps'"):
        RunConfig.model_validate({**base, "sampling": {"target_mu_stderr": 0.02},
                                  "engine": {"backend": "lammps",
                                             "integrator": "velocity_verlet",
                                             "contact": {"history": "projected"}}})
