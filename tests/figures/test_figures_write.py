"""write_figures: every figure is written, non-empty, at the pixel size the style promises.

No pixel comparison: the checks are on files, sizes and what is drawn (legend entries, axis
scales), which is what a wrong figure would get wrong.
"""

import struct
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from granmix.core.errors import InputError
from granmix.figures import FIGURES, write_figures
from granmix.figures.curves import plot_mu_phi_of_I
from granmix.figures.parity import plot_parity
from granmix.figures.report import fits_by_label
from granmix.figures.scaling import plot_mu_prediction
from granmix.figures.style import (
    DPI,
    PANEL_SIZE,
    SQUARE_PANEL_SIZE,
    reference_params,
    series_of,
)
from granmix.rheology.model import MONODISPERSE, mixture_params
from granmix.rheology.scaling_fits import fit_by_label

sys.path.insert(0, str(Path(__file__).parent))
from synthetic_sweeps import BIDISPERSE, MONO, sweep, two_sweeps  # noqa: E402

# Expected pixel sizes (width, height) = panel size [inch] x panels x DPI.
EXPECTED_SIZE = {
    "mu_phi_of_I": (2 * PANEL_SIZE[0] * DPI, PANEL_SIZE[1] * DPI),
    "parity_paper_model": (2 * SQUARE_PANEL_SIZE[0] * DPI, SQUARE_PANEL_SIZE[1] * DPI),
    "parity_fit": (2 * SQUARE_PANEL_SIZE[0] * DPI, SQUARE_PANEL_SIZE[1] * DPI),
    "scaling_kim_kamrin": (PANEL_SIZE[0] * DPI, PANEL_SIZE[1] * DPI),
    "scaling_modified": (PANEL_SIZE[0] * DPI, PANEL_SIZE[1] * DPI),
    "mu_prediction": (SQUARE_PANEL_SIZE[0] * DPI, SQUARE_PANEL_SIZE[1] * DPI),
}


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the PNG signature and IHDR chunk."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR"
    return struct.unpack(">II", head[16:24])


@pytest.fixture(scope="module")
def two(tmp_path_factory):
    table, refs = two_sweeps()
    out = tmp_path_factory.mktemp("two")
    # PNG only here (rendering dominates the test time); PDF is checked on a smaller set below
    return table, refs, out, write_figures(table, None, out, formats=("png",), references=refs)


def check_files(paths, out):
    for path in paths:
        assert path.parent == out and path.stat().st_size > 10_000  # a drawn figure, not blank
        if path.suffix == ".pdf":
            assert path.read_bytes()[:5] == b"%PDF-"
        else:
            w, h = EXPECTED_SIZE[path.stem]
            assert png_size(path) == (round(w), round(h))


def test_every_figure_is_written(two):
    _, _, out, paths = two
    assert [p.name for p in paths] == [f"{n}.png" for n in FIGURES]
    check_files(paths, out)


def test_without_theta_the_scaling_figures_are_skipped(tmp_path):
    # no errors, no Theta, no label; a single sweep's fit dict is accepted as it is
    table = sweep(MONO, "mono", n=8)[["I", "mu", "phi"]]
    fit = fit_by_label(table)["data"]
    paths = write_figures(table, fit, tmp_path)
    names = ["mu_phi_of_I", "parity_paper_model", "parity_fit"]
    assert [p.name for p in paths] == [f"{n}.{f}" for n in names for f in ("png", "pdf")]
    check_files(paths, tmp_path)


def test_fits_are_matched_to_sweeps():
    fit = {"mu1": {"value": 0.46, "ci95": [0.45, 0.47]}}
    assert fits_by_label(fit, ["mono"]) == {"mono": fit}
    assert fits_by_label({"demo": fit}, ["mono"]) == {"mono": fit}  # one sweep, one fit
    assert fits_by_label({"a": fit, "b": fit}, ["a", "b"]) == {"a": fit, "b": fit}


def test_a_sweep_that_cannot_be_fitted_is_drawn_without_fit(tmp_path):
    table, refs = two_sweeps()
    short = table[table.label == "mono 5 mm"].iloc[:3]  # 3 points: no fit of 3 parameters
    table = pd.concat([table[table.label != "mono 5 mm"], short], ignore_index=True)
    with pytest.warns(UserWarning, match="mono 5 mm: not fitted"):
        paths = write_figures(table, None, tmp_path, formats=("png",), references=refs)
    assert len(paths) == len(FIGURES)


def test_a_sweep_with_missing_theta_leaves_the_scaling_figures():
    table, _ = two_sweeps()
    table.loc[3, "Theta"] = np.nan  # a row of the first sweep
    with pytest.warns(UserWarning, match="Theta has missing"):
        first, second = series_of(table)
    assert first.Theta is None and second.Theta is not None


def test_mu_phi_figure_draws_each_sweep_its_fit_and_the_paper_curve():
    table, refs = two_sweeps()
    series = series_of(table)
    fits = fit_by_label(table)
    fig = plot_mu_phi_of_I(series, fits, reference_params(refs, [s.label for s in series]))
    ax_mu, ax_phi = fig.axes
    assert ax_mu.get_xscale() == "log" and ax_phi.get_xscale() == "log"
    assert "I" in ax_mu.get_xlabel() and r"\mu" in ax_mu.get_ylabel()
    assert r"\phi" in ax_phi.get_ylabel()
    legend = [t.get_text() for t in ax_mu.get_legend().get_texts()]
    assert {"mono 5 mm", "bidisperse 2-5 mm"} <= set(legend)
    # Per sweep: one fit line and one paper line with the paper's law for that mixture.
    # (curves are the lines longer than the 14-point sweeps; error bars are lines too)
    drawn = [ln for ln in ax_mu.lines if len(ln.get_xdata()) > 50]
    I_line = drawn[0].get_xdata()
    assert len(drawn) == 4 and all(np.array_equal(ln.get_xdata(), I_line) for ln in drawn)
    curves = [ln.get_ydata() for ln in drawn]
    bidisperse_law = mixture_params(BIDISPERSE)
    assert any(np.allclose(c, MONODISPERSE.mu(I_line)) for c in curves)
    assert any(np.allclose(c, bidisperse_law.mu(I_line)) for c in curves)
    fitted = fits["bidisperse 2-5 mm"]
    assert any(np.allclose(c, fitted["mu1"]["value"] + (fitted["mu2"]["value"] -
                                                        fitted["mu1"]["value"])
                           / (1 + fitted["I0"]["value"] / I_line)) for c in curves)


def test_parity_band_lines_bracket_the_fit_line():
    table, refs = two_sweeps()
    series = series_of(table)
    fig = plot_parity(series, {s.label: MONODISPERSE for s in series}, "paper model")
    for ax in fig.axes:
        red = [ln for ln in ax.lines if ln.get_color() == "#d62728"]
        fit_line, lo, hi = red  # solid line, then the two dotted band edges
        assert np.all(lo.get_ydata() < fit_line.get_ydata())
        assert np.all(fit_line.get_ydata() < hi.get_ydata())
        assert ax.get_xlim() == ax.get_ylim()  # a parity plot has equal axes


def test_mu_prediction_reports_the_fractions_within_5_and_15_percent():
    table, _ = two_sweeps()
    fig = plot_mu_prediction(series_of(table))
    (ax,) = fig.axes
    title = ax.get_legend().get_title().get_text()  # the legend drawn last: sweeps
    assert "standard error" in title
    texts = " ".join(t.get_title().get_text() for t in ax.artists if hasattr(t, "get_title"))
    assert "in 5 %" in texts and "in 15 %" in texts


def test_bad_inputs(tmp_path):
    table, _ = two_sweeps()
    with pytest.raises(InputError):
        write_figures(table.drop(columns=["phi"]), None, tmp_path)
    with pytest.raises(InputError):
        write_figures(table, None, tmp_path, formats=("jpg",))
    with pytest.raises(InputError):
        write_figures(table.iloc[:0], None, tmp_path)
    with pytest.raises(InputError):
        reference_params({"mono 5 mm": "not a mixture"}, ["mono 5 mm"])
