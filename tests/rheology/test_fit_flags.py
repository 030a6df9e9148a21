"""Fits write what the data determine: mu(I) and phi(I) without the scaling cubic when there
are too few points, parameters with useless intervals flagged "not determined", runs with
warnings (not steady, I far from target, pressure error) left out unless asked for."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from granmix.cli.app import main
from granmix.rheology.fits import determined, fit_rheology
from granmix.rheology.quality import flagged, run_warnings, short_error_bars

sys.path.insert(0, str(Path(__file__).parents[1] / "figures"))
from synthetic_sweeps import MONO, sweep  # noqa: E402


@pytest.mark.parametrize("value, ci, ok", [
    (0.38, (0.36, 0.40), True),
    (0.21, (-0.88, 1.30), False),   # spans zero (the mu1 of a 5-point sweep)
    (2.5, (-40.0, 45.0), False),
    (1.0, (0.2, 1.3), False),       # excludes zero but wider than the value
    (-0.5, (-0.7, -0.3), True),     # a negative parameter, well determined
    (0.3, (float("nan"), float("nan")), False),  # on a bound: no interval
])
def test_determined_needs_an_interval_clear_of_zero_and_narrower_than_the_value(value, ci,
                                                                                 ok):
    assert determined(value, ci) is ok


def test_four_points_fit_mu_and_phi_though_the_scaling_cubic_cannot_be():
    table = sweep(MONO, "mono", n=4, I_range=(0.01, 0.5), seed=3)
    fit = fit_rheology(table)
    assert fit["mu1"] is not None and fit["phic"] is not None
    assert fit["scaling"] is None
    assert any("scaling laws not fitted" in n for n in fit["notes"])
    assert set(fit["quality"]) == {"mu", "phi"}


def test_poorly_constrained_parameters_are_listed_as_not_determined():
    # 5 points on a narrow I range with 5 % noise: I0 and the phi law's a, gamma are not
    # pinned down by such data (intervals span zero or exceed the value)
    table = sweep(MONO, "mono", n=5, I_range=(0.05, 0.2), seed=4, rel_mu=0.05, abs_phi=0.01)
    fit = fit_rheology(table)
    flagged_names = {k for k in ("mu1", "mu2", "I0", "phic", "a", "gamma")
                     if fit[k] is not None and not fit[k]["determined"]}
    assert flagged_names, fit
    assert flagged_names <= set(fit["not_determined"])
    for k in flagged_names:  # consistent with the rule, from the stored interval
        assert not determined(fit[k]["value"], fit[k]["ci95"] if None not in fit[k]["ci95"]
                              else (np.nan, np.nan))


def test_run_warnings_name_each_problem():
    ok = {"steady": True, "I": 0.105, "target_inertial_number": 0.1, "pressure_error": 0.004}
    assert run_warnings(ok) == []
    w = run_warnings({**ok, "steady": False, "I": 0.152, "target_inertial_number": 0.4,
                      "pressure_error": 0.03})
    assert w[0] == "not steady" and "62% from its target 0.4" in w[1] and "3.0%" in w[2]
    # a table read back from CSV holds the text "false": the same warning; not recorded: none
    assert run_warnings({**ok, "steady": "false"}) == ["not steady"]
    assert run_warnings({**ok, "steady": float("nan")}) == []
    # within 20 % and 1 %: fine; a top-speed sweep has no target I
    assert run_warnings({**ok, "I": 0.119, "pressure_error": 0.0099}) == []
    assert run_warnings({**ok, "I": 0.5, "target_inertial_number": None}) == []
    # sampled to a target error: reaching the strain cap first is a warning, the target not
    assert run_warnings({**ok, "sampling_ended_by": "target"}) == []
    assert "max_window_strain" in run_warnings({**ok, "sampling_ended_by": "cap"})[0]
    # an ordered bulk (the 12 D43 wall cell at I = 3e-3 measured 0.243); an amorphous one of
    # one size measures up to 0.213; a row from before the order was measured has none
    assert run_warnings({**ok, "q6_bar": 0.243}) == ["bulk ordered: q6_bar 0.243 > 0.23 "
                                                      "(amorphous: ~0.21)"]
    assert run_warnings({**ok, "q6_bar": 0.213}) == []
    assert run_warnings({**ok, "q6_bar": None}) == []
    # a localised shear (the 20 D43 wall cell at target I = 0.0083 measured R^2 0.735); the
    # the reduced campaign's Lees-Edwards runs measure >= 0.987
    assert run_warnings({**ok, "profile_r2": 0.735}) == [
        "velocity profile not linear: R^2 0.735 < 0.98 (shear localised)"]
    assert run_warnings({**ok, "profile_r2": 0.987}) == []


def test_short_error_bars_are_named_but_not_flagged():
    """phi at I = 0.5 in a 6 D43 box holds ~8 effective samples after 16 strain: its error bar
    is named as short, the point is not a warning (its value is as good as any); a row from
    before the column existed names nothing."""
    row = {"steady": True, "mu_effective_samples": 575.0, "phi_effective_samples": 8.0}
    assert short_error_bars(row) == ["phi"] and run_warnings(row) == []
    assert short_error_bars({**row, "phi_effective_samples": 15.7}) == []
    assert short_error_bars({**row, "mu_effective_samples": 9.9}) == ["mu", "phi"]
    assert short_error_bars({"steady": True}) == []


def test_sweep_summary_counts_the_short_error_bars(tmp_path, capsys):
    import pandas as pd

    from granmix.cli.sweep import _print_summary

    table = pd.DataFrame({"job": ["I0.5_a", "I0.01_b"], "warnings": ["", ""],
                          "mu_effective_samples": [575.0, 120.0],
                          "phi_effective_samples": [8.0, 40.0]})
    _print_summary(table, tmp_path, quiet=False)
    shown = capsys.readouterr().out
    assert "2 runs in" in shown and "with warnings" not in shown
    assert "note: 1 runs' error bars come from fewer than 10 effective samples" in shown
    assert "I0.5_a (phi)" in shown and "I0.01_b" not in shown


def test_fit_leaves_out_runs_with_warnings_unless_asked(tmp_path, capsys):
    table = sweep(MONO, "mono", n=8, I_range=(0.005, 0.5), seed=5)
    table["job"] = [f"I{i:.3g}_x" for i in table["I"]]
    table["steady"] = True
    table["pressure_error"] = 0.001
    table["target_inertial_number"] = table["I"]
    table.loc[2, "steady"] = False
    table.loc[5, "mu"] += 0.3  # the unsteady-looking outlier must not pull the fit
    table.loc[5, "pressure_error"] = 0.05
    assert flagged(table).tolist() == [k in (2, 5) for k in range(8)]
    table.to_parquet(tmp_path / "results.parquet")
    assert main(["fit", str(tmp_path)]) == 0
    shown = capsys.readouterr().out
    fit = json.loads((tmp_path / "fit.json").read_text())
    assert fit["n_points"] == 6 and sorted(fit["excluded_runs"]) == sorted(table["job"][[2, 5]])
    assert "left out (2 runs with warnings" in shown and "mu1 =" in shown
    assert main(["fit", str(tmp_path), "--include-unsteady"]) == 0
    every = json.loads((tmp_path / "fit.json").read_text())
    assert every["n_points"] == 8 and every["excluded_runs"] == []
    # the outlier moved the fit when it was included: the exclusion mattered
    assert abs(every["mu2"]["value"] - fit["mu2"]["value"]) > 0.01


def test_figures_draw_flagged_runs_grey_with_a_legend_entry(tmp_path):
    from granmix.figures.curves import plot_mu_phi_of_I
    from granmix.figures.style import FLAGGED_COLOUR, FLAGGED_LABEL, series_of
    from granmix.rheology.model import MONODISPERSE

    table = sweep(MONO, "mono", n=6, seed=6)
    table["steady"] = [True, True, False, True, True, True]
    series = series_of(table)
    fig = plot_mu_phi_of_I(series, {}, {"mono": (MONODISPERSE, "paper")})
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert FLAGGED_LABEL in labels
    grey = [line for line in ax.lines if line.get_color() == FLAGGED_COLOUR
            and line.get_marker() == series[0].marker]  # not the error bars' caps
    assert len(grey) == 1 and np.allclose(grey[0].get_xdata(), table["I"][[2]])
    assert series[0].flagged.tolist() == [False, False, True, False, False, False]
