"""Property-based: any mixture, any small region, any seed -> a valid packing or a clear error."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from granmix.core import GranmixError, InputError
from granmix.materials import Mixture, Phase
from granmix.setup import random_loose_packing


@st.composite
def mixtures(draw):
    k = draw(st.integers(1, 3))
    diameters = draw(st.lists(st.floats(1e-3, 6e-3), min_size=k, max_size=k, unique=True))
    weights = draw(st.lists(st.floats(0.05, 1.0), min_size=k, max_size=k))
    densities = draw(st.lists(st.floats(300.0, 8000.0), min_size=k, max_size=k))
    return Mixture.normalised([Phase(d, rho) for d, rho in zip(diameters, densities,
                                                                strict=True)], weights)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mixture=mixtures(), edges=st.tuples(*[st.floats(3.0, 7.0)] * 3),
       phi=st.floats(0.02, 0.25), seed=st.integers(0, 2**32), periodic_y=st.booleans())
def test_packings_are_valid_or_refused_clearly(mixture, edges, phi, seed, periodic_y, checks):
    lengths = np.array(edges) * mixture.d_max
    periodic = (True, periodic_y, True)
    try:
        p = random_loose_packing(mixture, lengths, solid_fraction=phi, seed=seed,
                                 periodic=periodic)
    except (InputError, GranmixError) as exc:  # a clear, one-line refusal is acceptable
        assert str(exc) and "\n" not in str(exc)
        return
    assert checks.min_gap(p.position, p.radius, lengths, periodic) >= 0.0
    v = np.pi * mixture.diameters**3 / 6
    solid = np.sum((4 / 3) * np.pi * p.radius**3)
    # whole-grain allocation: each count is within one grain of its exact value, so phase i's
    # volume is within v_i of eps_i V_target and V_target within sum(v) of the actual total
    per_phase = np.bincount(p.phase, weights=(4 / 3) * np.pi * p.radius**3,
                            minlength=mixture.n_phases)
    bound = v + mixture.volume_fractions * v.sum()
    assert np.all(np.abs(per_phase - mixture.volume_fractions * solid) <= bound * (1 + 1e-9))
    np.testing.assert_array_equal(
        p.position, random_loose_packing(mixture, lengths, solid_fraction=phi, seed=seed,
                                         periodic=periodic).position)
