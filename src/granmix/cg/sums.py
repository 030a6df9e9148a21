"""Compiled kernel sums: scatter weighted segment sources onto a y-grid or a 3D grid.

Every coarse-grained field is a sum over *sources*, each a segment ``start + s * seg``
(``s`` in [0, 1]) carrying a weight vector ``w``: a particle is a segment of length zero weighted
by (m, V, m v, m v v), a contact a branch weighted by its force-branch tensor, a boundary
interaction a point weighted by its force. One kernel per grid type does all of
them, with the exact line integral of the Lucy kernel (kernels.py), so that particle and contact
fields see exactly the same periodic images.

Periodic images in y (Lees-Edwards) are loops over image numbers k; the image k of a source is
shifted by ``k * Ly`` in y and ``k * xy_offset`` in x, and its weight is ``w0 + k w1 + k^2 w2``
(the velocity of an image is ``v + k * shear_velocity`` in x, which makes the momentum and the
kinetic-stress weights polynomials in k). Pass empty (0, q) arrays for w1, w2 when not needed.
In x and z a 3D grid spans the box, so images are index wraps.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from granmix.cg.kernels import lucy_line_scalar, lucy_marginal_line_scalar


@njit(cache=True)
def _image_range(ymin: float, ymax: float, reach_lo: float, reach_hi: float,
                 period: float) -> tuple[int, int]:
    """Image numbers k whose shifted extent [ymin, ymax] + k * period meets [reach_lo, reach_hi]."""
    if period <= 0.0:
        return 0, 0
    return (int(math.ceil((reach_lo - ymax) / period)),
            int(math.floor((reach_hi - ymin) / period)))


@njit(cache=True)
def scatter_y(start_y: np.ndarray, ext_y: np.ndarray, w0: np.ndarray, w1: np.ndarray,
              w2: np.ndarray, y0: float, dy: float, cutoff: float, period_y: float,
              out: np.ndarray) -> None:
    """Add sum_sources w * int_0^1 m(y_p - start_y - s ext_y) ds to ``out`` (n_points, q).

    Parameters
    ----------
    start_y, ext_y : (M,) [m]
        y of each segment's start and its y-extent (0 for point sources).
    w0, w1, w2 : (M, q)
        Weights; image k gets ``w0 + k w1 + k^2 w2`` (w1, w2 may have 0 rows).
    y0, dy : float [m]
        First grid point and spacing; point p is at ``y0 + p dy``.
    cutoff : float [m]
        Kernel cutoff c.
    period_y : float [m]
        Box length in y if periodic (Lees-Edwards), else 0.
    out : (n_points, q) [weight / m]
        Accumulator (not zeroed). Divide by the box's x-z area for x-z averaged densities.
    """
    n = out.shape[0]
    q = out.shape[1]
    has_images = w1.shape[0] > 0
    y_last = y0 + (n - 1) * dy
    for m in range(start_y.shape[0]):
        a = start_y[m]
        ymin = min(a, a + ext_y[m])
        ymax = max(a, a + ext_y[m])
        k_lo, k_hi = _image_range(ymin, ymax, y0 - cutoff, y_last + cutoff, period_y)
        for k in range(k_lo, k_hi + 1):
            shift = k * period_y
            p_lo = max(int(math.ceil((ymin + shift - cutoff - y0) / dy)), 0)
            p_hi = min(int(math.floor((ymax + shift + cutoff - y0) / dy)), n - 1)
            for p in range(p_lo, p_hi + 1):
                g = lucy_marginal_line_scalar(y0 + p * dy - a - shift, ext_y[m], cutoff)
                if g == 0.0:
                    continue
                if has_images and k != 0:
                    for col in range(q):
                        out[p, col] += g * (w0[m, col] + k * w1[m, col] + k * k * w2[m, col])
                else:
                    for col in range(q):
                        out[p, col] += g * w0[m, col]


@njit(cache=True)
def _axis_range(lo_coord: float, hi_coord: float, grid_lo: float, h: float, n: int,
                wrap: bool) -> tuple[int, int]:
    """Unwrapped index range of cell centres grid_lo + (p + 1/2) h inside [lo_coord, hi_coord]."""
    p_lo = int(math.ceil((lo_coord - grid_lo) / h - 0.5))
    p_hi = int(math.floor((hi_coord - grid_lo) / h - 0.5))
    if not wrap:
        p_lo = max(p_lo, 0)
        p_hi = min(p_hi, n - 1)
    return p_lo, p_hi


@njit(cache=True)
def scatter_3d(start: np.ndarray, seg: np.ndarray, w0: np.ndarray, w1: np.ndarray,
               w2: np.ndarray, lo: np.ndarray, h: np.ndarray, wrap_x: bool, wrap_z: bool,
               cutoff: float, period_y: float, xy_offset: float, out: np.ndarray) -> None:
    """Add sum_sources w * int_0^1 psi(r_p - start - s seg) ds to ``out`` (nx, ny, nz, q).

    Parameters
    ----------
    start, seg : (M, 3) [m]
        Segment starts and vectors (seg = 0 for point sources).
    w0, w1, w2 : (M, q)
        Weights; image k in y gets ``w0 + k w1 + k^2 w2`` (w1, w2 may have 0 rows).
    lo, h : (3,) [m]
        Grid's lower corner and cell sizes; cell centres at ``lo + (p + 1/2) h``.
    wrap_x, wrap_z : bool
        Whether x (z) is periodic; the grid then spans exactly one period.
    cutoff : float [m]
    period_y, xy_offset : float [m]
        Lees-Edwards period in y (0 if not periodic) and the x shift of the image across it.
    out : (nx, ny, nz, q) [weight / m^3]
        Accumulator (not zeroed).
    """
    nx, ny, nz, q = out.shape
    has_images = w1.shape[0] > 0
    c = cutoff
    for m in range(start.shape[0]):
        ax, ay, az = start[m, 0], start[m, 1], start[m, 2]
        bx, by, bz = seg[m, 0], seg[m, 1], seg[m, 2]
        ymin = min(ay, ay + by)
        ymax = max(ay, ay + by)
        k_lo, k_hi = _image_range(ymin, ymax, lo[1] + 0.5 * h[1] - c,
                                  lo[1] + (ny - 0.5) * h[1] + c, period_y)
        for k in range(k_lo, k_hi + 1):
            sx = ax + k * xy_offset
            sy = ay + k * period_y
            ix_lo, ix_hi = _axis_range(min(sx, sx + bx) - c, max(sx, sx + bx) + c,
                                       lo[0], h[0], nx, wrap_x)
            iy_lo, iy_hi = _axis_range(min(sy, sy + by) - c, max(sy, sy + by) + c,
                                       lo[1], h[1], ny, False)
            iz_lo, iz_hi = _axis_range(min(az, az + bz) - c, max(az, az + bz) + c,
                                       lo[2], h[2], nz, wrap_z)
            for ix in range(ix_lo, ix_hi + 1):
                px = lo[0] + (ix + 0.5) * h[0] - sx
                gx = ix % nx
                for iy in range(iy_lo, iy_hi + 1):
                    py = lo[1] + (iy + 0.5) * h[1] - sy
                    for iz in range(iz_lo, iz_hi + 1):
                        pz = lo[2] + (iz + 0.5) * h[2] - az
                        g = lucy_line_scalar(px, py, pz, bx, by, bz, c)
                        if g == 0.0:
                            continue
                        gz = iz % nz
                        if has_images and k != 0:
                            for col in range(q):
                                out[gx, iy, gz, col] += g * (w0[m, col] + k * w1[m, col]
                                                             + k * k * w2[m, col])
                        else:
                            for col in range(q):
                                out[gx, iy, gz, col] += g * w0[m, col]
