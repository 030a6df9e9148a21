"""Validation (slow): the monodisperse 5 mm sweep against the paper's fit
(docs/validation.md#monodisperse-sweep).

Runs ``campaigns/validation/mono_5mm_lees_edwards.toml`` (8 inertial numbers from 3e-3 to 0.5,
~570 grains in a constant-pressure Lees-Edwards box): about 10 minutes of CPU per worker on
2 cores. Run with ``pytest -m slow tests/validation``.
"""

from pathlib import Path

import pytest

from granmix.campaign.sweep import run_sweep
from granmix.config.sweep import load_sweep_config
from granmix.rheology.fits import fit_rheology
from granmix.rheology.model import MONODISPERSE

CONFIG = Path(__file__).resolve().parents[2] / "campaigns/validation/mono_5mm_lees_edwards.toml"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def fit(tmp_path_factory):
    out = tmp_path_factory.mktemp("validation")
    table = run_sweep(load_sweep_config(CONFIG), out, workers=2, quiet=True)
    assert len(table) == 8
    return fit_rheology(table)


def test_critical_solid_fraction_matches_the_paper(fit):
    # phic within 0.01 of the paper's 0.5858 (docs/validation.md).
    assert fit["phic"]["value"] == pytest.approx(MONODISPERSE.phic, abs=0.01)


# granmix's own measurement of this sweep (campaigns/validation/results/mono_5mm_lees_edwards/
# fit.json): mu1 = 0.374, 95 % interval [0.357, 0.391]. It agrees with the DEM literature for
# mu_p = 0.5 spheres (mu_s ~ 0.38); the paper's MFIX runs give 0.4607 (docs/validation.md).
MEASURED_MU1 = 0.3742


def test_quasistatic_friction_is_granmix_measured_value(fit):
    lo, hi = fit["mu1"]["ci95"]
    assert lo < MEASURED_MU1 < hi  # the re-run's interval holds the recorded measurement
    assert hi - lo < 0.05  # an interval tight enough to mean something
    assert not lo < MONODISPERSE.mu1 < hi  # the documented departure from the paper
