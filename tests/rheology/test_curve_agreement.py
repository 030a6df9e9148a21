"""A sweep's points against another sweep's fitted curves (granmix.rheology.curve_agreement):
its verdict on draws of the same curve and of a shifted one, and the CLI."""

import numpy as np
import pandas as pd
import pytest

from granmix.cli.app import main
from granmix.rheology.curve_agreement import curve_agreement
from granmix.rheology.model import mu_of_I, phi_of_I

I_POINTS = np.geomspace(3e-3, 0.5, 6)


def _draw(rng, mu_factor=1.0) -> pd.DataFrame:
    """Six points of granmix-like curves (eqs. 8-9) with 1.5 % errors in mu, 0.001 in phi and
    2 % in the measured I, drawn about the truth."""
    mu = mu_of_I(I_POINTS, 0.37, 0.88, 0.52) * mu_factor
    phi = phi_of_I(I_POINTS, 0.5916, 0.14, 0.82)
    se_mu, se_phi = 0.015 * mu, np.full(6, 0.001)
    return pd.DataFrame({
        "job": [f"I{i:.3g}" for i in I_POINTS],
        "I": I_POINTS * (1 + 0.02 * rng.standard_normal(6)), "I_stderr": 0.02 * I_POINTS,
        "mu": mu + se_mu * rng.standard_normal(6), "mu_stderr": se_mu,
        "phi": phi + se_phi * rng.standard_normal(6), "phi_stderr": se_phi})


def test_one_curve_agrees_with_itself_and_a_mu_10_percent_higher_does_not():
    """A sweep against its own curves agrees whatever its scatter: with the Birge-scaled
    errors sum_k z_k^2 <= n - 3 (the fit's chi2 / max(1, chi2/dof)), so no |z| exceeds
    sqrt(3) < 2. The same points with mu 10 % higher (6.7 point errors) do not agree; phi,
    unchanged, still does."""
    rng = np.random.default_rng(11)
    reference = _draw(rng)
    same = curve_agreement(reference, reference)
    assert same["mu"]["agree"] and same["phi"]["agree"]
    assert max(abs(p["mu_z"]) for p in same["points"]) <= np.sqrt(3.0)
    shifted = reference.assign(mu=reference["mu"] * 1.10)
    shifted = curve_agreement(shifted, reference)
    assert not shifted["mu"]["agree"] and shifted["phi"]["agree"]
    assert shifted["mu"]["mean_residual"] == pytest.approx(
        0.10 * np.mean(mu_of_I(I_POINTS, 0.37, 0.88, 0.52)), rel=0.3)


@pytest.mark.slow
def test_draws_of_one_curve_agree_and_a_shifted_mu_does_not():
    """Independent |z| <= 2 at six points happens with probability 0.954^6 = 0.75; the curve's
    own uncertainty correlates the points, so more draws pass (measured 0.88 mu, 0.84 phi in
    300; binomial scatter 0.02). mu 5 % higher (3.3 point errors) fails nearly always
    (measured 0.03 pass) while phi, unchanged, still agrees; the chi2 p < 0.05 in 3 % of
    same-curve draws (95 % expected at most: the test is not too strict)."""
    rng = np.random.default_rng(7)
    draws = 200
    same = [curve_agreement(_draw(rng), _draw(rng)) for _ in range(draws)]
    shifted = [curve_agreement(_draw(rng, 1.05), _draw(rng)) for _ in range(draws)]
    frac = lambda results, m: np.mean([r[m]["agree"] for r in results])  # noqa: E731
    assert frac(same, "mu") >= 0.75 and frac(same, "phi") >= 0.75
    assert np.mean([r["mu"]["p_value"] < 0.05 for r in same]) <= 0.08
    assert frac(shifted, "mu") <= 0.1 and frac(shifted, "phi") >= 0.75
    point = same[0]["points"][0]
    assert {"job", "I", "mu", "mu_reference", "mu_z", "phi_z"} <= point.keys()


def test_compare_writes_the_agreement_and_refuses_a_folder_without_results(tmp_path, capsys):
    rng = np.random.default_rng(3)
    for name in ("a", "b"):
        (tmp_path / name).mkdir()
        _draw(rng).to_csv(tmp_path / name / "results.csv", index=False)
    assert main(["compare", str(tmp_path / "a"), "-r", str(tmp_path / "b")]) == 0
    assert "- mu: " in capsys.readouterr().out and (tmp_path / "a" / "agreement.json").is_file()
    (tmp_path / "empty").mkdir()
    assert main(["compare", str(tmp_path / "a"), "-r", str(tmp_path / "empty")]) == 2
    err = capsys.readouterr().err
    assert "results.csv" in err and "Traceback" not in err


@pytest.mark.parametrize("column", ["phi_stderr", "I"])
def test_a_table_without_a_needed_column_is_refused_by_name(column):
    from granmix.core.errors import InputError

    table = _draw(np.random.default_rng(1)).drop(columns=column)
    with pytest.raises(InputError, match=column):
        curve_agreement(table, _draw(np.random.default_rng(2)))


def _with_theta(table: pd.DataFrame, theta_factor, rng) -> pd.DataFrame:
    """Theta of each point from one scaling law, eq. 35 with granmix's reduced-campaign cubic
    (ln(mu Theta^1/6 / phi^2) = cubic(ln I)), times ``theta_factor`` (array or scalar), then
    its mu set by the law from that Theta: hotter points are weaker at the same I, as the wall
    cell's bulk is; 4 % errors in Theta."""
    from granmix.rheology.scaling_fits import cubic

    coeffs = (0.0095, 0.138, 0.950, 1.033)
    I, phi = table["I"].to_numpy(), table["phi"].to_numpy()
    mu_box = table["mu"].to_numpy()
    theta = (np.exp(cubic(np.log(I), coeffs)) * phi**2 / mu_box) ** 6 * theta_factor
    mu = np.exp(cubic(np.log(I), coeffs)) * phi**2 / theta ** (1 / 6)
    se_theta = 0.04 * theta
    return table.assign(mu=mu * (1 + 0.015 * rng.standard_normal(len(I))),
                        mu_stderr=0.015 * mu,
                        Theta=theta + se_theta * rng.standard_normal(len(I)),
                        Theta_stderr=se_theta)


def test_points_hotter_than_the_reference_follow_its_scaling_not_its_mu_of_I():
    """The reference sweep obeys eq. 35; the compared points at low I are 3x hotter, so their
    mu is 3^(-1/6) = 0.83 of the reference's there (-12 % to -17 %): mu(I) disagrees, the scaled
    stress ratio agrees. The same points with mu 10 % lower at unchanged Theta do not follow
    the scaling either."""
    rng = np.random.default_rng(5)
    reference = _with_theta(_draw(rng), 1.0, rng)
    hot = _with_theta(_draw(rng), np.array([3.0, 3.0, 3.0, 1.0, 1.0, 1.0]), rng)
    result = curve_agreement(hot, reference)
    assert not result["mu"]["agree"] and result["scaled"]["agree"]
    assert result["scaled"]["max_abs_z"] <= 2.0
    weak = curve_agreement(hot.assign(mu=hot["mu"] * 0.90), reference)
    assert not weak["scaled"]["agree"]
    # without Theta in either table the measure is absent, not invented
    assert "scaled" not in curve_agreement(hot.drop(columns=["Theta", "Theta_stderr"]),
                                           reference)
