"""Fig. 9's verdicts in the fidelity report (docs/collapse.md#in-the-fidelity-report): points
drawn on the paper's cubics with 5 % scatter in every geometry and size class collapse; the same
points with mu scaled by 1.3 do not; a geometry without points leaves the claims undetermined;
the campaign's simple shear is its reference-grain sweeps."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from granmix.rheology.collapse import GEOMETRIES, campaign_points, collapse_scatter
from granmix.rheology.fidelity import collapse_verdicts, on_the_curve
from granmix.rheology.model import SCALING_EXPONENT
from granmix.rheology.scaling_fits import PAPER_CUBICS, cubic
from granmix.rheology.synthetic_campaign import PAPER_DESIGN, synthetic_campaign

N = 200  # points per group: with 99.7 % expected within 15 %, < 90 % has p ~ 1e-20


def on_both_cubics(n: int, scatter: float, seed: int, *, geometry: str, sizes: str):
    """Points on eq. 34 and eq. 35 at once times exp(eps), eps ~ N(0, scatter): Theta from
    eq. 34 and phi = exp((c34 - c35) / 2), so that mu Theta^p / phi^2 is eq. 35's too (phi
    0.535-0.590 over I = 1e-3-0.5, the paper's own range)."""
    rng = np.random.default_rng(seed)
    I = 10 ** rng.uniform(-3, np.log10(0.5), n)
    L = np.log(I)
    kk, mod = cubic(L, PAPER_CUBICS["kim_kamrin"]), cubic(L, PAPER_CUBICS["modified"])
    phi = np.exp(0.5 * (kk - mod))
    Theta = 10 ** rng.uniform(-4, -1, n)
    mu = np.exp(kk + rng.normal(0.0, scatter, n)) / Theta**SCALING_EXPONENT
    return pd.DataFrame({"geometry": geometry, "dispersity": sizes, "I": I, "mu": mu,
                         "phi": phi, "Theta": Theta, "flagged": False})


def three_geometries(scatter: float = 0.05, mu_factor: float = 1.0, geometries=GEOMETRIES):
    parts = [on_both_cubics(N, scatter, 10 * k + j, geometry=g, sizes=s)
             for k, g in enumerate(geometries) for j, s in enumerate(("mono", "poly"))]
    points = pd.concat(parts, ignore_index=True)
    points["mu"] *= mu_factor
    return points


def test_the_points_lie_on_both_cubics_before_the_noise():
    exact = three_geometries(scatter=0.0)
    assert exact["phi"].between(0.53, 0.59).all()
    for row in collapse_scatter(exact)["rows"]:
        assert row["rms_ln"] == pytest.approx(0.0, abs=1e-12)


def test_points_with_5_percent_scatter_collapse_and_scaled_by_1_3_do_not():
    """5 % log-normal scatter: P(within 15 %) = Phi(-ln 0.85 / 0.05) - Phi(-ln 1.15 / 0.05)
    = 0.997 >= 0.9 in every group; mu x 1.3 puts the cubic's mu 23 % below the measured one
    (within 15 % needs eps < -0.10, 2 sigma: 2 %), every group off the curve."""
    scatter = collapse_scatter(three_geometries())
    assert all(on_the_curve(r) for r in scatter["rows"])
    a, b = collapse_verdicts(scatter)
    assert a.result.startswith("Fig. 9a") and b.result.startswith("Fig. 9b")
    assert b.verdict == "holds"  # eq. 35 collapses them, as the paper claims
    assert a.verdict == "does not hold"  # eq. 34 collapses them too: the paper says it cannot
    scaled = collapse_scatter(three_geometries(mu_factor=1.3))
    assert not any(on_the_curve(r) for r in scaled["rows"])
    a, b = collapse_verdicts(scaled)
    assert b.verdict.startswith("does not hold") and a.verdict.startswith("holds")
    # granmix's own monodisperse simple shear is off the paper's curve: said in the verdict
    assert "monodisperse simple shear is itself off" in b.verdict


def test_a_geometry_without_points_leaves_the_claims_undetermined():
    scatter = collapse_scatter(three_geometries(geometries=("simple_shear", "gravity")))
    for v in collapse_verdicts(scatter):
        assert v.verdict == "not determined (no points of slope)"


def test_campaign_simple_shear_is_the_reference_grains_of_one_size_or_several():
    table = synthetic_campaign(3, n_points=4)
    points = campaign_points(table)
    shear = {label for label, phases in PAPER_DESIGN
             if all(rho == 1050 and mu_p == 0.53 for _, rho, mu_p, _ in phases)}
    assert set(points["label"]) == shear  # no density, friction or other-friction sweep
    assert len(points) == 4 * len(shear)
    sizes = points.groupby("label")["dispersity"].first()
    assert sizes["d 2 mm"] == sizes["d 5 mm"] == "mono"
    assert sizes["5-3-2 mm"] == sizes["2-5 mm"] == "poly"
    assert (points["geometry"] == "simple_shear").all()
