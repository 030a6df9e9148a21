"""Time integration: symplectic Euler (MFIX default) and velocity Verlet, translation + rotation.

One kernel does any of: reduce the chunk force buffers into ``f``/``torque`` (in chunk order),
kick (``v += kick dt a``, ``w += kick dt T/I``), drift (``x += dt v``) with periodic /
Lees-Edwards wrapping. Symplectic Euler is reduce + kick(1) + drift; velocity Verlet is
kick(1/2) + drift, forces, then reduce + kick(1/2).

Frozen particles have ``inv_mass = inv_inertia = 0``, so kicks leave them alone (gravity too:
``a = (f + m g) / m`` is written ``f inv_m + g (m inv_m)``) and the drift moves them with their
imposed velocity. The displacement reference ``x0`` (positions at the last neighbour build) is
shifted with every wrap, so ``|x - x0|`` is the true displacement.
"""

from __future__ import annotations

import math

from numba import njit, prange

from granmix.engine.boundary import BP_L, BP_LO, BP_OFFSET, BP_SHEAR_VELOCITY, BP_Y_PERIODIC
from granmix.engine.forces import FASTMATH

# Columns of the per-chunk integration report: largest squared displacement since the build,
# non-finite flag, kinetic sum m v_y^2 over free particles [J] (box-pressure servo).
REPORT_MAX_DISP2, REPORT_NAN, REPORT_KINETIC_YY = 0, 1, 2


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def integrate(n_chunks, do_reduce, kick, do_drift, dt, x, v, w, f, torque, fbuf, tbuf, mass,
              inv_mass, inv_inertia, gravity, box, x0, report):
    """One integration stage over all particles (see module docstring).

    ``report[t]`` receives the chunk's largest squared displacement since the last build and a
    non-finite flag (NaN or inf in x or v).
    """
    n = x.shape[0]
    n_buf = fbuf.shape[0]
    lo0, lo1, lo2 = box[BP_LO], box[BP_LO + 1], box[BP_LO + 2]
    lx, ly, lz = box[BP_L], box[BP_L + 1], box[BP_L + 2]
    y_periodic = box[BP_Y_PERIODIC] != 0.0
    offset = box[BP_OFFSET]
    u_shear = box[BP_SHEAR_VELOCITY]
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    hdt = kick * dt
    for t in prange(n_chunks):
        max_d2 = 0.0
        bad = 0.0
        kin = 0.0
        for i in range(t * n // n_chunks, (t + 1) * n // n_chunks):
            if do_reduce:
                sx = sy = sz = 0.0
                qx = qy = qz = 0.0
                for b in range(n_buf):
                    sx += fbuf[b, i, 0]
                    sy += fbuf[b, i, 1]
                    sz += fbuf[b, i, 2]
                    qx += tbuf[b, i, 0]
                    qy += tbuf[b, i, 1]
                    qz += tbuf[b, i, 2]
                    fbuf[b, i, 0] = 0.0
                    fbuf[b, i, 1] = 0.0
                    fbuf[b, i, 2] = 0.0
                    tbuf[b, i, 0] = 0.0
                    tbuf[b, i, 1] = 0.0
                    tbuf[b, i, 2] = 0.0
                f[i, 0], f[i, 1], f[i, 2] = sx, sy, sz
                torque[i, 0], torque[i, 1], torque[i, 2] = qx, qy, qz
            if kick != 0.0:
                im = inv_mass[i]
                gm = mass[i] * im
                v[i, 0] += hdt * (f[i, 0] * im + gx * gm)
                v[i, 1] += hdt * (f[i, 1] * im + gy * gm)
                v[i, 2] += hdt * (f[i, 2] * im + gz * gm)
                ii = inv_inertia[i]
                w[i, 0] += hdt * torque[i, 0] * ii
                w[i, 1] += hdt * torque[i, 1] * ii
                w[i, 2] += hdt * torque[i, 2] * ii
            if do_drift:
                px = x[i, 0] + dt * v[i, 0]
                py = x[i, 1] + dt * v[i, 1]
                pz = x[i, 2] + dt * v[i, 2]
                if y_periodic:
                    if py >= lo1 + ly:
                        py -= ly
                        px -= offset
                        v[i, 0] -= u_shear
                        x0[i, 1] -= ly
                        x0[i, 0] -= offset
                    elif py < lo1:
                        py += ly
                        px += offset
                        v[i, 0] += u_shear
                        x0[i, 1] += ly
                        x0[i, 0] += offset
                # An LE shift may move x by up to Lx/2 + one step: wrap by whole periods.
                if px >= lo0 + lx or px < lo0:
                    sh = lx * math.floor((px - lo0) / lx)
                    px -= sh
                    x0[i, 0] -= sh
                if pz >= lo2 + lz:
                    pz -= lz
                    x0[i, 2] -= lz
                elif pz < lo2:
                    pz += lz
                    x0[i, 2] += lz
                x[i, 0], x[i, 1], x[i, 2] = px, py, pz
                ex = px - x0[i, 0]
                ey = py - x0[i, 1]
                ez = pz - x0[i, 2]
                d2 = ex * ex + ey * ey + ez * ez
                if d2 > max_d2:
                    max_d2 = d2
                s = px + py + pz + v[i, 0] + v[i, 1] + v[i, 2]
                if not abs(s) < math.inf:
                    bad = 1.0
                kin += mass[i] * inv_mass[i] * mass[i] * v[i, 1] * v[i, 1]
        report[t, 0] = max_d2
        report[t, 1] = bad
        report[t, 2] = kin
