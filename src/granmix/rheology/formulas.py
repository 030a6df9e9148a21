"""The pointwise definitions of the rheological measures (docs/measures.md), numpy only.

Stress tensors (..., 3, 3) [Pa], compression positive; the symmetric part is used for shear
components. Kept apart from :mod:`granmix.rheology.measures` (the run pipeline, which needs the
coarse graining) so that the protocol, which runs inside LAMMPS ranks, can form the same
measures of its own series.
"""

from __future__ import annotations

import numpy as np


def _sym_xy(sigma: np.ndarray) -> np.ndarray:
    return 0.5 * (sigma[..., 0, 1] + sigma[..., 1, 0])


def pressure(sigma) -> np.ndarray:
    """P = tr(sigma) / 3 [Pa] of stress tensors (..., 3, 3) [Pa]."""
    return np.trace(np.asarray(sigma), axis1=-2, axis2=-1) / 3.0


def _ratio(num, den):
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def friction_2d(sigma) -> np.ndarray:
    """mu = sqrt(((sxx - syy)/2)^2 + sxy^2) / P (docs/measures.md#friction, the paper's mu)."""
    s = np.asarray(sigma)
    dev = np.sqrt((0.5 * (s[..., 0, 0] - s[..., 1, 1])) ** 2 + _sym_xy(s) ** 2)
    return _ratio(dev, pressure(s))


def friction_3d(sigma) -> np.ndarray:
    """mu_3d = sqrt(s_ij s_ij / 2) / P with s the deviator of the symmetric part of sigma."""
    s = np.asarray(sigma)
    sym = 0.5 * (s + np.swapaxes(s, -1, -2))
    p = pressure(s)
    dev = sym - p[..., None, None] * np.eye(3)
    return _ratio(np.sqrt(0.5 * np.sum(dev * dev, axis=(-2, -1))), p)


def shear_stress_ratio(sigma) -> np.ndarray:
    """tau / P = |sxy| / P (symmetric part)."""
    s = np.asarray(sigma)
    return _ratio(np.abs(_sym_xy(s)), pressure(s))


def granular_temperature(kinetic_stress, rho) -> np.ndarray:
    """T = tr(sigma^k) / (3 rho) [m^2/s^2]."""
    return _ratio(np.trace(np.asarray(kinetic_stress), axis1=-2, axis2=-1) / 3.0, np.asarray(rho))


def inertial_number(gammadot, d43: float, p, rho_s: float) -> np.ndarray:
    """I = |gammadot| D43 / sqrt(P / rho_s) (rho_s: volume-weighted intrinsic density)."""
    p = np.asarray(p, float)
    with np.errstate(invalid="ignore"):
        return _ratio(np.abs(gammadot) * d43, np.sqrt(np.where(p > 0, p, np.nan) / rho_s))


def dimensionless_temperature(t, p, rho_s: float) -> np.ndarray:
    """Theta = rho_s T / P."""
    return _ratio(rho_s * np.asarray(t, float), np.asarray(p, float))
