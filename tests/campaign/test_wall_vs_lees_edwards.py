"""Slow validation: the wall cell's bulk rheology against the Lees-Edwards box on the same
grains (docs/cells.md#wall-cell-against-lees-edwards).

The committed wall-cell sweep config (campaigns/paper/results/wall_vs_le/, six inertial numbers
from 3e-3 to 0.5, plate speed matched to the target bulk I) and the reduced campaign's sweep of
the same grains (rho_s = 1050 kg/m^3, 5 mm, mu_p = 0.53, P = 2 kPa) run from scratch; the
wall cell's bulk points must lie on the Lees-Edwards curves within combined errors
(``granmix.rheology.curve_agreement``: every |z| <= 2). About an hour on two cores:
``pytest -m slow tests/campaign/test_wall_vs_lees_edwards.py``.

Measured, they do not agree (campaigns/paper/results/wall_vs_le/README.md): at I <= 0.025 the
wall cell's bulk is denser and weaker (phi +0.002..+0.019, mu -8 to -27 %; z down to -10), at
I = 0.18 it agrees. So the test is a strict expected failure: it turns into a failure the day
the wall cell reproduces the box, and its reason is then to be removed.
"""

from pathlib import Path

import pytest

from granmix.campaign.profiles import apply_profile
from granmix.campaign.sweep import run_sweep
from granmix.config.sweep import load_sweep_config
from granmix.rheology.curve_agreement import curve_agreement
from granmix.rheology.quality import flagged

ROOT = Path(__file__).resolve().parents[2] / "campaigns" / "paper"


@pytest.mark.slow
@pytest.mark.xfail(strict=True, raises=AssertionError,
                   reason="measured: the 6 x 6 x 12 D43 wall cell's bulk is denser and weaker "
                          "than the Lees-Edwards box at I <= 0.025 (results/wall_vs_le)")
def test_the_wall_cells_bulk_lies_on_the_lees_edwards_curves(tmp_path):
    wall = load_sweep_config(ROOT / "results" / "wall_vs_le" / "wall_rho1050_small.toml")
    box, _ = apply_profile(load_sweep_config(ROOT / "1a_density_1050.toml"), "reduced")
    wall_table = run_sweep(wall, tmp_path / "wall", workers=2, quiet=True)
    box_table = run_sweep(box, tmp_path / "box", workers=2, quiet=True)
    if not (len(wall_table) == 6 and len(box_table) == 8):  # not the expected failure
        raise RuntimeError(f"sweeps incomplete: {len(wall_table)} and {len(box_table)} runs")
    result = curve_agreement(wall_table[~flagged(wall_table)], box_table[~flagged(box_table)])
    if result["n_points"] < 4:  # measured: two of six wall runs flagged (not the failure)
        raise RuntimeError(f"only {result['n_points']} wall runs without warnings")
    assert result["mu"]["agree"], result["points"]
    assert result["phi"]["agree"], result["points"]
