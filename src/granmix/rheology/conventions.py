"""Candidate conventions for the paper's |sigma^D|, P and Theta, as separately named measures.

The paper (Methods, Coarse Graining) states ``mu = |sigma^D| / P`` with
``|sigma^D| = sqrt(0.5 sigma'^D_ij sigma'^D_ij)`` formed from "the 2D version of the stress
tensor", ``P = tr(sigma) / 3`` and ``T = tr(sigma^k) / (3 rho)``, ``Theta = rho_s T / P``.
granmix's default measures (:mod:`granmix.rheology.measures`) implement exactly that, reading
"2D version" as the x-y block (flow and gradient directions) and its own 2D deviator. The text
leaves room for other readings; each reading is a named function here, computed from the same
stress tensors, so that a comparison with the paper can say which readings can or cannot explain
a difference (docs/fidelity-mu.md). None of them is a default and none is fitted.

All stresses are (..., 3, 3) [Pa], compression positive, axes (x flow, y gradient, z vorticity);
shear components use the symmetric part. Kinetic stresses are (..., 3, 3) [Pa] and densities
[kg/m^3].
"""

from __future__ import annotations

import numpy as np


def safe_ratio(num, den):
    """num / den where den > 0, NaN elsewhere (no warnings)."""
    num, den = np.asarray(num, float), np.asarray(den, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def _sym(s: np.ndarray) -> np.ndarray:
    return 0.5 * (s + np.swapaxes(s, -1, -2))


def pressure_trace3(sigma) -> np.ndarray:
    """P = tr(sigma) / 3 [Pa] (the paper's stated pressure)."""
    return np.trace(np.asarray(sigma, float), axis1=-2, axis2=-1) / 3.0


def pressure_in_plane(sigma) -> np.ndarray:
    """P_2D = (sigma_xx + sigma_yy) / 2 [Pa]: the mean normal stress of the x-y block."""
    s = np.asarray(sigma, float)
    return 0.5 * (s[..., 0, 0] + s[..., 1, 1])


def pressure_normal(sigma) -> np.ndarray:
    """sigma_yy [Pa]: the normal stress on the shear plane (what a plate servo imposes)."""
    return np.asarray(sigma, float)[..., 1, 1]


PRESSURES = {
    "P_tr3": (pressure_trace3, "tr(sigma)/3 (paper)"),
    "P_2d": (pressure_in_plane, "(sigma_xx + sigma_yy)/2"),
    "P_yy": (pressure_normal, "sigma_yy"),
}


# ---------------------------------------------------------------------------- |sigma^D|
def deviator_2d(sigma) -> np.ndarray:
    """sqrt(0.5 s:s) of the 2D deviator s = S - tr(S)/2 I of the x-y block S [Pa].

    Equals sqrt(((sxx - syy)/2)^2 + sxy^2): the radius of Mohr's circle in the x-y plane.
    granmix's default numerator.
    """
    s = _sym(np.asarray(sigma, float))
    return np.sqrt((0.5 * (s[..., 0, 0] - s[..., 1, 1])) ** 2 + s[..., 0, 1] ** 2)


def deviator_2d_full_norm(sigma) -> np.ndarray:
    """sqrt(s:s) of the 2D deviator (no factor 1/2): sqrt(2) times :func:`deviator_2d` [Pa]."""
    return np.sqrt(2.0) * deviator_2d(sigma)


def deviator_2d_about_p3(sigma) -> np.ndarray:
    """sqrt(0.5 s:s) with s = S - P I the x-y block S minus the 3D pressure P = tr/3 [Pa].

    The reading "2D tensor, deviator taken with the pressure of all 3 contributions": the
    in-plane normal stresses' departure from tr/3 counts too.
    """
    s = _sym(np.asarray(sigma, float))
    p = pressure_trace3(s)
    return np.sqrt(0.5 * ((s[..., 0, 0] - p) ** 2 + (s[..., 1, 1] - p) ** 2)
                   + s[..., 0, 1] ** 2)


def deviator_3d(sigma) -> np.ndarray:
    """sqrt(0.5 s:s) of the full 3D deviator s = sigma - tr(sigma)/3 I [Pa]."""
    s = _sym(np.asarray(sigma, float))
    dev = s - pressure_trace3(s)[..., None, None] * np.eye(3)
    return np.sqrt(0.5 * np.sum(dev * dev, axis=(-2, -1)))


def deviator_3d_full_norm(sigma) -> np.ndarray:
    """sqrt(s:s) of the 3D deviator [Pa]."""
    return np.sqrt(2.0) * deviator_3d(sigma)


def von_mises(sigma) -> np.ndarray:
    """q = sqrt(1.5 s:s) of the 3D deviator [Pa] (soil mechanics' q; q/p = sqrt(3) mu_3d)."""
    return np.sqrt(3.0) * deviator_3d(sigma)


def shear_component(sigma) -> np.ndarray:
    """|sigma_xy| [Pa] (symmetric part)."""
    return np.abs(_sym(np.asarray(sigma, float))[..., 0, 1])


DEVIATORS = {
    "dev_2d": (deviator_2d, "sqrt(0.5 s:s), s = 2D deviator of the x-y block (granmix default)"),
    "dev_2d_full": (deviator_2d_full_norm, "sqrt(s:s), 2D deviator"),
    "dev_2d_about_P3": (deviator_2d_about_p3, "sqrt(0.5 s:s), s = x-y block - tr(sigma)/3 I"),
    "dev_3d": (deviator_3d, "sqrt(0.5 s:s), 3D deviator"),
    "dev_3d_full": (deviator_3d_full_norm, "sqrt(s:s), 3D deviator"),
    "von_mises": (von_mises, "sqrt(1.5 s:s), 3D deviator"),
    "tau_xy": (shear_component, "|sigma_xy|"),
}


def friction(sigma, deviator: str = "dev_2d", pressure: str = "P_tr3") -> np.ndarray:
    """mu = |sigma^D| / P for named conventions (``DEVIATORS``, ``PRESSURES``) [1].

    ``friction(sigma)`` is the paper's stated mu (the granmix default).
    """
    s = np.asarray(sigma, float)
    return safe_ratio(DEVIATORS[deviator][0](s), PRESSURES[pressure][0](s))


# ---------------------------------------------------------------------------- temperature
def temperature_trace3(kinetic, rho) -> np.ndarray:
    """T = tr(sigma^k) / (3 rho) [m^2/s^2] (the paper's stated temperature)."""
    return safe_ratio(np.trace(np.asarray(kinetic, float), axis1=-2, axis2=-1) / 3.0, rho)


def temperature_in_plane(kinetic, rho) -> np.ndarray:
    """T_2D = (sigma^k_xx + sigma^k_yy) / (2 rho) [m^2/s^2]."""
    k = np.asarray(kinetic, float)
    return safe_ratio(0.5 * (k[..., 0, 0] + k[..., 1, 1]), rho)


def temperature_streamwise(kinetic, rho) -> np.ndarray:
    """T_xx = sigma^k_xx / rho [m^2/s^2] (Kim and Kamrin's streamwise component)."""
    return safe_ratio(np.asarray(kinetic, float)[..., 0, 0], rho)


def temperature_gradient(kinetic, rho) -> np.ndarray:
    """T_yy = sigma^k_yy / rho [m^2/s^2] (the gradient component)."""
    return safe_ratio(np.asarray(kinetic, float)[..., 1, 1], rho)


TEMPERATURES = {
    "T_tr3": (temperature_trace3, "tr(sigma^k)/(3 rho) (paper)"),
    "T_2d": (temperature_in_plane, "(k_xx + k_yy)/(2 rho)"),
    "T_xx": (temperature_streamwise, "k_xx/rho (Kim and Kamrin)"),
    "T_yy": (temperature_gradient, "k_yy/rho"),
}


def kinetic_stress_about(mass, velocity, reference_velocity, volume: float) -> np.ndarray:
    """sigma^k = sum_i m_i (v_i - u_i)(v_i - u_i) / volume [Pa], u_i each grain's reference.

    The kinetic stress of a homogeneous region about a given mean flow evaluated at each grain's
    own position (no kernel: the mean shear inside a coarse-graining kernel does not count).

    Parameters
    ----------
    mass : (N,) [kg]
    velocity, reference_velocity : (N, 3) [m/s]
    volume : float
        The region's volume [m^3].
    """
    m = np.asarray(mass, float)
    dv = np.asarray(velocity, float) - np.asarray(reference_velocity, float)
    return np.einsum("i,ia,ib->ab", m, dv, dv) / float(volume)


def fitted_shear_flow(position, velocity, mass) -> tuple[float, float]:
    """(gammadot [1/s], v0 [m/s]) of the mass-weighted least-squares line v_x = v0 + gammadot y."""
    y = np.asarray(position, float)[:, 1]
    vx = np.asarray(velocity, float)[:, 0]
    w = np.asarray(mass, float)
    ym = np.average(y, weights=w)
    vm = np.average(vx, weights=w)
    var = np.average((y - ym) ** 2, weights=w)
    rate = np.average((y - ym) * (vx - vm), weights=w) / var if var > 0 else float("nan")
    return float(rate), float(vm - rate * ym)


def dimensionless_temperature(t, p, rho_ref) -> np.ndarray:
    """Theta = rho_ref T / P [1]; rho_ref = rho_s (paper) or the bulk density rho = phi rho_s."""
    return safe_ratio(np.asarray(rho_ref, float) * np.asarray(t, float), p)
