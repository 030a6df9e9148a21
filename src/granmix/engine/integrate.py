"""Time integration: symplectic Euler (MFIX default) and velocity Verlet, translation + rotation.

One kernel does any of: reduce the chunk force buffers into ``f``/``torque`` (each chunk first
moves the entries other chunks spilled into its rows into its own buffer, in chunk order),
kick (``v += kick dt a``, ``w += kick dt T/I``), drift (``x += dt v``). Positions are not
wrapped here: between neighbour builds a grain may leave the box (images.py, skin.py), and the
pair kernel uses the images fixed at the build (:mod:`granmix.engine.images`); the rebuild wraps
(with the Lees-Edwards velocity remap). Each chunk integrates the rows it owns in the force
kernel, so a thread works on the grains already in its cache. Symplectic Euler is reduce +
kick(1) + drift; velocity Verlet is kick(1/2) + drift, forces, then reduce + kick(1/2).

Frozen particles have ``inv_mass = inv_inertia = 0``, so kicks leave them alone (gravity too:
``a = (f + m g) / m`` is written ``f inv_m + g (m inv_m)``) and the drift moves them with their
imposed velocity. ``x0[:, :3]`` holds the positions at the last neighbour build and
``x0[:, 3]`` the reference flow's x-velocity there; the rebuild criterion takes ``x - x0`` less
the reference displacement ``tau x0[:, 3]`` (:mod:`granmix.engine.skin`).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from granmix.engine.boundary import BP_REF_TIME, BP_SERVO_ON
from granmix.engine.forces import FASTMATH

# Columns of the per-chunk integration report: largest squared displacement since the build,
# non-finite flag, kinetic sum m v_y^2 over free particles [J] (box-pressure servo).
REPORT_MAX_DISP2, REPORT_NAN, REPORT_KINETIC_YY = 0, 1, 2


@njit(cache=True, parallel=True, fastmath=FASTMATH)
def integrate(do_reduce, kick, do_drift, dt, gravity, box, grains, chunks):
    """One integration stage over the rows of each chunk (see module docstring).

    ``do_reduce``: gather the chunk buffers into ``grains.f`` [N] and ``grains.torque`` [N m];
    ``kick``: the fraction of ``dt`` [s] the velocities advance by (0: none), under the forces
    and ``gravity`` [m/s^2]; ``do_drift``: ``x += dt v``. ``chunks.report[t]`` receives the
    chunk's largest squared displacement since the last build relative to the reference flow
    [m^2] (:mod:`granmix.engine.skin`), a non-finite flag (NaN or inf in a drifted position,
    hence in x or v) and, with the box servo on, the kinetic sum m v_y^2 [J].
    """
    x, v, w, f, torque, mass, inv_mass, inv_inertia, x0 = (
        grains.x, grains.v, grains.w, grains.f, grains.torque, grains.mass, grains.inv_mass,
        grains.inv_inertia, grains.x0)
    bounds, spill_start, spill, fbuf, tbuf, report = (
        chunks.bounds, chunks.spill_start, chunks.spill, chunks.fbuf, chunks.tbuf, chunks.report)
    n_chunks = bounds.shape[0] - 1
    gx, gy, gz = gravity[0], gravity[1], gravity[2]
    want_kinetic = box[BP_SERVO_ON] != 0.0
    tau = box[BP_REF_TIME]
    hdt = kick * dt
    for t in prange(n_chunks):
        max_d2 = 0.0
        sum_d2 = 0.0  # non-finite iff some drifted position is (one add instead of six tests)
        kin = 0.0
        lo, hi = bounds[t], bounds[t + 1]
        if do_reduce:
            for b in range(n_chunks):
                if b == t:
                    continue
                # the sorted spill of chunk b, restricted to this chunk's rows
                rows = spill[spill_start[b]:spill_start[b + 1]]
                first = spill_start[b] + np.searchsorted(rows, lo)
                for m in range(first, spill_start[b + 1]):
                    i = spill[m]
                    if i >= hi:
                        break
                    for a in range(3):
                        fbuf[t, i, a] += fbuf[b, i, a]
                        tbuf[t, i, a] += tbuf[b, i, a]
                        fbuf[b, i, a] = 0.0  # moved: a second reduce adds nothing
                        tbuf[b, i, a] = 0.0
        for i in range(lo, hi):
            if do_reduce:
                for a in range(3):
                    f[i, a] = fbuf[t, i, a]
                    torque[i, a] = tbuf[t, i, a]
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
                x[i, 0], x[i, 1], x[i, 2] = px, py, pz
                ex = px - x0[i, 0] - tau * x0[i, 3]
                ey = py - x0[i, 1]
                ez = pz - x0[i, 2]
                d2 = ex * ex + ey * ey + ez * ez
                sum_d2 += d2
                if d2 > max_d2:
                    max_d2 = d2
                if want_kinetic:
                    kin += mass[i] * inv_mass[i] * mass[i] * v[i, 1] * v[i, 1]
        report[t, REPORT_MAX_DISP2] = max_d2
        report[t, REPORT_NAN] = 0.0 if abs(sum_d2) < math.inf else 1.0
        report[t, REPORT_KINETIC_YY] = kin
