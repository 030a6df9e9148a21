"""Momentum balance of a bed under gravity: the load on each bin (docs/collapse.md#conservation).

In a bed at rest, or in steady flow averaged over time, the y momentum balance of the
coarse-grained fields is d sigma_yy / dy = rho g_y + b_y (compression positive; b the boundary
force density of the plates). Above a bin farther from the bottom plate than the kernel's
reach, integrating from the bin to the top of the grid gives the load on it:

    W(y) = sigma_top + |g_y| int_y^{y_max} phi(y') rho_s dy'          [Pa]

with sigma_top = F_top,y / A the stress of the grains on the top plate (the servo's P) and
rho = phi rho_s the CG density of a monodisperse bed (a mixture: pass rho itself as the
density). The integral is the trapezoid rule over the grid's bins.
"""

from __future__ import annotations

import numpy as np

from granmix.core.errors import InputError


def load_above(y, density, g_y: float, top_stress: float) -> np.ndarray:
    """W(y) of the module docstring at each grid point.

    Parameters
    ----------
    y : array_like (n,)
        Increasing bin centres [m], covering the bed up to above the top plate's face.
    density : array_like (n,)
        CG mass density phi rho_s [kg/m^3] at ``y``.
    g_y : float
        y component of gravity [m/s^2] (negative: down).
    top_stress : float
        Normal stress of the grains on the top plate [Pa].
    """
    y = np.asarray(y, float)
    rho = np.asarray(density, float)
    if y.ndim != 1 or y.shape != rho.shape or y.size < 2 or not np.all(np.diff(y) > 0):
        raise InputError("y, density", f"shapes {y.shape}, {rho.shape}",
                         "two arrays of the same length >= 2, y increasing")
    slab = 0.5 * (rho[1:] + rho[:-1]) * np.diff(y)  # mass per area between neighbours
    above = np.concatenate([np.cumsum(slab[::-1])[::-1], [0.0]])
    return top_stress + abs(g_y) * above
