"""Force kernels: grain pairs from the half list, and planar walls.

Parallel over ``n_chunks`` contiguous row ranges; each chunk accumulates into its own private
force/torque buffer ``fbuf[t]`` (no atomics): the pair kernel first zeroes the chunk's own rows,
the pairs then write its own rows and a few rows of later chunks (``spill``, see
:func:`granmix.engine.neighbours.spill_rows`), and the integrator moves each spilled entry
into its owner's buffer, in chunk order, so results are bit-identical for a given chunk
(thread) count.
"""

from __future__ import annotations

import math

from numba import njit, prange

from granmix.engine.boundary import (
    PW_DAMP,
    PW_MU,
    PW_SIDE,
    PW_VX,
    PW_VY,
    PW_VZ,
    PW_Y,
)
from granmix.engine.bundles import PARTNER_WALL
from granmix.engine.contact.pair import contact_force
from granmix.engine.images import IMAGE_MASK, TOUCHED

#: fastmath without the no-NaN / no-inf assumptions, so the instability guard still sees NaNs.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}

# Columns of the per-chunk guard record: worst overlap / smaller diameter, i, j, and the
# chunk's contact virial sum f_y b_y over grain pairs [N m] (for the box-pressure servo).
GUARD_RATIO, GUARD_I, GUARD_J, GUARD_VIRIAL_YY = 0, 1, 2, 3


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def pair_forces(dt, grains, pairs, law, chunks):
    """Add every grain-pair contact force [N] and torque [N m] into the chunk buffers; update
    the springs ``pairs.xi`` [m] (``dt`` [s]; bundles of :mod:`granmix.engine.bundles`).

    Pair ``k`` of the list sees the image of ``j`` fixed at the last build
    (:mod:`granmix.engine.images`): ``x_j - x_i + shift[image[k]]``, no
    minimum-image arithmetic per pair. Bit ``TOUCHED`` of ``image[k]`` marks a pair that may hold
    a spring, so a pair that stays apart costs no read of ``xi``.
    ``guard[t]`` receives the chunk's largest overlap / smaller diameter, its pair and the
    virial sum of ``f_y dy`` [N m] (force on i, branch x_j - x_i).
    """
    x, v, w, radius, inv_mass, phase = (grains.x, grains.v, grains.w, grains.radius,
                                        grains.inv_mass, grains.phase)
    offsets, nbr, image, xi, shift = pairs.offsets, pairs.nbr, pairs.image, pairs.xi, pairs.shift
    law_i, law_f, friction, damp, e_star, g_star = (law.codes, law.params, law.friction, law.damp,
                                                    law.e_star, law.g_star)
    bounds, fbuf, tbuf, guard = chunks.bounds, chunks.fbuf, chunks.tbuf, chunks.guard
    n_chunks = bounds.shape[0] - 1
    for t in prange(n_chunks):
        worst = 0.0
        worst_i = -1
        worst_j = -1
        virial = 0.0
        for i in range(bounds[t], bounds[t + 1]):  # spilled rows were emptied by the integrator
            for a in range(3):
                fbuf[t, i, a] = 0.0
                tbuf[t, i, a] = 0.0
        for i in range(bounds[t], bounds[t + 1]):
            xi_x, xi_y, xi_z = x[i, 0], x[i, 1], x[i, 2]
            ri = radius[i]
            fix = fiy = fiz = 0.0
            tix = tiy = tiz = 0.0
            for k in range(offsets[i], offsets[i + 1]):
                j = nbr[k]
                code = image[k]
                c = code & IMAGE_MASK
                dx = x[j, 0] - xi_x + shift[c, 0]
                dy = x[j, 1] - xi_y + shift[c, 1]
                dz = x[j, 2] - xi_z + shift[c, 2]
                r2 = dx * dx + dy * dy + dz * dz
                rj = radius[j]
                rsum = ri + rj
                if r2 >= rsum * rsum:
                    if code & TOUCHED:
                        xi[k, 0] = 0.0
                        xi[k, 1] = 0.0
                        xi[k, 2] = 0.0
                        image[k] = c
                    continue
                if not code & TOUCHED:
                    image[k] = code | TOUCHED
                r = math.sqrt(r2)
                inv_r = 1.0 / r
                nx, ny, nz = dx * inv_r, dy * inv_r, dz * inv_r
                delta = rsum - r
                dmin = 2.0 * min(ri, rj)
                if delta > worst * dmin:  # the division only for a new worst overlap
                    worst, worst_i, worst_j = delta / dmin, i, j
                a_i = 0.5 * r + (ri * ri - rj * rj) * 0.5 * inv_r
                a_j = r - a_i
                m_eff = 1.0 / (inv_mass[i] + inv_mass[j])
                r_eff = ri * rj / rsum
                pi_, pj = phase[i], phase[j]
                (fx, fy, fz, ti0, ti1, ti2, tj0, tj1, tj2, s0, s1, s2) = contact_force(
                    law_i, law_f, delta, nx, ny, nz, a_i, a_j,
                    v[i, 0] - v[j, 0] + shift[c, 3], v[i, 1] - v[j, 1], v[i, 2] - v[j, 2],
                    w[i, 0], w[i, 1], w[i, 2], w[j, 0], w[j, 1], w[j, 2],
                    m_eff, r_eff, e_star[pi_, pj], g_star[pi_, pj], friction[pi_, pj],
                    damp[pi_, pj], xi[k, 0], xi[k, 1], xi[k, 2], dt)
                xi[k, 0] = s0
                xi[k, 1] = s1
                xi[k, 2] = s2
                virial += fy * dy
                fix += fx
                fiy += fy
                fiz += fz
                tix += ti0
                tiy += ti1
                tiz += ti2
                fbuf[t, j, 0] -= fx
                fbuf[t, j, 1] -= fy
                fbuf[t, j, 2] -= fz
                tbuf[t, j, 0] += tj0
                tbuf[t, j, 1] += tj1
                tbuf[t, j, 2] += tj2
            fbuf[t, i, 0] += fix
            fbuf[t, i, 1] += fiy
            fbuf[t, i, 2] += fiz
            tbuf[t, i, 0] += tix
            tbuf[t, i, 1] += tiy
            tbuf[t, i, 2] += tiz
        guard[t, GUARD_RATIO] = worst
        guard[t, GUARD_I] = worst_i
        guard[t, GUARD_J] = worst_j
        guard[t, GUARD_VIRIAL_YY] = virial


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def wall_forces(dt, grains, law, walls, chunks):
    """Contacts of free grains with planar walls ``y = const`` (rigid, flat, frictional).

    Overlap ``delta = R - side (y - y_w)``; the contact point is on the plane
    (``a_i = R - delta``, the radical-plane limit of an infinite sphere); ``m* = m_i``,
    ``R* = R_i``. ``chunks.wall_chunk[t, w]`` receives the force the chunk's grains exert on
    wall w [N]; the wall springs ``walls.xi`` [m] are updated.
    """
    x, v, w, radius, mass, frozen = (grains.x, grains.v, grains.w, grains.radius, grains.mass,
                                     grains.frozen)
    law_i, law_f, e_star_wall, g_star_wall = (law.codes, law.params, law.e_star_wall,
                                              law.g_star_wall)
    table, xi_wall = walls.table, walls.xi
    bounds, fbuf, tbuf, wall_chunk, guard = (chunks.bounds, chunks.fbuf, chunks.tbuf,
                                             chunks.wall_chunk, chunks.guard)
    n_chunks = bounds.shape[0] - 1
    n_walls = table.shape[0]
    for t in prange(n_chunks):
        worst = guard[t, GUARD_RATIO]
        wi = -1
        for m in range(n_walls):
            wall_chunk[t, m, 0] = 0.0
            wall_chunk[t, m, 1] = 0.0
            wall_chunk[t, m, 2] = 0.0
        for i in range(bounds[t], bounds[t + 1]):
            if frozen[i]:
                continue
            for m in range(n_walls):
                side = table[m, PW_SIDE]
                gap = side * (x[i, 1] - table[m, PW_Y])
                delta = radius[i] - gap
                if delta <= 0.0:
                    xi_wall[i, m, 0] = 0.0
                    xi_wall[i, m, 1] = 0.0
                    xi_wall[i, m, 2] = 0.0
                    continue
                ratio = delta / (2.0 * radius[i])
                if ratio > worst:
                    worst, wi = ratio, i
                (fx, fy, fz, ti0, ti1, ti2, _, _, _, s0, s1, s2) = contact_force(
                    law_i, law_f, delta, 0.0, -side, 0.0, gap, 0.0,
                    v[i, 0] - table[m, PW_VX], v[i, 1] - table[m, PW_VY],
                    v[i, 2] - table[m, PW_VZ],
                    w[i, 0], w[i, 1], w[i, 2], 0.0, 0.0, 0.0,
                    mass[i], radius[i], e_star_wall, g_star_wall, table[m, PW_MU],
                    table[m, PW_DAMP], xi_wall[i, m, 0], xi_wall[i, m, 1], xi_wall[i, m, 2], dt)
                xi_wall[i, m, 0] = s0
                xi_wall[i, m, 1] = s1
                xi_wall[i, m, 2] = s2
                fbuf[t, i, 0] += fx
                fbuf[t, i, 1] += fy
                fbuf[t, i, 2] += fz
                tbuf[t, i, 0] += ti0
                tbuf[t, i, 1] += ti1
                tbuf[t, i, 2] += ti2
                wall_chunk[t, m, 0] -= fx
                wall_chunk[t, m, 1] -= fy
                wall_chunk[t, m, 2] -= fz
        if wi >= 0:
            guard[t, GUARD_RATIO] = worst
            guard[t, GUARD_I] = wi
            guard[t, GUARD_J] = PARTNER_WALL
