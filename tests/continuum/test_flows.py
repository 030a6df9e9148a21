"""Continuum flows against closed forms and the momentum balance they must satisfy."""

import math

import numpy as np
import pytest

from granmix.continuum import (
    NoSteadyFlow,
    bagnold_velocity,
    from_mixture,
    plane_shear,
    slope_flow,
)
from granmix.core.errors import InputError
from granmix.materials import Mixture, Phase

MONO = from_mixture(Mixture.monodisperse())
BIDISPERSE = from_mixture(Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5)))


@pytest.mark.parametrize("law", [MONO.with_constant_phi(0.57), MONO, BIDISPERSE],
                         ids=["constant phi", "mono phi(I)", "bidisperse phi(I)"])
@pytest.mark.parametrize("where", [0.1, 0.5, 0.9])
def test_slope_flow_is_the_closed_form_bagnold_profile(law, where):
    # an angle a fraction ``where`` of the way from the friction angle atan(mu1) to atan(mu2)
    lo, hi = math.atan(law.params.mu1), math.atan(law.params.mu2)
    angle = math.degrees(lo + where * (hi - lo))
    H = 30 * law.d
    flow = slope_flow(law, height=H, angle_deg=angle)
    p = law.params
    mu = math.tan(math.radians(angle))
    I = p.I0 * (mu - p.mu1) / (p.mu2 - mu)  # eq. (8) solved for I
    phi = law.phi_constant if law.phi_constant is not None else p.phi(I)
    exact = bagnold_velocity(flow.y, height=H, angle_deg=angle, I=I, phi=phi, d=law.d)
    np.testing.assert_allclose(flow.I, I, rtol=1e-12)
    np.testing.assert_allclose(flow.phi, phi, rtol=1e-12)
    # velocity within 1 % of the analytic one everywhere above the base (it is 0 at y = 0)
    assert np.max(np.abs(flow.velocity[1:] / exact[1:] - 1.0)) < 0.01
    # and the flow rate against Q = (2/5)(I/d) sqrt(phi g cos theta) H^(5/2)
    q = 0.4 * I / law.d * math.sqrt(phi * 9.81 * math.cos(math.radians(angle))) * H**2.5
    assert flow.flow_rate == pytest.approx(q, rel=1e-3)


def test_slope_below_the_friction_angle_does_not_flow():
    angle = math.degrees(math.atan(MONO.params.mu1)) - 0.5
    with pytest.raises(NoSteadyFlow, match="does not flow"):
        slope_flow(MONO, height=0.1, angle_deg=angle)
    with pytest.raises(NoSteadyFlow, match="accelerates"):
        slope_flow(MONO, height=0.1, angle_deg=math.degrees(math.atan(MONO.params.mu2)) + 0.5)
    with pytest.raises(InputError, match="--height"):
        slope_flow(MONO, height=-1.0, angle_deg=30.0)


@pytest.mark.parametrize("g, angle", [(0.0, 0.0), (9.81, 0.0), (9.81, 60.0)],
                         ids=["simple shear", "gravity across", "slope 60"])
@pytest.mark.parametrize("speed", [0.01, 0.3])
def test_plane_shear_balances_forces_and_moves_the_plate(g, angle, speed):
    law = BIDISPERSE
    P0, H = 2000.0, 20 * law.d
    flow = plane_shear(law, pressure=P0, top_speed=speed, height=H, g=g, angle_deg=angle)
    assert flow.velocity[0] == 0.0
    assert flow.velocity[-1] == pytest.approx(speed, rel=1e-6)
    # the plates carry the bed's weight: bottom minus top = weight per area, both components
    weight = law.rho_s * g * np.trapezoid(flow.phi, flow.y)
    th = math.radians(angle)
    assert flow.P[-1] == pytest.approx(P0, rel=1e-12)
    assert flow.P[0] - flow.P[-1] == pytest.approx(weight * math.cos(th), rel=1e-9, abs=1e-9)
    assert flow.tau[0] - flow.tau[-1] == pytest.approx(weight * math.sin(th), rel=1e-9,
                                                       abs=1e-9)
    # locally: d sigma_yy/dy = -rho g cos, d sigma_xy/dy = -rho g sin (centred differences
    # of the trapezoid integral are exact for its own midpoint densities)
    rho_mid = law.rho_s * 0.5 * (flow.phi[1:] + flow.phi[:-1])
    dy = np.diff(flow.y)
    np.testing.assert_allclose(np.diff(flow.P) / dy, -rho_mid * g * math.cos(th), atol=1e-6)
    np.testing.assert_allclose(np.diff(flow.tau) / dy, -rho_mid * g * math.sin(th), atol=1e-6)
    # and the local rheology holds where the grains flow
    flowing = flow.I > 0
    np.testing.assert_allclose(flow.tau[flowing] / flow.P[flowing], law.params.mu(flow.I[flowing]),
                               rtol=1e-9)


def test_plane_shear_without_gravity_is_uniform():
    flow = plane_shear(MONO, pressure=2000.0, top_speed=0.1, height=0.1)
    rate = 0.1 / 0.1
    I = rate * MONO.d / math.sqrt(2000.0 / MONO.rho_s)
    np.testing.assert_allclose(flow.I, I, rtol=1e-9)
    np.testing.assert_allclose(flow.velocity, flow.y * rate, atol=1e-9)
    assert flow.tau[0] / 2000.0 == pytest.approx(float(MONO.params.mu(I)), rel=1e-9)


def test_gravity_across_the_bed_localises_the_shear_at_the_top():
    # the stress ratio falls with depth: below mu1 the bed does not shear (local rheology)
    flow = plane_shear(MONO, pressure=100.0, top_speed=0.05, height=40 * MONO.d, g=9.81)
    assert flow.I[0] == 0.0 and flow.I[-1] > 0.0
    assert np.all(np.diff(flow.shear_rate) >= -1e-12)
