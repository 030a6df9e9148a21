"""Slow validation: the wall cell's bulk rheology against the Lees-Edwards box on the same
grains (docs/cells.md#wall-cell-against-lees-edwards).

The committed wall-cell sweep config (campaigns/paper/results/wall_vs_le/, six inertial numbers
from 3e-3 to 0.5, plate speed matched to the target bulk I) and the reduced campaign's sweep of
the same grains (rho_s = 1050 kg/m^3, 5 mm, mu_p = 0.53, P = 2 kPa) run from scratch; the
wall cell's bulk points must lie on the Lees-Edwards curves within combined errors
(``granmix.rheology.curve_agreement``: every |z| <= 2). About an hour on two cores:
``pytest -m slow tests/campaign/test_wall_vs_lees_edwards.py``.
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
def test_the_wall_cells_bulk_lies_on_the_lees_edwards_curves(tmp_path):
    wall = load_sweep_config(ROOT / "results" / "wall_vs_le" / "wall_rho1050_small.toml")
    box, _ = apply_profile(load_sweep_config(ROOT / "1a_density_1050.toml"), "reduced")
    wall_table = run_sweep(wall, tmp_path / "wall", workers=2, quiet=True)
    box_table = run_sweep(box, tmp_path / "box", workers=2, quiet=True)
    assert len(wall_table) == 6 and len(box_table) == 8
    result = curve_agreement(wall_table[~flagged(wall_table)], box_table[~flagged(box_table)])
    assert result["n_points"] >= 5  # at most one wall run flagged
    assert result["mu"]["agree"], result["points"]
    assert result["phi"]["agree"], result["points"]
