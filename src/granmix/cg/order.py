"""Bond-orientational order of the grains: the averaged Steinhardt parameter q6-bar per grain.

Simple shear of one size of spheres next to flat or rough plates can order the bed into
close-packed layers that slide over one another; such a bed is weaker and denser than the
amorphous bulk whose rheology mu(I), phi(I) describe, so a measured point from it is not a
point of that rheology (docs/cells.md#ordering-next-to-the-plates). This module measures the
order, grain by grain, from positions alone.

Definitions (Steinhardt, Nelson & Ronchetti 1983; Lechner & Dellago 2008):

- neighbours of grain i: every grain j (free or frozen) with ``|r_ij| < f (R_i + R_j)``,
  ``f = NEIGHBOUR_FACTOR`` = 1.2 (the first minimum of g(r) of a dense packing lies at
  1.2-1.4 d; a close-packed crystal's second shell at sqrt(2) d stays outside);
- ``q_lm(i) = (1 / N_b(i)) sum_j Y_lm(r_ij / |r_ij|)``;
- ``qbar_lm(i) = (1 / (N_b(i) + 1)) sum_{k in {i} + nb(i)} q_lm(k)``;
- ``qbar_l(i) = sqrt(4 pi / (2 l + 1) sum_m |qbar_lm(i)|^2)``, l = 6.

Reference values of q6 (every grain alike, nearest shell only): fcc 0.5745, hcp 0.4848, simple
cubic 0.3536; for the averaged q6-bar of a perfect lattice the same. An amorphous sheared
packing of one size measures 0.19-0.20 (docs/cells.md#ordering-next-to-the-plates).

Periodic images follow the Frame's box: x and z periodic, y periodic in a Lees-Edwards box with
the image at ``y + Ly`` shifted by ``xy_offset`` in x (granmix.core.frame).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree
from scipy.special import sph_harm_y

NEIGHBOUR_FACTOR = 1.2  # [-] neighbours closer than this times the sum of the radii
ORDER_L = 6


def _wrap(x, length):
    """x in [0, length): a tiny negative x modulo length rounds to length itself."""
    x = np.mod(x, length)
    return np.where(x >= length, 0.0, x)


def bonds(frame, neighbour_factor: float = NEIGHBOUR_FACTOR):
    """Every neighbour pair of a frame once: ``(i, j, r_ij)`` with ``r_ij = x_j - x_i`` [m]
    through the periodic (and Lees-Edwards) images, ``|r_ij| < f (R_i + R_j)``."""
    box, part = frame.box, frame.particles
    lo, hi = np.asarray(box.lo, float), np.asarray(box.hi, float)
    L = hi - lo
    periodic = np.asarray(box.periodic, bool)
    radius = np.asarray(part.radius, float)
    n = len(radius)
    reach = neighbour_factor * 2.0 * float(radius.max(initial=0.0))
    p = np.asarray(part.position, float) - lo
    for a in (0, 2):
        if periodic[a]:
            p[:, a] = _wrap(p[:, a], L[a])
    owner = np.arange(n)
    if periodic[1]:
        # The grains within reach of the bottom face, copied once above the top face (their
        # image at y + Ly, shifted by the offset in x): every bond across the y boundary is then
        # one pair of a grain near the top with such a copy, found once.
        near = np.flatnonzero(p[:, 1] < reach)
        ghost = p[near].copy()
        ghost[:, 1] += L[1]
        ghost[:, 0] += float(box.xy_offset)
        if periodic[0]:
            ghost[:, 0] = _wrap(ghost[:, 0], L[0])
        p = np.vstack([p, ghost])
        owner = np.concatenate([owner, near])
    # y is never wrapped here: shift it to positive values inside a box too tall to wrap.
    p[:, 1] += reach - p[:, 1].min(initial=0.0)
    size = np.where(periodic, L, 0.0)
    size[1] = p[:, 1].max(initial=0.0) + 2.0 * reach
    for a in (0, 2):
        if not periodic[a]:
            p[:, a] += reach - p[:, a].min(initial=0.0)
            size[a] = p[:, a].max(initial=0.0) + 2.0 * reach
    pairs = cKDTree(p, boxsize=size).query_pairs(reach, output_type="ndarray")
    a, b = pairs[:, 0], pairs[:, 1]
    keep = a < n  # a < b: a pair of two copies (the same bond seen twice, or none) is dropped
    a, b = a[keep], b[keep]
    d = p[b] - p[a]
    for ax in (0, 2):
        if periodic[ax]:
            d[:, ax] -= L[ax] * np.round(d[:, ax] / L[ax])
    i, j = owner[a], owner[b]
    close = (np.einsum("ij,ij->i", d, d) < (neighbour_factor * (radius[i] + radius[j])) ** 2)
    close &= i != j
    return i[close], j[close], d[close]


def averaged_q6(frame, neighbour_factor: float = NEIGHBOUR_FACTOR) -> np.ndarray:
    """q6-bar of every grain of a frame (module docstring); NaN for a grain with no neighbour.
    (N,) [-]."""
    n = len(frame.particles.radius)
    i, j, d = bonds(frame, neighbour_factor)
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    theta = np.arccos(np.clip(d[:, 2] / r, -1.0, 1.0))
    phi = np.arctan2(d[:, 1], d[:, 0])
    count = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    m_values = range(-ORDER_L, ORDER_L + 1)
    # Y_lm(-r) = (-1)^l Y_lm(r): with l even the bond adds the same harmonic to both grains.
    q = np.empty((n, len(m_values)), complex)
    for col, m in enumerate(m_values):
        y = sph_harm_y(ORDER_L, m, theta, phi)
        q[:, col] = (np.bincount(i, y.real, n) + np.bincount(j, y.real, n)
                     + 1j * (np.bincount(i, y.imag, n) + np.bincount(j, y.imag, n)))
    with np.errstate(invalid="ignore", divide="ignore"):
        q /= count[:, None]
    q[count == 0] = 0.0
    qbar = q.copy()
    for col in range(q.shape[1]):
        re, im = q[:, col].real, q[:, col].imag
        qbar[:, col] += (np.bincount(i, re[j], n) + np.bincount(j, re[i], n)
                         + 1j * (np.bincount(i, im[j], n) + np.bincount(j, im[i], n)))
    qbar /= (count + 1)[:, None]
    value = np.sqrt(4.0 * np.pi / (2 * ORDER_L + 1) * np.sum(np.abs(qbar) ** 2, axis=1))
    return np.where(count > 0, value, np.nan)
