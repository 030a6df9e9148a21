"""A tiny real campaign end to end: campaign -> calibrate -> predict --coefficients -> figures."""

from __future__ import annotations

import json
import tomllib

import pytest
import tomli_w

from granmix.cli.app import main


def _sweep(label, phases, seed):
    return {
        "sweep": {"inertial_numbers": [0.1, 0.3, 0.6], "label": label},
        "seed": seed,
        "mixture": {"phase": phases, "normalise": True},
        "cell": {"length_x": 4.0, "length_z": 4.0, "bed_height": 6.0},
        "state": {"pressure": 2000.0},
        "protocol": {"compaction_time": 5.0, "ramp_strain": 0.05, "steady_window_strain": 0.3,
                     "steady_rel_tol": 0.2, "max_transient_strain": 0.5},
        "sampling": {"interval_strain": 0.05, "window_strain": 0.5},
    }


@pytest.mark.slow
def test_tiny_campaign_to_calibrated_prediction_and_figures(tmp_path, capsys):
    configs = tmp_path / "configs"
    configs.mkdir()
    mono = {"diameter_mm": 5.0, "friction": 0.53}
    sweeps = {
        "a_d5": _sweep("d 5 mm", [mono], 1),
        "b_d4": _sweep("d 4 mm", [{**mono, "diameter_mm": 4.0}], 2),
        "c_mu025": _sweep("mu_p 0.25", [{**mono, "friction": 0.25}], 3),
        "d_bi": _sweep("4-5 mm", [{**mono, "fraction": 0.5},
                                  {**mono, "diameter_mm": 4.0, "fraction": 0.5}], 4),
    }
    for name, cfg in sweeps.items():
        (configs / f"{name}.toml").write_text(tomli_w.dumps(cfg))
    out = tmp_path / "campaign"
    assert main(["campaign", str(configs), "--out", str(out), "--workers", "1", "-q"]) == 0
    assert main(["calibrate", str(out), "-q"]) == 0
    doc = tomllib.loads((out / "coefficients.toml").read_text())
    assert doc["monodisperse"]["status"] == "calibrated"
    assert set(doc["monodisperse"]["sweeps"]) == {"d 5 mm", "d 4 mm"}
    assert doc["friction_law"]["status"] == "missing"  # two frictions only
    assert doc["size_corrections"]["status"] == "missing"  # one size mixture only
    assert doc["sweeps"]["4-5 mm"]["family"] == "size_mixture"
    # Six points over 0.1 <= I <= 0.6 may leave a parameter on a bound (mu1 -> 0, say):
    # then it has no interval and the file says so; every other one has an interval.
    mono = doc["monodisperse"]
    on_bound = mono["quality"]["mu"]["at_bound"] + mono["quality"]["phi"]["at_bound"]
    for name, entry in mono["coefficients"].items():
        lo, hi = entry["ci95"]
        if name in on_bound:
            assert any(name in text for text in mono["warnings"])
        else:
            assert lo <= entry["value"] <= hi

    capsys.readouterr()
    assert main(["predict", "--phase", "d=5mm", "--I", "0.3", "--json",
                 "--coefficients", str(out / "coefficients.toml")]) == 0
    pred = json.loads(capsys.readouterr().out)
    mono_fit = doc["monodisperse"]["coefficients"]
    assert pred["params"]["mu1"] == mono_fit["mu1"]["value"]
    assert main(["predict", "--phase", "d=5mm,frac=0.5", "--phase", "d=4mm,frac=0.5",
                 "--coefficients", str(out / "coefficients.toml")]) == 2
    assert "size_corrections" in capsys.readouterr().err

    assert main(["figures", str(out)]) == 0
    drawn = {p.name for p in (out / "figures").iterdir()}
    for stem in ("family_monodisperse", "family_size_mixture", "parity_paper_model",
                 "parity_calibration", "scaling_modified", "mu_prediction"):
        assert f"{stem}.png" in drawn and f"{stem}.pdf" in drawn
