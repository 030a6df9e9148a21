"""The shipped campaign configs are valid sweeps and cover docs/model.md#the-papers-campaign."""

from pathlib import Path

import numpy as np
import pytest

from granmix.config.sweep import load_sweep_config
from granmix.rheology.model import predict

ROOT = Path(__file__).resolve().parents[2] / "campaigns"
PAPER = sorted((ROOT / "paper").glob("*.toml"))


def test_every_set_of_the_paper_is_shipped():
    names = {p.stem for p in PAPER}
    # 3 densities, 5 diameters, 3 frictions, 3 density pairs, 4 friction pairs,
    # 4 bidisperse, 2 tridisperse, and 3 mixtures in each of the 2 gravity settings.
    counts = {"1a": 3, "1b": 5, "1c": 3, "1d": 3, "1e": 4, "2a": 4, "2b": 2, "3_": 6}
    for prefix, n in counts.items():
        assert sum(name.startswith(prefix) for name in names) == n, prefix


def _shipped_sweeps() -> list[Path]:
    """Every sweep config under campaigns/ (the paper's, the validation's, the investigation's,
    ...), results folders aside."""
    paths = [p for p in ROOT.rglob("*.toml") if "results" not in p.relative_to(ROOT).parts]
    return sorted(p for p in paths if "[sweep]" in p.read_text())


@pytest.mark.parametrize("path", _shipped_sweeps(), ids=lambda p: str(p.relative_to(ROOT)))
def test_campaign_config_is_a_valid_sweep(path):
    sweep = load_sweep_config(path)
    jobs = sweep.run_configs()
    if path.parent.name == "paper":
        speeds = [c.state.top_speed for _, c in jobs]
        assert len(speeds) == 22
        assert speeds[0] == pytest.approx(1e-4) and speeds[-1] == pytest.approx(32.0)
        mix = jobs[0][1].mixture.to_mixture()
        assert np.isclose(sum(mix.fractions), 1.0)
        # The model predicts every mixture of the campaign (no extrapolation refusal).
        predict(mix, [1e-3, 0.1])
