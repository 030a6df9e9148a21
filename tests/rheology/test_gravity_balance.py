"""Per-bin measures of a gravity bed conserve momentum (docs/collapse.md#conservation): in a
bed settled by the engine under gravity and the top plate's servo, each analysed bin's
sigma_yy equals the load above it, the plate's stress plus the weight of the grains above the
bin, both from the same coarse-grained fields."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granmix.campaign.cells import build_cell
from granmix.config.run import RunConfig
from granmix.rheology.gravity_balance import load_above
from granmix.rheology.measures import coarse_grain_frames

G = 60.0  # [m/s^2]: the bed's weight is ~0.5 P over 9 D43 (at 9.81 it would be 8 %)
# 4 x 4 x 8 D43, ~140 grains; soft contacts and a coarse step (kappa = 200, dt = t_c / 20)
# only change the overlaps (0.5 % of d), not the balance of a bed at rest, and make the
# 20 t_p of compaction and settling ~3500 steps.
CONFIG = {"cell": {"length_x": 4.0, "length_z": 4.0, "bed_height": 8.0,
                   "initial_solid_fraction": 0.35, "gravity": "vertical", "g": G},
          "state": {"pressure": 2000.0, "inertial_number": 0.1},
          "engine": {"dt_factor": 20.0, "contact": {"kappa": 200.0}}}
SETTLE, EVERY, FRAMES = 20.0, 0.5, 5  # [t_p], [t_p], snapshots averaged
# A size mixture, 2.5 and 5 mm half the solid volume each (D43 = 3.75 mm, 373 grains with the
# plates', mono 202): the balance holds for the mixture's fields (phi sums both phases). g scaled
# by 5 / 3.75 keeps the weight's share of the load; kappa = 800 keeps the 2.5 mm grains' overlaps
# under the engine's 5 % limit (200 exceeds it), and 60 t_p of settling brings the plate to P
# (after 20 t_p its stress was 0.96-1.00 P and the balance off by up to 5.8 %).
MIXTURE = {"mixture": {"normalise": False, "phase": [{"diameter_mm": 2.5, "fraction": 0.5},
                                                     {"diameter_mm": 5.0, "fraction": 0.5}]},
           "cell": {**CONFIG["cell"], "g": G * 5.0 / 3.75},
           "engine": {"dt_factor": 20.0, "contact": {"kappa": 800.0}}}
BEDS = {"mono_5mm": ({}, SETTLE), "bi_2.5-5mm": (MIXTURE, 60.0)}  # config, settling [t_p]
# Measured, seeds 1-4: (sigma_yy - W) / (W - sigma_top) within -0.81 % .. +0.81 % (mono: the
# bed is still settling at ~1e-3 m/s), -0.02 % .. +0.07 % (bi); 3 % is ~4 times the largest.
TOLERANCE = 0.03


@pytest.fixture(scope="module", params=sorted(BEDS))
def settled_bed(request):
    overrides, settle = BEDS[request.param]
    cfg = RunConfig.model_validate({"seed": 1, **CONFIG, **overrides})
    cell = build_cell(cfg, threads=1)
    sim = cell.simulation
    t_p = cell.D43 * math.sqrt(cell.rho_s / cfg.state.pressure)
    sim.run(int(settle * t_p / sim.dt))
    frames = []
    for _ in range(FRAMES):
        sim.run(int(EVERY * t_p / sim.dt))
        frames.append(cell.snapshot_frame(sim.frame()))
    attrs = {"D43": cell.D43, "rho_s": cell.rho_s, "geometry": "plane_shear",
             "gravity": cell.gravity.tolist()}
    ds, summary = coarse_grain_frames(frames, attrs, n_bins=40)
    top = np.mean([f.walls["top_force"][1] for f in frames]) / cell.area
    return ds, summary, top, cell


def test_each_bins_sigma_yy_is_the_load_above_it(settled_bed):
    ds, summary, top, cell = settled_bed
    assert summary["mode"] == "gravity"
    assert top == pytest.approx(2000.0, rel=0.02)  # the servo holds P on the settled bed
    y = ds["y"].values
    phi = ds["phi"].values
    mask = ds["analysed"].values.astype(bool)
    assert mask.sum() >= 4
    load = load_above(y, phi * cell.rho_s, cell.gravity[1], top)
    weight = load - top
    sigma_yy = ds["stress"].values[:, 1, 1]
    err = (sigma_yy[mask] - load[mask]) / weight[mask]
    assert np.all(np.abs(err) < TOLERANCE), err
    # the weight above the analysed bins is a real part of the load (not lost in P)
    assert weight[mask].min() > 0.2 * top


def test_load_above_is_the_weight_of_a_uniform_layer():
    """Exact for a uniform density: W(y) = sigma_top + rho g (y_max - y)."""
    y = np.linspace(0.0, 0.1, 11)
    W = load_above(y, np.full(11, 600.0), -9.81, 100.0)
    np.testing.assert_allclose(W, 100.0 + 600.0 * 9.81 * (0.1 - y), rtol=1e-12)
