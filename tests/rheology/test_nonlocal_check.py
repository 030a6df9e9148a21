"""The local-rheology prediction of a gravity bed's shear rate (docs/collapse.md#non-locality):
a bed that follows the local mu(I) law exactly is predicted exactly; below mu1 the law
predicts no flow, at or above mu2 it has no solution; a fit.json without the law is one line."""

from __future__ import annotations

import numpy as np
import pytest

from granmix.core.errors import InputError
from granmix.rheology.model import mu_of_I
from granmix.rheology.nonlocal_check import (
    inertial_number_of_mu,
    law_of_fit,
    local_prediction,
)

D43, RHO_S, G = 0.005, 1050.0, 9.81
FIT = {"mu1": {"value": 0.38}, "mu2": {"value": 0.64}, "I0": {"value": 0.28}, "mu_column": "mu"}


def bed(I: np.ndarray) -> dict:
    """summary["local"] of a bed under gravity whose every bin obeys mu = mu(I)."""
    y = np.linspace(0.015, 0.085, I.size)
    P = 2000.0 + 0.6 * RHO_S * G * (0.1 - y)
    law = law_of_fit(FIT)
    mu = mu_of_I(I, law["mu1"], law["mu2"], law["I0"])
    rate = -I * np.sqrt(P / RHO_S) / D43  # the sign of dV/dy does not matter

    def entry(v):
        return {"value": list(v), "stderr": list(0.05 * np.abs(v))}

    return {"y": list(y), "mu": entry(mu), "P": entry(P), "gammadot": entry(rate)}


def test_a_bed_that_follows_the_local_law_is_predicted_exactly():
    I = np.geomspace(1e-3, 0.5, 12)
    pred = local_prediction(bed(I), law_of_fit(FIT), D43=D43, rho_s=RHO_S)
    np.testing.assert_allclose(pred["I_local"], I, rtol=1e-10)
    np.testing.assert_allclose(pred["gammadot_local"], pred["gammadot"], rtol=1e-10)
    assert pred["below_yield"] == pred["no_solution"] == 0


def test_below_mu1_no_flow_and_above_mu2_no_solution():
    I = inertial_number_of_mu(np.array([0.2, 0.38, 0.51, 0.64, 0.9, np.nan]), 0.38, 0.64, 0.28)
    assert I[0] == 0.0 and I[1] == 0.0
    assert I[2] == pytest.approx(0.28 * 0.13 / 0.13)
    assert np.isnan(I[3:]).all()
    local = bed(np.geomspace(1e-2, 0.1, 4))
    local["mu"]["value"][0] = 0.3  # a creeping bin under the yield ratio
    local["mu"]["value"][3] = 0.7
    pred = local_prediction(local, law_of_fit(FIT), D43=D43, rho_s=RHO_S)
    assert pred["gammadot_local"][0] == 0.0 and pred["below_yield"] == 1
    assert np.isnan(pred["gammadot_local"][3]) and pred["no_solution"] == 1


def test_a_fit_without_the_mu_law_is_one_clear_line():
    with pytest.raises(InputError, match="I0") as info:
        law_of_fit({**FIT, "I0": None})
    assert "\n" not in str(info.value)
    with pytest.raises(InputError, match="mu2"):
        law_of_fit({**FIT, "mu2": {"value": 0.3}})
