"""Read-only views of a running system: contact lists for frames, contact numbers."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granmix.engine.boundary import BP_L, BP_OFFSET, BP_SHEAR_VELOCITY, BP_Y_PERIODIC
from granmix.engine.contact.pair import contact_force


@njit(cache=True)
def _image(x, i, j, box):
    lx, ly, lz = box[BP_L], box[BP_L + 1], box[BP_L + 2]
    dx = x[j, 0] - x[i, 0]
    dy = x[j, 1] - x[i, 1]
    dz = x[j, 2] - x[i, 2]
    iy = 0.0
    if box[BP_Y_PERIODIC] != 0.0:
        iy = np.rint(dy / ly)
        dy -= iy * ly
        dx -= iy * box[BP_OFFSET]
    dx -= lx * np.rint(dx / lx)
    dz -= lz * np.rint(dz / lz)
    return dx, dy, dz, iy


@njit(cache=True)
def contact_list(dt, box, grains, pairs, law):
    """Every touching pair: (i, j, force on i [N], branch x_j - x_i [m], contact point [m]).

    The force is the one the next step (of ``dt`` [s]) would apply at this state (positions,
    velocities and stored springs); springs are not modified. Images are found by minimum
    image in the box (``BP_*`` vector), not from the list's stored codes.
    """
    x, v, w, radius, inv_mass, phase = (grains.x, grains.v, grains.w, grains.radius,
                                        grains.inv_mass, grains.phase)
    offsets, nbr, xi = pairs.offsets, pairs.nbr, pairs.xi
    law_i, law_f, friction, damp, e_star, g_star = (law.codes, law.params, law.friction, law.damp,
                                                    law.e_star, law.g_star)
    n = x.shape[0]
    count = 0
    for i in range(n):
        for k in range(offsets[i], offsets[i + 1]):
            dx, dy, dz, _ = _image(x, i, nbr[k], box)
            rs = radius[i] + radius[nbr[k]]
            if dx * dx + dy * dy + dz * dz < rs * rs:
                count += 1
    ci = np.empty(count, dtype=np.int64)
    cj = np.empty(count, dtype=np.int64)
    force = np.empty((count, 3))
    branch = np.empty((count, 3))
    point = np.empty((count, 3))
    m = 0
    u = box[BP_SHEAR_VELOCITY]
    for i in range(n):
        for k in range(offsets[i], offsets[i + 1]):
            j = nbr[k]
            dx, dy, dz, iy = _image(x, i, j, box)
            ri, rj = radius[i], radius[j]
            rs = ri + rj
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rs * rs:
                continue
            r = math.sqrt(r2)
            nx, ny, nz = dx / r, dy / r, dz / r
            a_i = 0.5 * r + (ri * ri - rj * rj) / (2.0 * r)
            pi_, pj = phase[i], phase[j]
            res = contact_force(
                law_i, law_f, rs - r, nx, ny, nz, a_i, r - a_i,
                v[i, 0] - v[j, 0] + iy * u, v[i, 1] - v[j, 1], v[i, 2] - v[j, 2],
                w[i, 0], w[i, 1], w[i, 2], w[j, 0], w[j, 1], w[j, 2],
                1.0 / (inv_mass[i] + inv_mass[j]), ri * rj / rs, e_star[pi_, pj],
                g_star[pi_, pj], friction[pi_, pj], damp[pi_, pj],
                xi[k, 0], xi[k, 1], xi[k, 2], dt)
            ci[m], cj[m] = i, j
            force[m, 0], force[m, 1], force[m, 2] = res[0], res[1], res[2]
            branch[m, 0], branch[m, 1], branch[m, 2] = dx, dy, dz
            point[m, 0] = x[i, 0] + a_i * nx
            point[m, 1] = x[i, 1] + a_i * ny
            point[m, 2] = x[i, 2] + a_i * nz
            m += 1
    return ci, cj, force, branch, point


@njit(cache=True)
def count_contacts(box, grains, pairs):
    """Contacts per free particle: (2 n_free-free + n_free-frozen) / N_free."""
    x, radius, frozen = grains.x, grains.radius, grains.frozen
    offsets, nbr = pairs.offsets, pairs.nbr
    n = x.shape[0]
    ends = 0
    n_free = 0
    for i in range(n):
        if not frozen[i]:
            n_free += 1
        for k in range(offsets[i], offsets[i + 1]):
            j = nbr[k]
            dx, dy, dz, _ = _image(x, i, j, box)
            rs = radius[i] + radius[j]
            if dx * dx + dy * dy + dz * dz < rs * rs:
                ends += (0 if frozen[i] else 1) + (0 if frozen[j] else 1)
    return ends / max(n_free, 1)
