"""granmix figures RUN: one profile figure of a run, per-phase concentration for a mixture,
the excluded wall bins shaded, height measured from the bottom plate in D43."""

import sys
from pathlib import Path

import numpy as np
import pytest
from matplotlib.patches import Polygon, Rectangle

from granmix.cg.pipeline import write_netcdf
from granmix.cli.app import main
from granmix.figures.profiles import plot_run_profiles
from granmix.rheology.measures import coarse_grain_frames

sys.path.insert(0, str(Path(__file__).parent))
from report_sweeps import sheared_frame  # noqa: E402

ATTRS = {"D43": 0.005, "rho_s": 1050.0, "geometry": "plane_shear", "gravity": (0, 0, 0)}


@pytest.fixture(scope="module")
def profiles():
    ds, _ = coarse_grain_frames([sheared_frame(s) for s in range(2)], ATTRS, n_bins=20,
                                wall_exclusion=2.0)
    return ds


def test_profile_figure_panels_phases_and_excluded_bins(profiles):
    fig = plot_run_profiles(profiles, phase_labels=["small", "large"])
    axes = fig.axes
    assert len(axes) == 6
    conc = axes[2]
    assert [line.get_label() for line in conc.get_lines()] == ["small", "large"]
    x0, x1 = (line.get_xdata() for line in conc.get_lines())
    ok = np.isfinite(x0) & np.isfinite(x1)
    np.testing.assert_allclose(x0[ok] + x1[ok], 1.0, rtol=1e-12)  # the phases fill the solids
    # one grey band per wall: the excluded bins next to the bottom and the top plate
    bands = [p for p in axes[0].patches if isinstance(p, (Rectangle, Polygon))]
    assert len(bands) == 2
    h = axes[0].get_lines()[0].get_ydata()
    assert h.min() >= -1.0 - 1e-9  # drawn from one D43 below the bottom plate's layer
    assert axes[4].get_xscale() == "log" and axes[5].get_xscale() == "log"


def test_granmix_figures_on_a_run_folder(profiles, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    write_netcdf(profiles, run / "profiles.nc")
    assert main(["figures", str(run)]) == 0
    out = capsys.readouterr().out.split()
    assert [Path(p).name for p in out] == ["profiles.png", "profiles.pdf"]
    assert all(Path(p).stat().st_size > 10_000 for p in out)
