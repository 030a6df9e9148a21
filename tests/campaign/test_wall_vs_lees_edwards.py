"""Slow validation: the wall cell's bulk rheology against the Lees-Edwards box on the same
grains (docs/cells.md#wall-cell-against-lees-edwards).

The committed wall-cell sweep config (campaigns/paper/results/wall_vs_le/, six inertial numbers
from 3e-3 to 0.5, plate speed matched to the target bulk I) and the reduced campaign's sweep of
the same grains (rho_s = 1050 kg/m^3, 5 mm, mu_p = 0.53, P = 2 kPa) run from scratch, once for
both tests. About an hour on two cores:
``pytest -m slow tests/campaign/test_wall_vs_lees_edwards.py``.

1. The wall cell's bulk points on the box's mu(I), phi(I) within combined errors at every
   point (``granmix.rheology.curve_agreement``: every |z| <= 2), each at its measured I.
   Measured, they do not agree (campaigns/paper/results/wall_vs_le/README.md): below I ~ 0.1
   the cell's shear localises (velocity-profile R^2 0.54-0.986) and its bulk is denser and
   weaker (mu -8 to -29 %); at I >= 0.18 it agrees. A strict expected failure: it turns into a
   failure the day the wall cell reproduces the box, and its reason is then to be removed.
2. What does hold: the wall points without a structure flag (amorphous bulk, q6_bar <= 0.23,
   and a straight profile, R^2 >= 0.98) lie on the box's own scaling, ln(mu Theta^1/6 / phi^2)
   against its fitted eq. 35 cubic (committed runs: |z| <= 1.1 at nine such points in four
   cells, three of them in this sweep). A localised run's bulk averages are not one state (the
   40 D43 bed's lie +2.0 to +5.0 off), so they are not asked to. Judged by the chi2 of those
   points, p >= 0.01, so that a realisation fails it by chance once in a hundred.
"""

from pathlib import Path

import numpy as np
import pytest

from granmix.campaign.profiles import apply_profile
from granmix.campaign.sweep import run_sweep
from granmix.config.sweep import load_sweep_config
from granmix.rheology.curve_agreement import curve_agreement
from granmix.rheology.quality import LINEAR_PROFILE_R2, ORDERED_Q6, flagged

ROOT = Path(__file__).resolve().parents[2] / "campaigns" / "paper"
WALL_RUNS, BOX_RUNS = 6, 12  # the box: six points, the two at I >= 0.1 in four realisations


@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    out = tmp_path_factory.mktemp("wall_vs_le")
    wall = load_sweep_config(ROOT / "results" / "wall_vs_le" / "wall_rho1050_small.toml")
    box, _ = apply_profile(load_sweep_config(ROOT / "1a_density_1050.toml"), "reduced")
    wall_table = run_sweep(wall, out / "wall", workers=2, quiet=True)
    box_table = run_sweep(box, out / "box", workers=2, quiet=True)
    if not (len(wall_table) == WALL_RUNS and len(box_table) == BOX_RUNS):
        raise RuntimeError(f"sweeps incomplete: {len(wall_table)} and {len(box_table)} runs")
    return wall_table, box_table[~flagged(box_table)]


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="measured: the 6 x 6 x 12 D43 wall cell's shear localises below "
                          "I ~ 0.1 and its bulk is denser and weaker than the Lees-Edwards "
                          "box there (results/wall_vs_le)")
def test_the_wall_cells_bulk_lies_on_the_lees_edwards_curves(sweeps):
    wall, box = sweeps
    result = curve_agreement(wall, box)
    assert result["mu"]["agree"], result["points"]
    assert result["phi"]["agree"], result["points"]


@pytest.mark.slow
def test_the_homogeneous_wall_points_follow_the_boxs_scaling(sweeps):
    wall, box = sweeps
    homogeneous = wall[(wall["q6_bar"].to_numpy(float) <= ORDERED_Q6)
                       & (wall["profile_r2"].to_numpy(float) >= LINEAR_PROFILE_R2)]
    if len(homogeneous) < 2:
        raise RuntimeError(f"only {len(homogeneous)} wall runs amorphous and straight")
    result = curve_agreement(homogeneous, box)
    assert result["scaled"]["p_value"] >= 0.01, result["points"]
    assert np.isfinite([p["scaled_z"] for p in result["points"]]).all()
