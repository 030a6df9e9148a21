"""One contact, any law: the composition of the sub-models (shared by pair and wall kernels)."""

from __future__ import annotations

import math

from numba import njit

from granmix.engine.contact.models import (
    LF_ETAT_FACTOR,
    LF_KN,
    LF_KT_FACTOR,
    LF_MEW_R,
    LI_CLAMP,
    LI_HISTORY,
    LI_NORMAL,
    LI_ROLLING,
    LI_TANGENTIAL,
    NORMAL_HOOKE,
    ROLLING_NONE,
    TANGENTIAL_NONE,
    normal_damping,
    normal_elastic,
    rolling_torque,
    tangential_force,
    tangential_stiffness,
)


@njit(cache=True, fastmath=True, inline="always")
def contact_force(law_i, law_f, delta, nx, ny, nz, a_i, a_j, vx, vy, vz,
                  wix, wiy, wiz, wjx, wjy, wjz, m_eff, r_eff, e_star, g_star, mu, damp,
                  xi0, xi1, xi2, dt):
    """Force and torques of one contact, and its updated tangential spring.

    Parameters
    ----------
    law_i, law_f : int64 / float64 arrays
        Compiled law (:class:`granmix.engine.contact.law.CompiledLaw`).
    delta : overlap R_i + R_j - |x_ij| [m] (> 0)
    nx, ny, nz : unit normal from i to j
    a_i, a_j : distances from the centres to the contact point [m] (radical plane)
    vx, vy, vz : translational relative velocity v_i - v_j [m/s] (images resolved)
    wi*, wj* : angular velocities [rad/s] (``wj = 0`` for a planar wall)
    m_eff, r_eff : m* [kg], R* [m]
    e_star, g_star : effective Young's and shear moduli [Pa] (hertz / mindlin only)
    mu, damp : pair friction [-] and damping prefactor (2 beta or sqrt(5) beta) [-]
    xi0..2 : tangential spring [m]
    dt : time step [s]

    Returns
    -------
    (fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, xi0, xi1, xi2): force on i [N] (the force on j is
    its opposite), torques on i and j [N m], updated spring [m].
    """
    normal = law_i[LI_NORMAL]
    k_n = law_f[LF_KN]
    k_hertz = 0.0
    if normal != NORMAL_HOOKE:
        k_hertz = (4.0 / 3.0) * e_star * math.sqrt(r_eff)
    f_el, k_damp = normal_elastic(normal, delta, k_n, k_hertz)
    eta_n = normal_damping(damp, m_eff, k_damp)
    # Contact-point relative velocity: rotation adds (a_i w_i + a_j w_j) x n.
    cx = a_i * wix + a_j * wjx
    cy = a_i * wiy + a_j * wjy
    cz = a_i * wiz + a_j * wjz
    vx += cy * nz - cz * ny
    vy += cz * nx - cx * nz
    vz += cx * ny - cy * nx
    vn = vx * nx + vy * ny + vz * nz
    fn = f_el + eta_n * vn  # magnitude along -n (repulsive when positive)
    if law_i[LI_CLAMP] != 0 and fn < 0.0:
        fn = 0.0
    fx = -fn * nx
    fy = -fn * ny
    fz = -fn * nz
    tix = tiy = tiz = tjx = tjy = tjz = 0.0
    tangential = law_i[LI_TANGENTIAL]
    if tangential != TANGENTIAL_NONE:
        vtx = vx - vn * nx
        vty = vy - vn * ny
        vtz = vz - vn * nz
        k_t = tangential_stiffness(tangential, k_n, law_f[LF_KT_FACTOR], g_star, r_eff, delta)
        eta_t = law_f[LF_ETAT_FACTOR] * eta_n
        ftx, fty, ftz, xi0, xi1, xi2 = tangential_force(
            law_i[LI_HISTORY], k_t, eta_t, mu, abs(fn), nx, ny, nz, vtx, vty, vtz,
            xi0, xi1, xi2, dt)
        fx += ftx
        fy += fty
        fz += ftz
        # torque on i: a_i n x F_t; on j: a_j n x F_t (force -F_t applied at -a_j n).
        qx = ny * ftz - nz * fty
        qy = nz * ftx - nx * ftz
        qz = nx * fty - ny * ftx
        tix, tiy, tiz = a_i * qx, a_i * qy, a_i * qz
        tjx, tjy, tjz = a_j * qx, a_j * qy, a_j * qz
    rolling = law_i[LI_ROLLING]
    if rolling != ROLLING_NONE:
        rx, ry, rz = rolling_torque(rolling, law_f[LF_MEW_R], f_el, wix, wiy, wiz)
        tix += rx
        tiy += ry
        tiz += rz
        rx, ry, rz = rolling_torque(rolling, law_f[LF_MEW_R], f_el, wjx, wjy, wjz)
        tjx += rx
        tjy += ry
        tjz += rz
    return fx, fy, fz, tix, tiy, tiz, tjx, tjy, tjz, xi0, xi1, xi2
