"""Scaling-law fits and the full table fit (granmix.rheology.scaling_fits).

Synthetic data are built from the paper's laws: mu and phi from eqs. (8)-(9) of several
"mixtures" (different parameters), Theta from the modified law (eq. 35) solved for Theta, so
that at one I the mixtures differ in Theta (which is what makes p identifiable, as in the paper).
"""

import json

import numpy as np
import pandas as pd
import pytest

from granmix.core.errors import InputError
from granmix.rheology.fits import fit_mu_of_I, fit_phi_of_I
from granmix.rheology.model import (
    KIM_KAMRIN_CUBIC,
    MODIFIED_CUBIC,
    MONODISPERSE,
    RheologyParams,
    kim_kamrin_scaling,
    modified_scaling,
    mu_from_kim_kamrin,
    mu_from_scaling,
)
from granmix.rheology.scaling_fits import (
    CUBIC_NAMES,
    fit_by_label,
    fit_rheology,
    fit_scaling,
    mu_prediction_stats,
    scaled_stress_ratio,
    table_labels,
)

I_ONE = np.logspace(-3.0, 0.0, 12)
MIXTURES = {  # monodisperse and two made-up mixtures with other phi(I) and mu(I)
    "mono": MONODISPERSE,
    "loose": RheologyParams(0.40, 1.00, 0.50, 0.62, 0.12, 0.70),
    "dense": RheologyParams(0.50, 1.20, 0.70, 0.60, 0.08, 0.90),
}


def synthetic(law="modified", p=1.0 / 6.0):
    """I, mu, Theta, phi of the three mixtures, exactly on the law's cubic."""
    I = np.tile(I_ONE, len(MIXTURES))
    mu = np.concatenate([m.mu(I_ONE) for m in MIXTURES.values()])
    phi = np.concatenate([m.phi(I_ONE) for m in MIXTURES.values()])
    f = modified_scaling(I) * phi**2 if law == "modified" else kim_kamrin_scaling(I)
    Theta = (f / mu) ** (1.0 / p)  # mu Theta^p = f  ->  Theta = (f / mu)^(1/p)
    return I, mu, Theta, phi


@pytest.mark.parametrize("law, paper", [("modified", MODIFIED_CUBIC),
                                        ("kim_kamrin", KIM_KAMRIN_CUBIC)])
def test_paper_cubic_recovered_from_the_model(law, paper):
    I, mu, Theta, phi = synthetic(law)
    np.testing.assert_allclose(mu_from_scaling(I, Theta, phi) if law == "modified"
                               else mu_from_kim_kamrin(I, Theta), mu, rtol=1e-12)
    fixed = fit_scaling(I, mu, Theta, phi, law=law)
    free = fit_scaling(I, mu, Theta, phi, law=law, p=None)
    for fit in (fixed, free):
        for name, c in zip(CUBIC_NAMES, paper, strict=True):
            assert fit[name] == pytest.approx(c, rel=1e-8, abs=1e-10)
        assert np.max(np.abs(fit.residuals)) < 1e-10
    assert free["p"] == pytest.approx(1.0 / 6.0, rel=1e-8)


def test_free_exponent_recovered_when_it_is_not_one_sixth():
    I, mu, Theta, phi = synthetic("modified", p=0.25)
    fit = fit_scaling(I, mu, Theta, phi, law="modified", p=None)
    assert fit["p"] == pytest.approx(0.25, rel=1e-8)
    # and fixing p at the wrong 1/6 leaves a misfit (the data are not on that law)
    wrong = fit_scaling(I, mu, Theta, phi, law="modified")
    assert np.max(np.abs(wrong.residuals)) > 1e-3


def test_scaling_intervals_cover_the_truth():
    # 2 % noise on mu, 5 % on Theta, 0.2 % on phi, errors given; p free. Threshold as in
    # test_fits: 180 of 200 (Binomial(200, 0.95) mean 190, sd 3.1).
    I, mu0, Theta0, phi0 = synthetic("modified")
    rng = np.random.default_rng(11)
    s_mu, s_T, s_phi = 0.02 * mu0, 0.05 * Theta0, 0.002 * phi0
    truth = dict(zip(CUBIC_NAMES, MODIFIED_CUBIC, strict=True)) | {"p": 1.0 / 6.0}
    covered = dict.fromkeys(truth, 0)
    for _ in range(200):
        fit = fit_scaling(I, mu0 + s_mu * rng.standard_normal(I.size),
                          Theta0 * np.exp(0.05 * rng.standard_normal(I.size)),
                          phi0 + s_phi * rng.standard_normal(I.size), law="modified", p=None,
                          mu_err=s_mu, Theta_err=s_T, phi_err=s_phi)
        for name, value in truth.items():
            covered[name] += fit.contains(name, value)
    for name, k in covered.items():
        assert k >= 180, (name, k)


def test_mu_prediction_stats_count_the_misses():
    I, mu, Theta, phi = synthetic("modified")
    exact = mu_prediction_stats(I, mu, Theta, phi)
    assert exact["within_5pct"] == 1.0 and exact["max_abs_rel_error"] < 1e-12
    # Measured mu raised by known factors: pred/mu - 1 = 1/factor - 1, i.e. -2.9 % (in 5 %),
    # -9.1 % (in 15 %, not 5 %) and -20 % (outside both), on 12 points each.
    factor = np.repeat([1.03, 1.10, 1.25], I_ONE.size)
    stats = mu_prediction_stats(I, mu * factor, Theta, phi)
    assert stats["n"] == I.size
    assert stats["within_5pct"] == pytest.approx(1 / 3)
    assert stats["within_15pct"] == pytest.approx(2 / 3)
    assert stats["max_abs_rel_error"] == pytest.approx(1 - 1 / 1.25)
    below = mu_prediction_stats(I, mu * factor, Theta, phi, mu_max=0.75)
    assert below["n"] == int(np.sum(mu * factor < 0.75)) < I.size


def _table(rng=None, labels=False):
    I, mu, Theta, phi = synthetic("modified")
    n = I.size
    tab = pd.DataFrame({"I": I, "mu": mu, "phi": phi, "Theta": Theta})
    if rng is not None:
        tab["mu"] = mu * (1 + 0.01 * rng.standard_normal(n))
        tab["phi"] = phi + 0.001 * rng.standard_normal(n)
        tab["mu_stderr"] = 0.01 * mu
        tab["phi_stderr"] = 0.001
        tab["Theta_stderr"] = 0.02 * Theta
    if labels:
        tab["label"] = np.repeat(list(MIXTURES), I_ONE.size)
    return tab


def test_fit_rheology_writes_the_fit_json_content():
    tab = _table(np.random.default_rng(12), labels=True)
    mono = tab[tab.label == "mono"]
    out = fit_rheology(mono)
    json.dumps(out, allow_nan=False)  # strict JSON
    direct_mu = fit_mu_of_I(mono.I, mono.mu, mono.mu_stderr)
    direct_phi = fit_phi_of_I(mono.I, mono.phi, mono.phi_stderr)
    for fit in (direct_mu, direct_phi):
        for name, entry in fit.to_dict().items():
            assert out[name] == entry
    for name in ("mu1", "mu2", "I0", "phic", "a", "gamma"):
        lo, hi = out[name]["ci95"]
        assert lo < out[name]["value"] < hi
    assert out["quality"]["mu"]["weighted"] and out["notes"] == []
    modified = out["scaling"]["modified"]
    assert modified["p_fixed"]["p"] == {"value": 1.0 / 6.0, "ci95": None, "fixed": True}
    assert set(modified["p_free"]) == set(CUBIC_NAMES) | {"p", "quality"}
    for name, c in zip(CUBIC_NAMES, MODIFIED_CUBIC, strict=True):  # 1 % noise: loose check
        assert modified["p_fixed"][name]["value"] == pytest.approx(c, abs=0.05)
    assert out["mu_prediction"]["paper"]["within_5pct"] > 0.9


def test_fit_rheology_without_errors_or_theta():
    tab = _table()[["I", "mu", "phi"]].iloc[:12]
    tab["mu_stderr"] = 0.0  # unusable weights: the fit says so and goes unweighted
    out = fit_rheology(tab)
    assert out["scaling"] is None and out["mu_prediction"] is None
    assert not out["quality"]["mu"]["weighted"]
    assert any("mu_stderr" in n for n in out["notes"])
    assert any("Theta" in n for n in out["notes"])
    assert out["phic"]["value"] == pytest.approx(MONODISPERSE.phic, rel=1e-7)


def test_fit_rheology_reads_another_temperature_column():
    tab = _table().rename(columns={"Theta": "Theta_x"})
    out = fit_rheology(tab, theta_column="Theta_x")
    assert out["theta_column"] == "Theta_x"
    for name, c in zip(CUBIC_NAMES, MODIFIED_CUBIC, strict=True):  # noise-free: exact
        assert out["scaling"]["modified"]["p_fixed"][name]["value"] == pytest.approx(c, rel=1e-8)
    assert fit_rheology(tab)["scaling"] is None


def test_paper_cubic_is_not_judged_with_another_exponent():
    out = fit_rheology(_table(), p=0.25)
    assert out["scaling"]["modified"]["p_fixed"]["p"]["value"] == 0.25
    assert set(out["mu_prediction"]) == {"fitted", "fitted_mu_below_0.75"}
    assert "paper" in fit_rheology(_table())["mu_prediction"]


def test_fit_by_label_separates_the_mixtures():
    out = fit_by_label(_table(labels=True))
    assert list(out) == list(MIXTURES)
    for label, params in MIXTURES.items():
        for name, value in params.as_dict().items():
            assert out[label][name]["value"] == pytest.approx(value, rel=1e-6)


def test_labels_from_columns():
    tab = pd.DataFrame({"I": [1.0, 2.0, 3.0], "label": [None, "", None],
                        "mixture": ["a", None, "b"]})
    assert table_labels(tab)[0] == "mixture"  # the all-empty label column says nothing
    assert list(table_labels(tab)[1]) == ["a", "data", "b"]
    assert list(table_labels(tab.drop(columns="mixture"))[1]) == ["data"] * 3


def test_scaled_stress_ratio_matches_its_definition():
    I, mu, Theta, phi = synthetic("modified")
    np.testing.assert_allclose(scaled_stress_ratio(mu, Theta, phi), modified_scaling(I),
                               rtol=1e-12)


@pytest.mark.parametrize("call, field", [
    (lambda: fit_scaling(I_ONE, I_ONE, I_ONE, law="cubic"), "law"),
    (lambda: fit_scaling(I_ONE, I_ONE, I_ONE, law="modified"), "phi"),
    (lambda: fit_scaling(I_ONE[:4], I_ONE[:4], I_ONE[:4], law="kim_kamrin"),
     "ln(mu Theta^p): number of points"),
    (lambda: fit_scaling(I_ONE, I_ONE, -I_ONE, law="kim_kamrin"), "Theta"),
    (lambda: fit_scaling(I_ONE, I_ONE, I_ONE, law="kim_kamrin", I_err=I_ONE), "I_err"),
    (lambda: fit_rheology(pd.DataFrame({"I": I_ONE, "mu": I_ONE})), "results table"),
    (lambda: fit_by_label(pd.DataFrame({"I": I_ONE}), label_column="run"), "label_column"),
])
def test_bad_input_raises_input_error(call, field):
    with pytest.raises(InputError) as info:
        call()
    assert info.value.field == field
