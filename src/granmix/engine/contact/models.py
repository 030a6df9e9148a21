"""Contact sub-models: small compiled functions selected by integer code (docs/contact-law.md).

Each slot of a contact law (normal, damping, tangential, rolling) is a ``@njit`` function whose
behaviour is chosen by an integer model code; the pair and wall kernels call them in sequence.
Codes, not closures, keep numba's on-disk cache valid across processes.

Sign conventions (MFIX-DEM ``calc_force_dem``): ``n`` is the unit vector from particle i to j;
``v_rel = v_i - v_j + (a_i w_i + a_j w_j) x n`` is the velocity of i's contact point relative to
j's; the force on i is ``F = -(k_n delta_n + eta_n v_n) n + F_t`` with ``v_n = v_rel . n``, and
``F_t = -k_t xi - eta_t v_t``, ``xi <- xi + dt v_t`` (docs/contact-law.md#conventions;
``v_j - v_i`` for the translational part would, with this force formula, make the dashpot
attract on approach: the MFIX sign is used here, docs/departures.md#contact-law).
"""

from __future__ import annotations

import math

from numba import njit

# Normal models.
NORMAL_HOOKE = 0
NORMAL_HERTZ = 1
# Tangential models.
TANGENTIAL_NONE = 0
TANGENTIAL_LINEAR_HISTORY = 1
TANGENTIAL_MINDLIN = 2
# History handling.
HISTORY_MFIX = 0
HISTORY_PROJECTED = 1
# Rolling models.
ROLLING_NONE = 0
ROLLING_MFIX = 1

# Layout of the integer and float law vectors handed to kernels.
LI_NORMAL, LI_TANGENTIAL, LI_HISTORY, LI_ROLLING, LI_CLAMP = 0, 1, 2, 3, 4
LF_KN, LF_KT_FACTOR, LF_ETAT_FACTOR, LF_MEW_R = 0, 1, 2, 3


@njit(cache=True, fastmath=True, inline="always")
def normal_elastic(code, delta, k_n, k_hertz):
    """Elastic normal force magnitude [N] and the stiffness that scales the dashpot [N/m].

    hooke: ``F = k_n delta`` (stiffness ``k_n``);
    hertz: ``F = k_hz delta^(3/2)`` with ``k_hz = 4/3 E* sqrt(R*)`` (stiffness ``k_hz sqrt(delta)``,
    i.e. ``F/delta``, as LAMMPS' damping sub-models use).
    """
    if code == NORMAL_HOOKE:
        return k_n * delta, k_n
    s = math.sqrt(delta)
    return k_hertz * delta * s, k_hertz * s


@njit(cache=True, fastmath=True, inline="always")
def normal_damping(damp_prefactor, m_eff, stiffness):
    """Normal dashpot eta_n [kg/s] = prefactor * sqrt(m* K).

    The prefactor (from :func:`granmix.engine.contact.law.compile_contact_law`) is
    ``2 beta(e)`` for hooke (MFIX: ``eta_n = 2 beta sqrt(m* k_n)``) and ``sqrt(5) beta(e)`` for
    hertz (LAMMPS ``damping coeff_restitution`` = ``2 sqrt(5/6) beta sqrt(m* S_n)`` with
    ``S_n = 3/2 F/delta``).
    """
    return damp_prefactor * math.sqrt(m_eff * stiffness)


@njit(cache=True, fastmath=True, inline="always")
def tangential_stiffness(code, k_n, kt_factor, g_star, r_eff, delta):
    """k_t [N/m]: ``kt_factor k_n`` (linear_history) or ``8 G* sqrt(R* delta)`` (mindlin)."""
    if code == TANGENTIAL_MINDLIN:
        return 8.0 * g_star * math.sqrt(r_eff * delta)
    return kt_factor * k_n


@njit(cache=True, fastmath=True, inline="always")
def tangential_force(history_code, k_t, eta_t, mu, fn_abs, nx, ny, nz, vtx, vty, vtz,
                     xi0, xi1, xi2, dt):
    """Tangential force on i [N] and the updated spring ``xi`` [m] (MFIX linear history).

    ``xi <- xi + dt v_t`` (with ``history="projected"`` the normal part of the old ``xi`` is removed
    first); ``F_t = -k_t xi - eta_t v_t``; if ``|F_t| > mu |F_n|`` then
    ``F_t = -mu |F_n| xi/|xi|`` and ``xi = (mu |F_n| / k_t) xi/|xi|``
    (docs/contact-law.md#tangential-force).
    """
    if history_code == HISTORY_PROJECTED:
        xn = xi0 * nx + xi1 * ny + xi2 * nz
        xi0 -= xn * nx
        xi1 -= xn * ny
        xi2 -= xn * nz
    xi0 += dt * vtx
    xi1 += dt * vty
    xi2 += dt * vtz
    ftx = -k_t * xi0 - eta_t * vtx
    fty = -k_t * xi1 - eta_t * vty
    ftz = -k_t * xi2 - eta_t * vtz
    ft2 = ftx * ftx + fty * fty + ftz * ftz
    fmax = mu * fn_abs
    if ft2 > fmax * fmax:
        xim2 = xi0 * xi0 + xi1 * xi1 + xi2 * xi2
        if xim2 > 0.0:
            inv = 1.0 / math.sqrt(xim2)
            tx, ty, tz = xi0 * inv, xi1 * inv, xi2 * inv
            ftx, fty, ftz = -fmax * tx, -fmax * ty, -fmax * tz
            s = fmax / k_t
            xi0, xi1, xi2 = s * tx, s * ty, s * tz
        else:
            # No spring yet (xi = 0): the dashpot alone exceeds the cap; scale it down.
            scale = fmax / math.sqrt(ft2)
            ftx *= scale
            fty *= scale
            ftz *= scale
    return ftx, fty, ftz, xi0, xi1, xi2


@njit(cache=True, fastmath=True, inline="always")
def rolling_torque(code, mew_r, fn_elastic, wx, wy, wz):
    """MFIX rolling resistance torque on one particle [N m]: ``-MEW_R k_n delta_n w/|w|``."""
    if code == ROLLING_NONE:
        return 0.0, 0.0, 0.0
    w2 = wx * wx + wy * wy + wz * wz
    if w2 == 0.0:
        return 0.0, 0.0, 0.0
    s = -mew_r * fn_elastic / math.sqrt(w2)
    return s * wx, s * wy, s * wz
