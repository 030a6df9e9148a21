"""Scatter of collapse points about the paper's cubics (docs/collapse.md#scatter): points made
from a cubic with known multiplicative log-normal noise give the analytic rms and fractions;
the per-bin selection of gravity runs; a missing geometry column is one clear line."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from granmix.config.sweep import SweepConfig
from granmix.core.errors import InputError
from granmix.rheology.collapse import collapse_scatter, run_points, scatter_stats
from granmix.rheology.model import SCALING_EXPONENT
from granmix.rheology.scaling_fits import PAPER_CUBICS, cubic

N = 20_000  # points per geometry: the sampling error of a fraction is <= 0.0035


def synthetic(law: str, noise: float, geometry: str, seed: int) -> pd.DataFrame:
    """Points whose scaled stress ratio is the paper's cubic times exp(eps), eps ~ N(0, s)."""
    rng = np.random.default_rng(seed)
    I = 10 ** rng.uniform(-3, 0, N)
    Theta = 10 ** rng.uniform(-4, -1, N)
    phi = rng.uniform(0.45, 0.6, N)
    scaled = np.exp(cubic(np.log(I), PAPER_CUBICS[law]) + rng.normal(0, noise, N))
    mu = scaled / Theta**SCALING_EXPONENT * (phi**2 if law == "modified" else 1.0)
    return pd.DataFrame({"geometry": geometry, "dispersity": "mono", "I": I, "mu": mu,
                         "Theta": Theta, "phi": phi})


def expected_within(q: float, s: float) -> float:
    """P(|exp(-eps) - 1| <= q) for eps ~ N(0, s^2): -ln(1 + q) <= eps <= -ln(1 - q)."""
    return stats.norm.cdf(-math.log(1 - q) / s) - stats.norm.cdf(-math.log(1 + q) / s)


@pytest.mark.parametrize(("law", "noise", "geometry"), [("modified", 0.10, "simple_shear"),
                                                         ("kim_kamrin", 0.03, "gravity")])
def test_scatter_of_noisy_cubic_points_is_the_noise(law, noise, geometry):
    """rms ln residual = s (relative sampling error 1/sqrt(2N) = 0.5 %: 2 % allowed); fraction
    within 5 % and 15 % as the normal integral (sampling error <= 0.0035: 0.015 allowed)."""
    points = pd.concat([synthetic("modified", 0.10, "simple_shear", 1),
                        synthetic("kim_kamrin", 0.03, "gravity", 2)], ignore_index=True)
    rows = collapse_scatter(points)["rows"]
    row = next(r for r in rows if r["geometry"] == geometry and r["law"] == law
               and r["dispersity"] == "all")
    assert row["n"] == N
    assert row["rms_ln"] == pytest.approx(noise, rel=0.02)
    for q, key in ((0.05, "within_5pct"), (0.15, "within_15pct")):
        assert row[key] == pytest.approx(expected_within(q, noise), abs=0.015)
    # no slope points: a row with n = 0 and no statistics, not a NaN
    empty = [r for r in rows if r["geometry"] == "slope"]
    assert empty and all(r["n"] == 0 and r["rms_ln"] is None for r in empty)


def test_exact_points_are_all_within_and_offsets_are_counted_exactly():
    """r = 0 gives rms 0 and all points within 5 %; a factor 1.1 on mu (mu_pred / mu = 1/1.1,
    9.1 % off) is outside 5 % and inside 15 %."""
    assert scatter_stats(np.zeros(7)) == {"n": 7, "rms_ln": 0.0, "within_5pct": 1.0,
                                          "within_15pct": 1.0}
    st = scatter_stats(np.full(4, math.log(1.1)))
    assert st["rms_ln"] == pytest.approx(math.log(1.1))
    assert (st["within_5pct"], st["within_15pct"]) == (0.0, 1.0)


def test_missing_geometry_column_is_one_clear_line():
    points = synthetic("modified", 0.1, "simple_shear", 3).drop(columns="geometry")
    with pytest.raises(InputError, match="no column 'geometry'") as info:
        collapse_scatter(points)
    assert "\n" not in str(info.value)


def test_unknown_geometry_is_refused():
    points = synthetic("modified", 0.1, "couette", 3)
    with pytest.raises(InputError, match="couette"):
        collapse_scatter(points)


def _local(values: dict) -> dict:
    n = len(values["I"])
    local = {"y": list(np.linspace(0.02, 0.08, n))}
    for k, v in values.items():
        local[k] = {"value": list(v), "stderr": [0.1 * abs(x) if x is not None else None
                                                 for x in v]}
    local["I"]["stderr"] = [1e-3] * n
    return local


def test_gravity_bins_that_do_not_yield_or_are_not_finite_are_left_out():
    """One point per analysed bin; a bin with I <= 2 stderr(I) (no measurable shear rate),
    or a Theta that is missing, is not a point; two-size mixtures are polydisperse."""
    local = _local({"I": [0.1, 0.05, 1.5e-3, 0.2], "mu": [0.4, 0.35, 0.3, 0.45],
                    "phi": [0.58, 0.59, 0.6, 0.57], "Theta": [1e-3, 5e-4, 1e-4, None]})
    summary = {"mode": "gravity", "local": local}
    info = {"config": {"mixture": {"phase": [{"diameter_mm": 2.0}, {"diameter_mm": 5.0}]}},
            "steady": True, "pressure_error": 0.002}
    rows = run_points(summary, info, job="v1")
    assert [r["I"] for r in rows] == [0.1, 0.05]
    assert all(r["geometry"] == "gravity" and r["dispersity"] == "poly" for r in rows)
    assert not any(r["flagged"] for r in rows)
    info["pressure_error"] = 0.05  # the plate missed P: every bin of the run is doubtful
    assert all(r["flagged"] for r in run_points(summary, info))


def test_a_results_table_alone_is_bulk_simple_shear_and_a_gravity_table_is_refused(tmp_path):
    """Without run folders a results table gives its rows as simple shear (sizes from
    sweep.json, else unknown); a gravity sweep's table is refused (its points are bins)."""
    from granmix.rheology.collapse import collapse_points

    folder = tmp_path / "le"
    folder.mkdir()
    pd.DataFrame({"job": ["a", "b"], "I": [0.01, 0.1], "mu": [0.3, 0.4], "phi": [0.59, 0.57],
                  "Theta": [1e-4, 3e-3]}).to_csv(folder / "results.csv", index=False)
    points = collapse_points([folder])
    assert list(points["geometry"]) == ["simple_shear"] * 2
    assert set(points["dispersity"]) == {"unknown"}

    def write_sweep(mixture: dict, gravity: str) -> None:  # as granmix sweep writes it
        sweep = SweepConfig.from_dict({"sweep": {"inertial_numbers": [0.01, 0.1]},
                                       "mixture": mixture, "cell": {"gravity": gravity}})
        (folder / "sweep.json").write_text(json.dumps(sweep.model_dump(mode="json")))

    write_sweep({"phase": [{"diameter_mm": 5.0}]}, "none")
    assert set(collapse_points([folder])["dispersity"]) == {"mono"}
    write_sweep({"phase": [{"diameter_mm": 2.0, "fraction": 0.5},
                           {"diameter_mm": 5.0, "fraction": 0.5}]}, "none")
    assert set(collapse_points([folder])["dispersity"]) == {"poly"}
    write_sweep({"phase": [{"diameter_mm": 5.0}]}, "slope")
    with pytest.raises(InputError, match="gravity or slope sweep"):
        collapse_points([folder])


def test_sizes_of_a_run_config_are_the_mixtures():
    """One size by Mixture.is_single_size (diameters equal to 1e-9 relative); a phase of
    fraction 0 holds no grains; a density mixture of one size is mono; a diameter file unknown."""
    from granmix.rheology.collapse import dispersity

    def config(*phases, **mixture):
        keys = ("diameter_mm", "fraction", "density")  # density given or left to default
        return {"mixture": {"phase": [dict(zip(keys, p, strict=False)) for p in phases],
                            **mixture}}

    assert dispersity(config((5.0, 0.5), (5.0 * (1 + 1e-12), 0.5))) == "mono"
    assert dispersity(config((5.0, 0.5, 500.0), (5.0, 0.5, 2500.0))) == "mono"
    assert dispersity(config((2.0, 0.5), (5.0, 0.5))) == "poly"
    assert dispersity(config((5.0, 1.0), (2.0, 0.0))) == "mono"
    assert dispersity(config(diameter_file="d.txt")) == "unknown"


def test_scatter_and_mu_prediction_count_the_same_points_within_each_band():
    """The collapse's mu_pred = mu exp(-r) is the Fig. 8 prediction: on the same points both
    give the same fractions (mu scaled by 1.03, 1.10, 1.25: within 5 %, 15 %, neither)."""
    from granmix.rheology.scaling_fits import mu_prediction_stats

    points = synthetic("modified", 0.0, "simple_shear", 4).iloc[:30].copy()
    points["mu"] *= np.repeat([1.03, 1.10, 1.25], 10)
    got = {}
    for law in ("modified", "kim_kamrin"):
        row = next(r for r in collapse_scatter(points)["rows"]
                   if r["law"] == law and r["geometry"] == "simple_shear")
        fig8 = mu_prediction_stats(points["I"], points["mu"], points["Theta"], points["phi"],
                                   law=law)
        got[law] = (row["within_5pct"], row["within_15pct"])
        assert got[law] == (fig8["within_5pct"], fig8["within_15pct"])
    assert got["modified"] == (pytest.approx(1 / 3), pytest.approx(2 / 3))
