"""Mixture statistics against hand computations (docs/model.md)."""

import math

import numpy as np
import pytest

from granmix.core.errors import InputError
from granmix.materials import Mixture, Phase


def _number_moments(radii_mm, counts):
    """Independent computation over an explicit particle list (not the Mixture code path)."""
    r = np.repeat(np.asarray(radii_mm, float), counts)
    dr = r - r.mean()
    m2, m3 = np.mean(dr**2), np.mean(dr**3)
    return math.sqrt(m2) / r.mean(), (m3 / m2**1.5 if m2 > 0 else 0.0)


def test_monodisperse_statistics_are_zero():
    mix = Mixture.monodisperse()
    assert mix.polydispersity() == 0.0
    assert mix.skewness() == 0.0
    assert mix.D43 == pytest.approx(5e-3)


def test_bidisperse_2_5mm_5050_by_volume_matches_hand_computation():
    # 50/50 by volume: number ratio n_small / n_large = 5^3 / 2^3 = 125 / 8.
    mix = Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5))
    delta, S = _number_moments([1.0, 2.5], [125, 8])
    assert mix.polydispersity() == pytest.approx(delta, rel=1e-12)
    assert mix.skewness() == pytest.approx(S, rel=1e-12)
    # Values quoted in docs/model.md#mixture-statistics (3 significant figures there).
    assert mix.polydispersity() == pytest.approx(0.327, abs=5e-4)
    assert mix.skewness() == pytest.approx(3.70, abs=5e-3)
    # D43 over particles: sum d^4 / sum d^3 with the same counts.
    d = np.repeat([2.0, 5.0], [125, 8])
    assert mix.D43 * 1e3 == pytest.approx(np.sum(d**4) / np.sum(d**3), rel=1e-12)
    assert mix.number_fractions == pytest.approx([125 / 133, 8 / 133])


def test_volume_weighting_option_gives_symmetric_psd():
    mix = Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5))
    # Two equal weights: zero third central moment.
    assert mix.skewness("volume") == pytest.approx(0.0, abs=1e-12)
    assert mix.polydispersity("volume") == pytest.approx(0.75 / 1.75)


def test_density_and_friction_are_volume_weighted():
    mix = Mixture((Phase(density=500, friction=0.09), Phase(density=2500, friction=0.8)),
                  (0.25, 0.75))
    assert mix.rho_s == pytest.approx(0.25 * 500 + 0.75 * 2500)
    assert mix.mu_p == pytest.approx(0.25 * 0.09 + 0.75 * 0.8)


def test_from_diameters_gives_the_same_statistics_as_phases():
    rng = np.random.default_rng(7)
    d = rng.choice([2e-3, 3e-3, 5e-3], size=500, p=[0.6, 0.3, 0.1])
    mix = Mixture.from_diameters(d)
    r = d / 2
    dr = r - r.mean()
    assert mix.polydispersity() == pytest.approx(np.sqrt(np.mean(dr**2)) / r.mean(), rel=1e-10)
    assert mix.skewness() == pytest.approx(np.mean(dr**3) / np.mean(dr**2) ** 1.5, rel=1e-10)
    assert mix.D43 == pytest.approx(np.sum(d**4) / np.sum(d**3), rel=1e-10)


def test_from_diameter_file(tmp_path):
    f = tmp_path / "psd.txt"
    f.write_text("# diameters [m]\n0.002\n0.002\n0.005\n")
    mix = Mixture.from_diameter_file(f)
    assert mix.n_phases == 2
    assert mix.D43 == pytest.approx((2 * 2**4 + 5**4) / (2 * 2**3 + 5**3) * 1e-3)
    with pytest.raises(InputError, match="diameter_file"):
        Mixture.from_diameter_file(tmp_path / "missing.txt")


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(diameter=0.0), "diameter"),
        (dict(diameter=-1e-3), "diameter"),
        (dict(density=0.0), "density"),
        (dict(friction=-0.1), "friction"),
        (dict(restitution=0.0), "restitution"),
        (dict(restitution=1.2), "restitution"),
        (dict(diameter=float("nan")), "diameter"),
    ],
)
def test_phase_validation_names_the_field(kwargs, field):
    with pytest.raises(InputError) as info:
        Phase(**kwargs)
    assert field in str(info.value) and "allowed" in str(info.value)


def test_fractions_must_sum_to_one_unless_normalised():
    with pytest.raises(InputError, match="summing to 1"):
        Mixture((Phase(), Phase(2e-3)), (0.5, 0.4))
    mix = Mixture.normalised((Phase(), Phase(2e-3)), (1.0, 1.0))
    assert mix.fractions == (0.5, 0.5)
    # Within the 1e-9 tolerance passes.
    Mixture((Phase(), Phase(2e-3)), (0.5, 0.5 + 5e-10))
    with pytest.raises(InputError, match="fraction"):
        Mixture((Phase(), Phase(2e-3)), (1.5, -0.5))
