"""The Lucy coarse-graining kernel, its exact x-z marginal and its exact line integrals.

docs/coarse-graining.md#lucy-kernel (after Lucy 1977, Weinhart et al. 2013, MercuryCG): with
cutoff ``c`` and ``a = |r| / c``,

    psi(r) = 105 / (16 pi c^3) * (1 - 6 a^2 + 8 a^3 - 3 a^4)   for a < 1, else 0,

which integrates to 1 over space. Derived here in closed form (and tested):

- x-z marginal (planar profiles): ``m(y) = int int psi dx dz = 2 pi int_|y|^c psi(r) r dr``
  ``= 105 / (80 c) * (1 - 5 b^2 + 15 b^4 - 16 b^5 + 5 b^6)`` with ``b = |y| / c``;
- its cumulative integral
  ``K(y) = 1/2 + sign(y) * 105/80 (b - 5/3 b^3 + 3 b^5 - 8/3 b^6 + 5/7 b^7)``,
  so the line integral of the marginal along a branch of y-extent ``l`` is
  ``int_0^1 m(u - s l) ds = (K(u) - K(u - l)) / l``;
- the 3D line integral ``int_0^1 psi(|p - s b|) ds`` along a branch vector b: with ``t`` the
  distance along the line from the foot of the perpendicular and ``h`` the distance from the line,
  ``|p - s b|^2 = t^2 + h^2`` and every term is a polynomial in t except
  ``int (t^2 + h^2)^(3/2) dt = t (2 t^2 + 5 h^2) sqrt(t^2 + h^2) / 8 + 3 h^4 / 8 asinh(t / h)``.

The kernel's standard deviation along one axis is ``c / sqrt(12)`` (``int y^2 m(y) dy = c^2 / 12``);
datasets state the cutoff and this standard deviation, never a bare "width".

Branches shorter than ``SHORT_BRANCH * c`` use the midpoint value (error ~ (l/c)^2 / 24 < 1e-11
relative), because the closed forms divide a difference by the branch length.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

LUCY_NORM_3D = 105.0 / (16.0 * math.pi)  # times 1 / c^3
LUCY_NORM_1D = 105.0 / 80.0  # marginal prefactor, times 1 / c
SHORT_BRANCH = 1e-5  # below this length / c, line integrals use the midpoint value
KERNEL_NAMES = ("lucy",)


def kernel_std(cutoff: float) -> float:
    """Standard deviation of the Lucy kernel along one axis [m]: ``c / sqrt(12)``."""
    return float(cutoff) / math.sqrt(12.0)


@njit(cache=True)
def lucy_psi_scalar(r: float, c: float) -> float:
    """Lucy kernel psi(r) [1/m^3] at distance r [m] for cutoff c [m]."""
    a = r / c
    if a >= 1.0:
        return 0.0
    a2 = a * a
    return LUCY_NORM_3D / (c * c * c) * (1.0 - 6.0 * a2 + 8.0 * a2 * a - 3.0 * a2 * a2)


@njit(cache=True)
def lucy_marginal_scalar(y: float, c: float) -> float:
    """Exact x-z marginal m(y) = int int psi dx dz of the Lucy kernel [1/m]."""
    b = abs(y) / c
    if b >= 1.0:
        return 0.0
    b2 = b * b
    b4 = b2 * b2
    return LUCY_NORM_1D / c * (1.0 - 5.0 * b2 + 15.0 * b4 - 16.0 * b4 * b + 5.0 * b4 * b2)


@njit(cache=True)
def lucy_marginal_cdf_scalar(y: float, c: float) -> float:
    """Cumulative marginal K(y) = int_{-inf}^y m(u) du (dimensionless, 0 to 1)."""
    b = min(abs(y) / c, 1.0)
    b2 = b * b
    half = LUCY_NORM_1D * b * (1.0 - 5.0 / 3.0 * b2 + 3.0 * b2 * b2 - 8.0 / 3.0 * b2 * b2 * b
                               + 5.0 / 7.0 * b2 * b2 * b2)
    return 0.5 + half if y >= 0.0 else 0.5 - half


@njit(cache=True)
def lucy_marginal_line_scalar(u: float, l: float, c: float) -> float:
    """int_0^1 m(u - s l) ds [1/m]: the marginal averaged over a branch of y-extent l [m].

    ``u`` is the field point's y minus the branch start's y [m].
    """
    if abs(l) < SHORT_BRANCH * c:
        return lucy_marginal_scalar(u - 0.5 * l, c)
    return (lucy_marginal_cdf_scalar(u, c) - lucy_marginal_cdf_scalar(u - l, c)) / l


@njit(cache=True)
def _lucy_line_antiderivative(t: float, h: float, c: float) -> float:
    """F(t) = int (c^3 psi / norm)(sqrt(t^2 + h^2)) dt, the polynomial part of the kernel."""
    t2 = t * t
    h2 = h * h
    rho = math.sqrt(t2 + h2)
    cube = t * (2.0 * t2 + 5.0 * h2) * rho / 8.0
    if h > 0.0:
        cube += 3.0 * h2 * h2 / 8.0 * math.asinh(t / h)
    c2 = c * c
    return (t
            - 6.0 * (t2 * t / 3.0 + h2 * t) / c2
            + 8.0 * cube / (c2 * c)
            - 3.0 * (t2 * t2 * t / 5.0 + 2.0 * h2 * t2 * t / 3.0 + h2 * h2 * t) / (c2 * c2))


@njit(cache=True)
def lucy_line_scalar(px: float, py: float, pz: float, bx: float, by: float, bz: float,
                     c: float) -> float:
    """Exact int_0^1 psi(|p - s b|) ds [1/m^3] (closed form, see the module docstring).

    ``p`` is the field point minus the branch start [m], ``b`` the branch vector [m].
    """
    l2 = bx * bx + by * by + bz * bz
    length = math.sqrt(l2)
    if length < SHORT_BRANCH * c:
        hx = px - 0.5 * bx
        hy = py - 0.5 * by
        hz = pz - 0.5 * bz
        return lucy_psi_scalar(math.sqrt(hx * hx + hy * hy + hz * hz), c)
    pb = (px * bx + py * by + pz * bz) / length  # projection of p on the branch direction
    h2 = px * px + py * py + pz * pz - pb * pb
    if h2 < 0.0:
        h2 = 0.0
    c2 = c * c
    if h2 >= c2:
        return 0.0
    tc = math.sqrt(c2 - h2)
    # along the line, the branch runs from t = -pb (s = 0) to t = length - pb (s = 1)
    t1 = max(-pb, -tc)
    t2 = min(length - pb, tc)
    if t2 <= t1:
        return 0.0
    h = math.sqrt(h2)
    diff = _lucy_line_antiderivative(t2, h, c) - _lucy_line_antiderivative(t1, h, c)
    return LUCY_NORM_3D / (c2 * c) * diff / length


@njit(cache=True)
def _map1(fn_code: int, x: np.ndarray, c: float) -> np.ndarray:
    out = np.empty(x.size)
    flat = x.ravel()
    for k in range(flat.size):
        if fn_code == 0:
            out[k] = lucy_psi_scalar(flat[k], c)
        elif fn_code == 1:
            out[k] = lucy_marginal_scalar(flat[k], c)
        else:
            out[k] = lucy_marginal_cdf_scalar(flat[k], c)
    return out


def lucy_psi(r, cutoff: float) -> np.ndarray:
    """Lucy kernel psi(|r|) [1/m^3] for an array of distances r [m]."""
    r = np.asarray(r, dtype=np.float64)
    return _map1(0, np.ascontiguousarray(r), float(cutoff)).reshape(r.shape)


def lucy_marginal(y, cutoff: float) -> np.ndarray:
    """Exact x-z marginal of the Lucy kernel [1/m] for an array of y offsets [m]."""
    y = np.asarray(y, dtype=np.float64)
    return _map1(1, np.ascontiguousarray(y), float(cutoff)).reshape(y.shape)


def lucy_marginal_cdf(y, cutoff: float) -> np.ndarray:
    """Cumulative x-z marginal K(y) of the Lucy kernel (dimensionless) for an array of y [m]."""
    y = np.asarray(y, dtype=np.float64)
    return _map1(2, np.ascontiguousarray(y), float(cutoff)).reshape(y.shape)


def lucy_line(p, b, cutoff: float) -> np.ndarray:
    """Exact line integral int_0^1 psi(|p - s b|) ds [1/m^3] for arrays p, b of shape (..., 3)."""
    p, b = np.broadcast_arrays(np.asarray(p, np.float64), np.asarray(b, np.float64))
    pf = p.reshape(-1, 3)
    bf = b.reshape(-1, 3)
    out = np.array([lucy_line_scalar(*pf[k], *bf[k], float(cutoff)) for k in range(len(pf))])
    return out.reshape(p.shape[:-1])


def lucy_marginal_line(u, l, cutoff: float) -> np.ndarray:
    """Line integral of the marginal, int_0^1 m(u - s l) ds [1/m], for arrays u, l [m]."""
    u, l = np.broadcast_arrays(np.asarray(u, np.float64), np.asarray(l, np.float64))
    out = np.array([lucy_marginal_line_scalar(a, b, float(cutoff))
                    for a, b in zip(u.ravel(), l.ravel(), strict=True)])
    return out.reshape(u.shape)
