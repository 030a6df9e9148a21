"""Campaign figures draw each sweep's paper curve and, beside it, the calibrated one."""

from __future__ import annotations

import numpy as np

from granmix.figures.campaign_figures import (
    _family_figure,
    sweep_mixture,
)
from granmix.figures.style import series_of
from granmix.rheology.calibration import calibrate
from granmix.rheology.calibration_table import classify
from granmix.rheology.model import PAPER_LAWS, mixture_params
from granmix.rheology.synthetic_campaign import PAPER_DESIGN, synthetic_campaign

DESIGN = tuple(d for d in PAPER_DESIGN
               if d[0] in ("d 2 mm", "d 5 mm", "rho 500", "2-5 mm", "mu_p 0.25"))


def _lines(fig):
    return [(line.get_xdata(), line.get_ydata(), line.get_linestyle())
            for ax in fig.axes for line in ax.get_lines()]


def test_family_figure_has_the_paper_and_the_calibrated_curve_of_each_sweep():
    table = synthetic_campaign(5, design=DESIGN, n_points=6)
    laws = calibrate(table).laws()  # no friction law, no size corrections
    assert laws.size_corrections is None
    sweeps = classify(table)
    series = {s.label: s for s in series_of(table, label_column="sweep")}
    mix = {s.label: sweep_mixture(table["phases"].iloc[s.rows[0]]) for s in sweeps}
    paper = {k: mixture_params(m, laws=PAPER_LAWS) for k, m in mix.items()}
    own = {"d 5 mm": mixture_params(mix["d 5 mm"], laws=laws), "2-5 mm": None}
    fig = _family_figure([series["d 5 mm"], series["2-5 mm"]], paper, own, "test")
    lines = _lines(fig)
    mu_axis = fig.axes[0]
    I_line = next(x for x, _, ls in lines if ls == "--")

    def drawn(y, ls):
        return any(np.allclose(yy, y) and s == ls for _, yy, s in lines if len(yy) == len(y))

    assert drawn(paper["d 5 mm"].mu(I_line), "--") and drawn(paper["2-5 mm"].mu(I_line), "--")
    assert drawn(own["d 5 mm"].mu(I_line), "-")  # calibrated: solid
    assert drawn(own["d 5 mm"].phi(I_line), "-")
    # the size mixture has no calibrated curve (the calibration lacks the corrections)
    solid = [y for _, y, s in lines if s == "-" and len(y) == len(I_line)]
    assert len(solid) == 2  # d 5 mm in mu and in phi
    assert mu_axis.get_xscale() == "log"

