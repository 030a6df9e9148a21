"""The closed-form model against the paper's numbers, recomputed here from the paper's text
(not through granmix.rheology.model's own helpers)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granmix.core.errors import InputError
from granmix.materials import Mixture, Phase
from granmix.rheology import model

PAPER_MONO = dict(mu1=0.4607, mu2=1.1223, I0=0.6253, phic=0.5858, a=0.0939, gamma=0.8180)


def paper_friction_law(mu_p):
    """Eqs. (16)-(21) typed again from the paper."""
    return dict(
        mu1=0.4674 - 0.2199 * math.exp(-6.1427 * mu_p),
        mu2=1.0806,
        I0=0.7306 - 0.2701 * mu_p,
        phic=0.5826 + 0.0457 * math.exp(-4.4828 * mu_p),
        a=0.0952,
        gamma=0.9249 - 0.2098 * mu_p,
    )


def test_monodisperse_parameters_and_curves():
    pred = model.predict(Mixture.monodisperse(), [1e-3, 0.1, 1.0])
    assert pred.params.as_dict() == pytest.approx(PAPER_MONO, abs=1e-12)
    p = PAPER_MONO
    for I, mu, phi in zip(pred.I, pred.mu, pred.phi, strict=True):
        assert mu == pytest.approx(p["mu1"] + (p["mu2"] - p["mu1"]) / (1 + p["I0"] / I))
        assert phi == pytest.approx(p["phic"] - p["a"] * I ** p["gamma"])
    # mu -> mu1 at small I and -> (mu1 + mu2) / 2 at I = I0.
    assert model.mu_of_I(p["I0"], p["mu1"], p["mu2"], p["I0"]) == pytest.approx(
        (p["mu1"] + p["mu2"]) / 2)


@pytest.mark.parametrize("mu_p", [0.09, 0.25, 0.53, 0.8])
def test_friction_law(mu_p):
    expected = paper_friction_law(mu_p)
    assert model.friction_law(mu_p).as_dict() == pytest.approx(expected, rel=1e-12)
    # A one-phase mixture of that friction uses the friction law (reference 0.53 excepted).
    pred = model.predict(Mixture.monodisperse(Phase(friction=mu_p)), 0.01,
                         phase_law="friction")
    assert pred.params.as_dict() == pytest.approx(expected, rel=1e-12)


def test_friction_law_spot_values():
    # Hand-evaluated: mu_p = 0.25 -> mu1 = 0.4674 - 0.2199 e^-1.535675 = 0.420053
    assert model.friction_law(0.25).mu1 == pytest.approx(0.420053, abs=2e-6)
    assert model.friction_law(0.8).I0 == pytest.approx(0.51452, abs=1e-9)


def test_density_pair_equals_monodisperse_curve_with_rho_s():
    mix = Mixture((Phase(density=1050), Phase(density=2500)), (0.5, 0.5))
    pred = model.predict(mix, [1e-2, 0.3])
    mono = model.predict(Mixture.monodisperse(), [1e-2, 0.3])
    assert pred.params == mono.params
    np.testing.assert_allclose(pred.mu, mono.mu)
    assert pred.mixture["rho_s"] == pytest.approx(1775.0)


@pytest.mark.parametrize("lo, hi, eps", [(0.09, 0.53, 0.5), (0.25, 0.8, 0.3)])
def test_friction_pair_is_volume_weighted(lo, hi, eps):
    mix = Mixture((Phase(friction=lo), Phase(friction=hi)), (eps, 1 - eps))
    got = model.predict(mix, 0.05).params.as_dict()
    L = PAPER_MONO if lo == 0.53 else paper_friction_law(lo)
    H = PAPER_MONO if hi == 0.53 else paper_friction_law(hi)
    for k in ("mu1", "mu2", "I0", "phic", "a", "gamma"):
        assert got[k] == pytest.approx((1 - eps) * H[k] + eps * L[k], rel=1e-12)


@pytest.mark.parametrize("fractions", [(0.3, 0.7), (0.1, 0.9), (1 / 3, 2 / 3),
                                       (1 / 3, 1 / 3, 1 / 3)])
def test_equal_diameters_are_one_size_whatever_the_fractions(fractions):
    """Phases of one diameter (differing in friction and density) give delta = S = 0 exactly,
    so no size correction is added: the prediction is the plain volume-weighted law."""
    frictions = (0.25, 0.8, 0.53)[: len(fractions)]
    densities = (500.0, 2500.0, 1050.0)[: len(fractions)]
    mix = Mixture(tuple(Phase(5e-3, density=r, friction=f)
                        for r, f in zip(densities, frictions, strict=True)), fractions)
    assert mix.polydispersity() == 0.0 and mix.skewness() == 0.0
    assert mix.polydispersity("volume") == 0.0
    got = model.predict(mix, 0.05).params.as_dict()
    laws = [PAPER_MONO if f == 0.53 else paper_friction_law(f) for f in frictions]
    for k in ("mu1", "phic", "gamma"):
        want = sum(e * law[k] for e, law in zip(fractions, laws, strict=True))
        assert got[k] == pytest.approx(want, rel=1e-12)


@pytest.mark.parametrize("ratio, sized", [(1 + 1e-12, False), (1 + 1e-10, False),
                                          (1.01, True), (1.2, True)])
def test_size_corrections_switch_on_for_two_distinct_sizes_only(ratio, sized):
    """Both sides of delta -> 0: diameters equal to round-off are one size (no correction);
    two distinct sizes, however close, get Table I's corrections with their offset C1."""
    mix = Mixture((Phase(5e-3), Phase(5e-3 * ratio)), (0.3, 0.7))
    mu1 = model.predict(mix, 0.05).params.mu1
    c1, c2, c3 = -0.002243, 0.03100, 0.003543  # Table I, mu1
    if not sized:
        assert mix.polydispersity() == 0.0
        assert mu1 == pytest.approx(PAPER_MONO["mu1"], rel=1e-12)
    else:
        n = np.array([0.3, 0.7 / ratio**3])
        n /= n.sum()
        r = np.array([1.0, ratio])
        dr = r - n @ r
        delta = math.sqrt(n @ dr**2) / (n @ r)
        S = (n @ dr**3) / (n @ dr**2) ** 1.5
        assert mix.polydispersity() == pytest.approx(delta, rel=1e-9)
        assert mu1 == pytest.approx(PAPER_MONO["mu1"] + c1 + c2 * delta + c3 * S * delta**2,
                                    rel=1e-12)


def test_size_mixture_2_5mm_against_table_1():
    mix = Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5))
    # delta, S of the number PSD (hand computation in tests/materials).
    n = np.array([125.0, 8.0]) / 133.0
    r = np.array([1.0, 2.5])
    dr = r - n @ r
    delta = math.sqrt(n @ dr**2) / (n @ r)
    S = (n @ dr**3) / (n @ dr**2) ** 1.5
    table = {"mu1": (-0.002243, 0.03100, 0.003543), "phic": (0.0002977, 0.05430, 0.1195),
             "gamma": (0.006517, -0.5353, -0.1435)}
    got = model.predict(mix, 0.05).params.as_dict()
    for k, (c1, c2, c3) in table.items():
        assert got[k] == pytest.approx(PAPER_MONO[k] + c1 + c2 * delta + c3 * S * delta**2)
    # docs/model.md#mixture-statistics: the laws give phi = 0.6286 at I = 0.05 for this mixture.
    assert model.predict(mix, 0.05).phi[0] == pytest.approx(0.6286, abs=1e-4)


def test_scaling_laws_agree_at_phi_of_I():
    """Both scalings were fitted to the same monodisperse data: with phi = phi(I) they agree.

    Measured: max |ratio - 1| = 2.0 % over 1e-3 <= I <= 0.5 (8 % at I = 1, past the data's
    densest coverage); we assert 3 %.
    """
    I = np.logspace(-3, math.log10(0.5), 200)
    phi = model.MONODISPERSE.phi(I)
    kk = np.exp(0.0013 * np.log(I) ** 3 + 0.0315 * np.log(I) ** 2 + 0.5276 * np.log(I) - 0.6357)
    mod = np.exp(0.0024 * np.log(I) ** 3 + 0.0543 * np.log(I) ** 2 + 0.6704 * np.log(I)
                 + 0.7036)
    np.testing.assert_allclose(model.kim_kamrin_scaling(I), kk, rtol=1e-12)
    np.testing.assert_allclose(model.modified_scaling(I), mod, rtol=1e-12)
    assert np.max(np.abs(kk / (mod * phi**2) - 1)) < 0.03


def test_mu_from_scaling_inverts_the_law():
    I, Theta, phi = 0.02, 1e-3, 0.58
    mu = model.mu_from_scaling(I, Theta, phi)
    assert math.log(mu * Theta ** (1 / 6) / phi**2) == pytest.approx(
        math.log(model.modified_scaling(I)))
    assert model.mu_from_kim_kamrin(I, Theta) * Theta ** (1 / 6) == pytest.approx(
        model.kim_kamrin_scaling(I))


def test_bad_inertial_numbers_are_refused():
    with pytest.raises(InputError, match="I"):
        model.predict(Mixture.monodisperse(), [0.1, -1.0])
    with pytest.raises(InputError, match="phase_law"):
        model.predict(Mixture.monodisperse(), 0.1, phase_law="magic")


phase_st = st.builds(
    Phase,
    diameter=st.floats(1e-5, 0.1),
    density=st.floats(1.0, 2e4),
    friction=st.floats(0.0, 3.0),
    restitution=st.floats(0.01, 1.0),
)


@settings(max_examples=200, deadline=None)
@given(phases=st.lists(phase_st, min_size=1, max_size=4),
       weights=st.lists(st.floats(0.0, 1.0), min_size=4, max_size=4),
       law=st.sampled_from(["auto", "friction", "monodisperse"]),
       weighting=st.sampled_from(["number", "volume"]))
def test_predict_never_crashes(phases, weights, law, weighting):
    w = weights[: len(phases)]
    try:
        mix = Mixture.normalised(phases, w)
        pred = model.predict(mix, np.logspace(-4, 1, 6), phase_law=law, psd_weighting=weighting)
    except InputError:
        return
    assert np.all(np.isfinite(pred.mu)) and np.all(np.isfinite(pred.phi))
    assert all(math.isfinite(v) for v in pred.params.as_dict().values())
    assert all(math.isfinite(v) for v in pred.mixture.values())


def test_inverse_law_round_trips_eq8_and_marks_no_flow_and_no_steady_flow():
    from granmix.rheology.model import MONODISPERSE, I_of_mu, mu_of_I

    p = MONODISPERSE
    I = np.geomspace(1e-5, 10.0, 25)
    assert np.allclose(I_of_mu(mu_of_I(I, p.mu1, p.mu2, p.I0), p.mu1, p.mu2, p.I0), I,
                       rtol=1e-9)
    edge = I_of_mu(np.array([p.mu1 - 0.1, p.mu1, p.mu2, p.mu2 + 0.1, np.nan]),
                   p.mu1, p.mu2, p.I0)
    assert list(edge[:2]) == [0.0, 0.0] and np.isinf(edge[2:4]).all() and np.isnan(edge[4])
