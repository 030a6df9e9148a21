"""When the Verlet list must be rebuilt: displacements measured against a reference shear flow.

The classic test (LAMMPS ``neigh_modify check yes``) rebuilds when ``2 max|x - x0| > skin``. In a
sheared cell most of each grain's displacement is the mean flow, which moves neighbours
together: at the paper's top-plate speeds the plate alone crosses half the skin in ~80 steps. So
displacements are measured against a reference flow ``u = (U0 + rate (y - Y), 0, 0)`` fixed at
the build: ``d_i = x_i - x0_i - tau u(y0_i)``, tau the time since the build. For any pair, the
separation is then ``s = A s0 + d_j - d_i`` with ``A = I + rate tau e_x e_y^T`` (the images of a
Lees-Edwards box move with A too, up to the part of the offset change the reference does not
explain). A pair outside the list at the build has ``|s0| >= R_i + R_j + skin``, and A shrinks no
vector by more than a factor ``1 - |rate tau| / 2`` (its smallest singular value), so no such pair
can touch while

    2 max|d| + |rate tau| / 2 (2 R_max + skin) + |dS - int rate Ly dt| + |dLy| <= skin,

``dS`` the Lees-Edwards offset change and ``dLy`` the box-servo height change since the build.
With ``rate = 0`` and ``U0 = 0`` this is the classic test. Any reference is safe; a good one only
makes builds rarer. The line fitted through the grains' velocities at the build is used (the
plates' imposed speeds are a poor reference where the shear localises under a plate); each
grain's reference velocity ``u(y0_i)`` is stored beside its build position (``x0[:, 3]``), one
load per grain and step (computing it in the integrator cost ~8 us per step at 2 threads).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granmix.engine.boundary import (
    BP_L,
    BP_LY_AT_BUILD,
    BP_REF_OFFSET,
    BP_REF_RATE,
    BP_REF_TIME,
    BP_SERVO_ON,
    BP_STRAIN_AT_BUILD,
    BP_STRAIN_OFFSET,
    BP_Y_PERIODIC,
)


@njit(cache=True)
def advance_reference(box, dt):
    """One step of the reference flow's clock (before the drift it is compared with); with a
    periodic y, the offset the reference gives the images one period up (which the box's own
    offset, zero unless Lees-Edwards, must match)."""
    box[BP_REF_TIME] += dt
    if box[BP_Y_PERIODIC] != 0.0:
        box[BP_REF_OFFSET] += dt * box[BP_REF_RATE] * box[BP_L + 1]


@njit(cache=True)
def rebuild_due(box, max_d2, skin, cutoff):
    """The criterion of the module docstring; ``cutoff = 2 R_max + skin`` [m]."""
    strain = abs(box[BP_REF_RATE] * box[BP_REF_TIME])
    offset_left = abs(box[BP_STRAIN_OFFSET] - box[BP_STRAIN_AT_BUILD] - box[BP_REF_OFFSET])
    height = 0.0
    if box[BP_SERVO_ON] != 0.0:  # affine y rescaling moves image pairs apart by up to |dLy|
        height = abs(box[BP_L + 1] - box[BP_LY_AT_BUILD])
    return 2.0 * math.sqrt(max_d2) + 0.5 * strain * cutoff + offset_left + height > skin


def reference_flow(y: np.ndarray, vx: np.ndarray) -> tuple[float, float, float]:
    """(U0 [m/s], rate [1/s], Y [m]) of the reference flow for the next list: the least-squares
    line ``v_x = U0 + rate (y - Y)`` through the grains' current velocities (Y their mean
    height), so whatever profile the flow has (linear, localised, with wall slip) the mean
    shear is taken out; (0, 0, 0) for fewer than two grains or no spread in y."""
    if len(y) < 2:
        return 0.0, 0.0, 0.0
    y_mean = float(np.mean(y))
    dy = y - y_mean
    var = float(np.dot(dy, dy))
    if not var > 0.0:
        return 0.0, 0.0, 0.0
    rate = float(np.dot(dy, vx)) / var
    u0 = float(np.mean(vx))
    if not (np.isfinite(rate) and np.isfinite(u0)):
        return 0.0, 0.0, 0.0
    return u0, rate, y_mean


def set_reference(box: np.ndarray, rate: float) -> None:
    """Start the reference clock at a build with the reference shear ``rate`` [1/s]."""
    box[BP_REF_RATE] = rate
    box[BP_REF_TIME] = 0.0
    box[BP_REF_OFFSET] = 0.0
