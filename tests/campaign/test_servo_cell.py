"""The wall cell's top-plate servo in shear (docs/servo.md): it holds P and leaves the bulk
profile symmetric, at a high and a low inertial number, on a reduced cell (~290 grains).

Measures (as benchmarks/servo_acceptance.py, on the `granmix cg` profiles): the mean plate
normal stress over the sampling window against P, and the least-squares shear rate of the
upper half of the analysed bulk over that of the lower half (1 for a linear profile)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from granmix.campaign.run.experiment import run_experiment
from granmix.config.run import RunConfig
from granmix.rheology.measures import coarse_grain_run

# Reduced cell: the densest random insertion (0.35), so that compaction needs less plate
# travel at v_c (10 D43 x (0.6 / 0.35 - 1) / 0.5 sqrt(P / rho_s) = 14 t_p), inside 20 t_p.
CELL = {"length_x": 5.0, "length_z": 5.0, "bed_height": 10.0, "initial_solid_fraction": 0.35}
# (target I, transient strain, sampling window strain, steady window strain): 48 t_p and 30 t_p
# of sampling. At I = 0.5 the steady window is 3 strain: in so small a cell the bed overshoots
# its steady gap after the ramp, and a 1-strain window's halves agree on the turning point
# (seeds 1, 4, 7 passed there at ~2.5 strain, their first sampling chunk at 0.61-0.68 P and
# their window means 0.9-4 % below P).
CASES = {"high": (0.5, 12.0, 24.0, 3.0), "low": (0.1, 2.0, 3.0, 1.0)}
SEEDS = (1, 2, 3)
# Measured on this cell (AMD EPYC with AVX-512, numba 0.68), seeds 1-8: plate stress / P - 1 =
# +0.39, -0.20, +0.26, +0.29, -0.57, -0.85, -1.32, +0.83 % (high: mean -0.15, sd 0.7 %),
# -0.04, -0.13, -0.19, -1.74, -1.64, -0.67, -0.82, +0.15 % (low: mean -0.64, sd 0.7 %; over
# 30 t_p the window mean still carries the slow damper's c_s dh / (P A T), the gap wandering by
# ~0.2 D43); upper / lower shear rate 1.06, 0.93, 1.03, 1.00, 1.04, 0.89, 0.90, 0.90 (high),
# 0.78, 1.15, 1.23, 1.00, 0.64, 1.47, 1.05, 0.68 (low: a 4 D43 bulk, halves of 2 D43 under a
# 2 D43 kernel). One trajectory is one draw of that scatter, and another processor draws
# another: the criteria judge the mean of three seeds (sd of the mean 0.4 % for the plate,
# 0.04 / 0.17 for the ratios), each seed only against gross failure.
# At 0.1 one 30 t_p window scatters by ~0.9 % from the plate's momentum alone, M_s dv / (P A T)
# (docs/servo.md, "the error of one window, term by term"), so the mean of three by ~0.5 %.
PLATE_TOLERANCE = {"high": 0.01, "low": 0.02}  # |mean error|: the criterion
PLATE_SEED_TOLERANCE = 0.03  # any one seed: ~4 sd
SYMMETRY_TOLERANCE = {"high": 0.1, "low": 0.4}  # |mean ratio - 1|: ~2.5 sd of the mean


# A bed that stays steady at I = 0.1 over a long window (docs/servo.md, "the error of one
# window, term by term"): 4 and 5 mm grains, 50/50 by volume, which neither compact nor order
# there as one size does.
STEADY_BED = {"phase": [{"diameter_mm": 4.0, "fraction": 0.5},
                        {"diameter_mm": 5.0, "fraction": 0.5}]}


def config(I: float, transient: float, window: float, steady_window: float,
           seed: int, mixture: dict | None = None) -> RunConfig:
    return RunConfig.model_validate({
        "seed": seed, "cell": CELL, "state": {"pressure": 2000.0, "inertial_number": I},
        "protocol": {"compaction_time": 20.0, "ramp_strain": 0.2,
                     "steady_window_strain": steady_window, "max_transient_strain": transient},
        "sampling": {"interval_strain": window / 20, "window_strain": window},
        **({"mixture": mixture} if mixture else {})})


def measure(case: str, seed: int, folder, cfg: RunConfig | None = None) -> dict:
    """Run a case (or ``cfg``), coarse-grain it; the plate stress error and the halves' rate
    ratio."""
    info = run_experiment(cfg or config(*CASES[case], seed), folder, threads=1, quiet=True,
                          handle_signals=False)
    coarse_grain_run(folder)
    ds = xr.open_dataset(folder / "profiles.nc")
    mask = ds["analysed"].values.astype(bool)
    y, vx = ds["y"].values[mask], ds["velocity"].values[mask, 0]
    mid = 0.5 * (y[0] + y[-1])
    lower, upper = y <= mid, y >= mid
    ratio = np.polyfit(y[upper], vx[upper], 1)[0] / np.polyfit(y[lower], vx[lower], 1)[0]
    return {"plate_error": info["plate_normal_stress"] / info["pressure"] - 1.0,
            "rate_ratio": float(ratio), "wall_time": info["wall_time"]}


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request, tmp_path_factory):
    results = []
    for seed in SEEDS:
        folder = tmp_path_factory.mktemp(f"{request.param}-{seed}")
        results.append(measure(request.param, seed, folder))
        (folder / "measured.json").write_text(json.dumps(results[-1]))
    return request.param, results


def test_servo_holds_the_plate_stress(case):
    """The relative law has no bias (docs/servo.md): a window mean misses P only by the plate's
    momentum and gap changes over the window, a fluctuation (48 t_p at I = 0.5, 30 t_p at 0.1).
    Criterion: the seeds' mean error within 1 % at I = 0.5 and 2 % at 0.1 (its short window),
    each seed within 3 % (the old servo, with the bed started at rest: +1.8 % at 0.5 and -1.0 %
    at 0.1 in a larger cell; a biased law misses in every seed alike)."""
    name, results = case
    errors = [r["plate_error"] for r in results]
    assert abs(np.mean(errors)) < PLATE_TOLERANCE[name]
    assert max(abs(e) for e in errors) < PLATE_SEED_TOLERANCE


def test_bulk_shear_rate_is_the_same_in_both_halves(case):
    """Upper / lower bulk shear rate, mean of the seeds; a profile localised under the plate
    gives >> 1 in every seed (the old servo with the bed started at rest, 6 x 6 x 12 D43: 2.96
    at I = 0.5, 1.69 at 0.1). Tolerances: 2.5 sd of the mean of three (measured scatter above)."""
    name, results = case
    assert abs(np.mean([r["rate_ratio"] for r in results]) - 1.0) < SYMMETRY_TOLERANCE[name]


@pytest.mark.slow
def test_servo_holds_the_plate_stress_to_one_percent_at_low_I_in_a_steady_bed(tmp_path):
    """The low case's 1 %: over 12 strain (120 t_p) the plate's momentum term falls to ~0.2 %
    of P, and a bed that stays steady carries no slow-damper drag. Measured (AMD EPYC, seeds
    1-6): -0.30, -0.12, +0.06, -0.17, -0.28, -0.25 % (mean -0.18, sd 0.13 %; ~20 s a run).
    Criterion: the mean of three seeds and each seed within 1 % (>= 5 sd of one seed)."""
    I, transient, _, steady_window = CASES["low"]
    errors = [measure("low", seed, tmp_path / f"s{seed}",
                      config(I, transient, 12.0, steady_window, seed, STEADY_BED))["plate_error"]
              for seed in SEEDS]
    assert abs(np.mean(errors)) < 0.01
    assert max(abs(e) for e in errors) < 0.01
