"""Pair tables: effective mass, friction rules, restitution -> damping (docs/contact-law.md)."""

import math

import numpy as np
import pytest

from granmix.core.errors import InputError
from granmix.materials import Mixture, Phase, damping_ratio, effective_mass, pair_tables


def test_effective_mass_and_wall_limit():
    assert effective_mass(2.0, 2.0) == pytest.approx(1.0)
    assert effective_mass(3.0, math.inf) == 3.0
    assert effective_mass(math.inf, 3.0) == 3.0


@pytest.mark.parametrize("e", [0.2, 0.4, 0.6, 0.8, 1.0])
def test_damping_ratio_reproduces_restitution_of_the_linear_oscillator(e):
    # Damped linear oscillator: e = exp(-beta pi / sqrt(1 - beta^2)) for damping ratio beta.
    beta = damping_ratio(e)
    assert math.exp(-beta * math.pi / math.sqrt(1 - beta**2)) == pytest.approx(e, rel=1e-12)


def test_pair_tables_rules():
    mix = Mixture((Phase(2e-3, friction=0.2, restitution=0.5),
                   Phase(5e-3, density=2500, friction=0.8, restitution=0.9)), (0.5, 0.5))
    t = pair_tables(mix)
    m = [p.mass for p in mix.phases]
    assert t.effective_mass[0, 1] == pytest.approx(m[0] * m[1] / (m[0] + m[1]))
    assert t.wall_effective_mass == pytest.approx(m)
    assert t.friction[0, 1] == pytest.approx(0.5)
    assert pair_tables(mix, friction_rule="min").friction[0, 1] == pytest.approx(0.2)
    assert pair_tables(mix, friction_rule="geometric").friction[0, 1] == pytest.approx(0.4)
    assert np.allclose(t.friction, t.friction.T)
    t2 = pair_tables(mix, restitution={(0, 1): 0.3})
    assert t2.restitution[1, 0] == 0.3 and t2.restitution[0, 0] == 0.5
    with pytest.raises(InputError, match="friction_rule"):
        pair_tables(mix, friction_rule="max")
    with pytest.raises(InputError, match="restitution"):
        pair_tables(mix, restitution=1.5)
