"""Replicas of a state point combined into one point: the error formula, its coverage, and the
table and calibration built on it (docs/calibration.md#replicas)."""

import numpy as np
import pandas as pd
import pytest

from granmix.rheology.calibration import calibrate
from granmix.rheology.replicas import combine, combine_replicas
from granmix.rheology.synthetic_campaign import synthetic_campaign


def test_combine_propagates_errors_when_the_realisations_agree_and_scales_them_when_not():
    # Agreeing within their errors (chi2 / (n - 1) = 0.5 < 1): the propagated error.
    mean, err = combine([1.0, 1.1], [0.1, 0.1])
    assert mean == pytest.approx(1.05)
    assert err == pytest.approx(np.sqrt(0.02) / 2)
    # Four errors apart (chi2 = 8): the Birge ratio sqrt(8) widens it.
    mean, err = combine([1.0, 1.4], [0.1, 0.1])
    assert err == pytest.approx(np.sqrt(0.02) / 2 * np.sqrt(8.0))
    # A failed realisation is left out; one left is itself; none is NaN.
    assert combine([2.0, np.nan], [0.3, 0.1]) == (2.0, 0.3)
    assert np.isnan(combine([np.nan], [0.1])[0])
    # Without errors: the standard error of the mean of the values.
    assert combine([1.0, 3.0], [np.nan, np.nan])[1] == pytest.approx(1.0)


@pytest.mark.parametrize("true_over_stated", [1.0, 2.0])
def test_birge_scaled_error_covers_the_truth_even_when_the_run_errors_are_too_small(
        true_over_stated):
    """Two realisations drawn about a known value. With honest errors the 95 % interval
    covers it about 95 % of the time (the scale factor only widens: measured 0.961 in 4000
    draws, binomial scatter 0.003); with errors half the true scatter, as a small box's block
    errors against its seed-to-seed scatter, the propagated error covers 67 % and the scaled
    one 81 % (measured): the scaling recovers a large part of what the scatter shows."""
    rng = np.random.default_rng(3)
    draws = 4000
    covered = scaled_only = 0
    for _ in range(draws):
        x = rng.normal(0.0, true_over_stated, 2)
        mean, err = combine(x, [1.0, 1.0])
        covered += abs(mean) <= 1.96 * err
        scaled_only += abs(mean) <= 1.96 * np.sqrt(2.0) / 2
    if true_over_stated == 1.0:
        assert 0.94 <= covered / draws <= 0.98
    else:
        assert covered / draws >= scaled_only / draws + 0.1


def _runs(table: pd.DataFrame) -> pd.DataFrame:
    """Campaign-table columns the combination reads, added to a synthetic campaign."""
    table = table.copy()
    table["target_inertial_number"] = table["I"]
    table["job"] = [f"I{i:.4g}_{k}" for k, i in enumerate(table["I"])]
    table["steady"] = True
    table["wall_time"] = 100.0 + np.arange(len(table))
    return table


def test_combine_replicas_makes_one_row_per_state_point_and_keeps_single_points():
    runs = _runs(synthetic_campaign(5))
    twice = runs.iloc[:3].copy()
    twice["mu"] = twice["mu"] * 1.02
    twice["job"] = twice["job"] + "_s2"
    twice.loc[twice.index[0], "steady"] = False
    table = pd.concat([runs, twice], ignore_index=True)
    points = combine_replicas(table)
    assert len(points) == len(runs)
    assert list(points["replicas"]) == [2, 2, 2] + [1] * (len(runs) - 3)
    assert points["mu"].iloc[:3].to_numpy() == pytest.approx(runs["mu"].iloc[:3] * 1.01)
    assert points["job"].iloc[0] == f"{runs['job'].iloc[0]}+{runs['job'].iloc[0]}_s2"
    assert not points["steady"].iloc[0] and points["steady"].iloc[1]
    # what a combined point cost is what its realisations cost together
    assert points["wall_time"].iloc[0] == pytest.approx(2 * runs["wall_time"].iloc[0])
    single = points.iloc[3:].drop(columns="replicas").reset_index(drop=True)
    pd.testing.assert_frame_equal(single, runs.iloc[3:].reset_index(drop=True))
    # The same target in another sweep is another state point.
    other = runs.iloc[:1].copy()
    other["sweep"] = "another"
    assert len(combine_replicas(pd.concat([runs, other], ignore_index=True))) == len(runs) + 1


def test_a_campaign_run_twice_calibrates_to_the_same_laws():
    """Every run repeated with the same values: one point per state point again, so the
    fitted coefficients are the same (identical realisations only shrink the errors, by
    sqrt(2), the same for every point: the least-squares estimate does not move; the fits
    converge to the same values within a thousandth of each coefficient's error)."""
    runs = _runs(synthetic_campaign(11))
    once = calibrate(runs, sweep_fits=False)
    both = calibrate(pd.concat([runs, runs], ignore_index=True), sweep_fits=False)
    assert (both.n_runs, both.n_points) == (2 * len(runs), len(runs))
    for law in ("monodisperse", "friction_law", "size_corrections"):
        a, b = once[law].coefficients(), both[law].coefficients()
        assert a.keys() == b.keys() and a
        for name in a:
            # to the optimiser's convergence: a thousandth of the coefficient's own error
            assert abs(b[name]["value"] - a[name]["value"]) <= 1e-3 * a[name]["stderr"], \
                (law, name)
