"""The compiled run loop: many steps per call, no Python per step.

Per step (symplectic Euler): pair forces -> wall forces -> advance the Lees-Edwards offset ->
reduce + kick + drift -> rigid groups (contact force sums, servo, imposed velocities) -> checks.
Velocity Verlet: offset -> kick(1/2) + drift -> forces -> reduce + kick(1/2) -> groups -> checks.
The loop returns early when the neighbour list must be rebuilt (some grain moved, relative to
the reference shear flow, far enough to spend the skin: :mod:`granmix.engine.skin`), or
when the instability guard fires; the Python layer rebuilds or raises and calls again.
"""

from __future__ import annotations

import math

from numba import njit

from granmix.engine.boundary import (
    BP_L,
    BP_LO,
    BP_OFFSET,
    BP_SERVO_GAIN,
    BP_SERVO_ON,
    BP_SERVO_P,
    BP_SHEAR_RATE,
    BP_SHEAR_VELOCITY,
    BP_SIGMA_YY,
    BP_STRAIN_OFFSET,
    PW_VY,
    PW_Y,
)
from granmix.engine.bundles import (
    INTEGRATOR_VERLET,
    STATUS_DONE,
    STATUS_NAN,
    STATUS_OVERLAP,
    STATUS_REBUILD,
)
from granmix.engine.forces import GUARD_RATIO, GUARD_VIRIAL_YY, pair_forces, wall_forces
from granmix.engine.images import update_image_shifts
from granmix.engine.integrate import (
    REPORT_KINETIC_YY,
    REPORT_MAX_DISP2,
    REPORT_NAN,
    integrate,
)
from granmix.engine.skin import advance_reference, rebuild_due

# Rigid-group table columns (the "relative" servo's G_MEAN_VY: running mean of v_y [m/s],
# G_FILTER: its averaging time [s], G_SLOW_DAMP: the damping relative to rest [kg/s]).
(G_VX, G_VY, G_VZ, G_MODE, G_FEXT, G_MASS, G_DAMP, G_FX, G_FY, G_FZ, G_MEAN_VY, G_FILTER,
 G_SLOW_DAMP, G_SIZE) = range(14)
SERVO_NONE, SERVO_DAMPED, SERVO_PROPORTIONAL, SERVO_RELATIVE = 0, 1, 2, 3
# Accumulator columns (sum of fx, fy, fz over steps, number of steps).
A_FX, A_FY, A_FZ, A_STEPS = 0, 1, 2, 3


@njit(cache=True)
def forces_now(dt, box, grains, pairs, law, walls, chunks):
    """All contact forces [N] and torques [N m] into the chunk buffers (pairs, then planar
    walls) at the current state; springs advance by ``dt`` [s]."""
    update_image_shifts(box, pairs.shift)
    pair_forces(dt, grains, pairs, law, chunks)
    if walls.table.shape[0] > 0:
        wall_forces(dt, grains, law, walls, chunks)


@njit(cache=True)
def update_groups(dt, grains, groups):
    """Sum the contact force on each rigid group [N], run its servo over ``dt`` [s], impose
    its velocity [m/s] on its members."""
    f, v = grains.f, grains.v
    members, group_start, group_acc = groups.members, groups.start, groups.acc
    table = groups.table
    for g in range(table.shape[0]):
        fx = fy = fz = 0.0
        for m in range(group_start[g], group_start[g + 1]):
            i = members[m]
            fx += f[i, 0]
            fy += f[i, 1]
            fz += f[i, 2]
        table[g, G_FX], table[g, G_FY], table[g, G_FZ] = fx, fy, fz
        group_acc[g, A_FX] += fx
        group_acc[g, A_FY] += fy
        group_acc[g, A_FZ] += fz
        group_acc[g, A_STEPS] += 1.0
        mode = table[g, G_MODE]
        if mode == SERVO_DAMPED:
            # M dv/dt = F_y + F_ext - c v, implicit in the damping term (stable for any c).
            m_g, c_g = table[g, G_MASS], table[g, G_DAMP]
            vy = table[g, G_VY] + dt / m_g * (fy + table[g, G_FEXT])
            table[g, G_VY] = vy / (1.0 + c_g * dt / m_g)
        elif mode == SERVO_RELATIVE:
            # M dv/dt = F_y + F_ext - c (v - u) - c_s v, tau du/dt = v - u
            # (granmix.engine.PressureServo): both dampers implicit in v (u at the start of the
            # step), then u relaxes exactly towards the new v over the step.
            m_g, u = table[g, G_MASS], table[g, G_MEAN_VY]
            k = table[g, G_DAMP] * dt / m_g
            k_s = table[g, G_SLOW_DAMP] * dt / m_g
            vy = (table[g, G_VY] + dt / m_g * (fy + table[g, G_FEXT]) + k * u) / (1.0 + k + k_s)
            table[g, G_VY] = vy
            table[g, G_MEAN_VY] = u + (1.0 - math.exp(-dt / table[g, G_FILTER])) * (vy - u)
        elif mode == SERVO_PROPORTIONAL:
            table[g, G_VY] = (fy + table[g, G_FEXT]) / table[g, G_DAMP]
        for m in range(group_start[g], group_start[g + 1]):
            i = members[m]
            v[i, 0] = table[g, G_VX]
            v[i, 1] = table[g, G_VY]
            v[i, 2] = table[g, G_VZ]


@njit(cache=True)
def advance(n_steps, settings, box, grains, pairs, law, walls, groups, chunks):
    """Run up to ``n_steps`` steps; return (steps done, STATUS_* code).

    The bundles are those of :mod:`granmix.engine.bundles`; ``box`` is the boundary's
    parameter vector (``BP_*``), updated in place as the Lees-Edwards offset grows.
    """
    dt, integrator = settings.dt, settings.integrator
    gravity = settings.gravity
    lx = box[BP_L]
    wall_table, wall_force, wall_chunk = walls.table, walls.force, chunks.wall_chunk
    guard = chunks.guard
    for s in range(n_steps):
        advance_reference(box, dt)
        if integrator == INTEGRATOR_VERLET:
            _advance_offset(box, dt, lx)
            integrate(False, 0.5, True, dt, gravity, box, grains, chunks)
            forces_now(dt, box, grains, pairs, law, walls, chunks)
            # The report of the drift stage must survive: use a kick-only pass with no drift.
            max_d2, bad, kinetic = _read_report(chunks.report)
            integrate(True, 0.5, False, dt, gravity, box, grains, chunks)
        else:
            forces_now(dt, box, grains, pairs, law, walls, chunks)
            _advance_offset(box, dt, lx)
            integrate(True, 1.0, True, dt, gravity, box, grains, chunks)
            max_d2, bad, kinetic = _read_report(chunks.report)
        for m in range(wall_table.shape[0]):
            fx = fy = fz = 0.0
            for t in range(wall_chunk.shape[0]):
                fx += wall_chunk[t, m, 0]
                fy += wall_chunk[t, m, 1]
                fz += wall_chunk[t, m, 2]
            wall_force[m, 0], wall_force[m, 1], wall_force[m, 2] = fx, fy, fz
            wall_table[m, PW_Y] += dt * wall_table[m, PW_VY]
        if groups.table.shape[0] > 0:
            update_groups(dt, grains, groups)
        if box[BP_SERVO_ON] != 0.0:
            box_servo(dt, box, grains, guard, kinetic)
        worst = 0.0
        for t in range(guard.shape[0]):
            worst = max(worst, guard[t, GUARD_RATIO])
        if bad != 0.0:
            return s + 1, STATUS_NAN
        if worst > settings.max_overlap:
            return s + 1, STATUS_OVERLAP
        if rebuild_due(box, max_d2, settings.skin, settings.cutoff):
            return s + 1, STATUS_REBUILD
    return n_steps, STATUS_DONE


@njit(cache=True)
def _advance_offset(box, dt, lx):
    du = box[BP_SHEAR_VELOCITY] * dt
    if du != 0.0:
        box[BP_STRAIN_OFFSET] += du
        off = box[BP_OFFSET] + du
        if off >= 0.5 * lx:
            off -= lx
        elif off < -0.5 * lx:
            off += lx
        box[BP_OFFSET] = off


@njit(cache=True)
def _read_report(report):
    max_d2 = 0.0
    bad = 0.0
    kinetic = 0.0
    for t in range(report.shape[0]):
        max_d2 = max(max_d2, report[t, REPORT_MAX_DISP2])
        bad = max(bad, report[t, REPORT_NAN])
        kinetic += report[t, REPORT_KINETIC_YY]
    return max_d2, bad, kinetic


@njit(cache=True)
def box_servo(dt, box, grains, guard, kinetic):
    """Constant-pressure Lees-Edwards box: measure sigma_yy and rescale y affinely.

    ``sigma_yy = (sum m v_y^2 - sum_contacts f_y b_y) / V`` (compression positive; f on i from
    j, b = x_j - x_i), then ``d ln Ly / dt = gain (sigma_yy - P)``: positions (and the
    displacement reference) are mapped ``y -> lo + (y - lo) s`` with ``s = 1 + dt d ln Ly/dt``,
    as LAMMPS ``fix deform ... remap x``; velocities are left alone, and the Lees-Edwards
    velocity jump follows ``gammadot Ly``. ``guard``: the chunks' guard records (their virial
    sums [N m]); ``kinetic``: sum m v_y^2 [J]; ``dt`` [s].
    """
    x, x0 = grains.x, grains.x0
    virial = 0.0
    for t in range(guard.shape[0]):
        virial += guard[t, GUARD_VIRIAL_YY]
    ly = box[BP_L + 1]
    volume = box[BP_L] * ly * box[BP_L + 2]
    sigma = (kinetic - virial) / volume
    box[BP_SIGMA_YY] = sigma
    scale = 1.0 + dt * box[BP_SERVO_GAIN] * (sigma - box[BP_SERVO_P])
    lo = box[BP_LO + 1]
    for i in range(x.shape[0]):
        x[i, 1] = lo + (x[i, 1] - lo) * scale
        x0[i, 1] = lo + (x0[i, 1] - lo) * scale
    box[BP_L + 1] = ly * scale
    box[BP_SHEAR_VELOCITY] = box[BP_SHEAR_RATE] * ly * scale
