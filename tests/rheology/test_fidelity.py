"""The fidelity report's verdicts (docs/fidelity.md): the rule of each verdict, a campaign drawn
from the paper's own laws judged as reproducing them, a campaign with mu scaled judged by the
exact ratio, and `granmix fidelity` writing the page (with its Fig. 9 section)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from granmix.cli.app import main
from granmix.rheology.calibration import calibrate
from granmix.rheology.calibration_file import calibration_document, load_laws, read_document
from granmix.rheology.fidelity import (
    _coefficient,
    all_verdicts,
    paper_over_granmix,
    phic_verdicts,
)
from granmix.rheology.model import PAPER_FRICTION_LAW
from granmix.rheology.scaling_fits import PAPER_CUBICS, cubic
from granmix.rheology.synthetic_campaign import synthetic_campaign


def _document(folder):
    return read_document(folder / "coefficients.toml"), load_laws(folder / "coefficients.toml")


@pytest.fixture(scope="module")
def drawn():
    """A campaign of the paper's design drawn from the paper's laws, and its calibration."""
    table = synthetic_campaign(5)
    cal = calibrate(table)
    return table, calibration_document(cal), cal.laws()


def test_a_coefficient_agrees_exactly_when_the_paper_lies_in_the_interval():
    doc = {"monodisperse": {"status": "calibrated", "coefficients": {
        "mu1": {"value": 0.40, "ci95": [0.39, 0.41], "stderr": 0.005}}}}
    inside = _coefficient(doc, "monodisperse", "mu1", 0.409, "s", "r")
    outside = _coefficient(doc, "monodisperse", "mu1", 0.42, "s", "r")
    assert inside.verdict == "agrees"
    doc["monodisperse"]["coefficients"]["mu1"]["ci95"] = [-0.01, 0.81]
    assert _coefficient(doc, "monodisperse", "mu1", 0.409, "s", "r").verdict == (
        "agrees (the interval also holds 0)")
    doc["monodisperse"]["coefficients"]["mu1"]["ci95"] = [0.39, 0.41]
    assert outside.verdict == "differs (z = -4.0)"  # (0.40 - 0.42) / 0.005
    doc["monodisperse"]["coefficients"]["mu1"]["ci95"] = [math.nan, math.nan]
    assert _coefficient(doc, "monodisperse", "mu1", 0.40, "s", "r").verdict.startswith(
        "not determined")
    missing = {"friction_law": {"status": "missing", "missing": "3 frictions"}}
    assert _coefficient(missing, "friction_law", "mu2", 1.08, "s", "r").verdict == (
        "not determined (3 frictions)")


def test_a_campaign_drawn_from_the_paper_reproduces_it(drawn):
    table, doc, laws = drawn
    rows = all_verdicts(table, doc, laws)
    laws_rows = [r for r in rows if r.section.startswith(("Friction law", "Size corrections"))]
    assert len(laws_rows) == 12 + 18
    # 95 % intervals: about 1.5 of 30 expected outside (the calibration's coverage test).
    assert sum(r.verdict.startswith("agrees") for r in laws_rows) >= 26
    tests = [r for r in rows if r.section.startswith(("Density collapse", "Friction mixtures"))]
    # density collapse: paired (all, and each of the 3 sets) and against the curve, for mu and
    # phi; friction mixing for mu and phi. At the 5 % level about 0.6 of 12 reject.
    assert len(tests) == 12 and sum(r.verdict == "holds" for r in tests) >= 10
    targets = [r for r in rows if "(target)" in r.section]
    assert targets and all(r.verdict.startswith("met") for r in targets)
    fig8 = [r for r in rows if r.result.startswith("Fig. 8, paper's cubic")]
    assert len(fig8) == 1 and fig8[0].verdict == "holds"


def test_mu_scaled_by_a_factor_gives_exactly_that_ratio(drawn):
    table, _, _ = drawn
    base = {r["sweep"]: r for r in paper_over_granmix(table)}
    scaled = table.copy()
    scaled["mu"] = 0.8 * scaled["mu"]
    for r in paper_over_granmix(scaled):
        assert r["mu_ratio_mean"] == pytest.approx(base[r["sweep"]]["mu_ratio_mean"] / 0.8,
                                                   rel=1e-12)
        assert r["phi_diff_mean"] == base[r["sweep"]]["phi_diff_mean"]  # phi untouched


def test_phic_off_by_more_than_the_target_is_missed(drawn):
    table, _, _ = drawn
    shifted = table.copy()
    shifted["phi"] = shifted["phi"] + 0.02
    rows = phic_verdicts(shifted)
    assert rows and all(r.verdict.startswith("missed") for r in rows)


def test_granmix_fidelity_writes_the_page(drawn, tmp_path, capsys):
    # The figures are campaign_figures' (tests/figures/test_campaign_figures.py): not drawn here.
    table, _, _ = drawn
    table.to_parquet(tmp_path / "campaign.parquet")
    assert main(["calibrate", str(tmp_path), "--quiet"]) == 0
    out = tmp_path / "docs" / "fidelity.md"
    out.parent.mkdir()
    assert main(["fidelity", str(tmp_path), "--out", str(out), "--no-figures"]) == 0
    text = out.read_text()
    assert f"granmix fidelity {tmp_path} --out {out} --no-figures" in text
    rows = all_verdicts(table, *_document(tmp_path))
    assert sum(line.startswith("| ") for line in text.splitlines()) >= len(rows)
    assert "| eq. 10: mu1 |" in text and "| Table 1: gamma_D3 |" in text
    assert "![" not in text
    capsys.readouterr()
    assert main(["fidelity", str(tmp_path / "docs"), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--coefficients" in err[0]


def _bed_run(folder, mode: str, I) -> None:
    """A finished gravity or slope run whose analysed bins follow the paper's laws at the
    reference grains, Theta from eq. 35: points on the modified scaling's curve."""
    params = PAPER_FRICTION_LAW(0.53)
    mu, phi = params.mu(I), params.phi(I)
    Theta = (np.exp(cubic(np.log(I), PAPER_CUBICS["modified"])) * phi**2 / mu) ** 6
    local = {"y": list(np.linspace(0.02, 0.08, I.size))}
    for name, v in {"I": I, "mu": mu, "phi": phi, "Theta": Theta}.items():
        local[name] = {"value": list(v), "stderr": list(0.01 * v)}
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({
        "complete": True, "steady": True, "pressure_error": 0.001,
        "config": {"mixture": {"phase": [{"diameter_mm": 5.0, "fraction": 1.0}]}}}))
    (folder / "summary.json").write_text(json.dumps({"mode": mode, "local": local}))


def test_granmix_fidelity_collapse_with_writes_fig9_and_refuses_an_empty_folder(
        drawn, tmp_path, capsys):
    """The campaign's reference-grain sweeps (2 one-size, 6 size mixtures, 10 runs each) are
    simple shear; the gravity and slope bins on eq. 35: Fig. 9b holds. A folder without runs
    is refused in one line naming the option."""
    table, _, _ = drawn
    table.to_parquet(tmp_path / "campaign.parquet")
    assert main(["calibrate", str(tmp_path), "--quiet"]) == 0
    gravity, slope = tmp_path / "gravity", tmp_path / "slope"
    _bed_run(gravity / "runs" / "g1", "gravity", np.geomspace(2e-3, 0.3, 12))
    _bed_run(slope / "runs" / "s1", "slope", np.geomspace(0.01, 0.5, 5))
    out = tmp_path / "page.md"
    args = ["fidelity", str(tmp_path), "--out", str(out), "--no-figures",
            "--collapse-with", str(gravity), "--collapse-with", str(slope)]
    assert main(args) == 0
    text = out.read_text()
    assert f"`granmix {' '.join(args)}`" in text  # the command that rewrites the page
    assert "## Fig. 9: the modified scaling collapses three geometries" in text
    assert "| simple shear | mono | eq. 35 | 20 |" in text
    assert "| simple shear | poly | eq. 35 | 60 |" in text
    assert "| shear with gravity | all | eq. 35 | 12 | 0.000 | 100% | 100% | yes |" in text
    assert "| slope | all | eq. 35 | 5 | 0.000 |" in text
    fig9b = next(line for line in text.splitlines() if line.startswith("| Fig. 9b"))
    assert fig9b.endswith("| holds |")
    capsys.readouterr()
    empty = tmp_path / "empty"
    empty.mkdir()
    assert main([*args[:5], "--collapse-with", str(empty)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--collapse-with" in err[0] and str(empty) in err[0]
