"""A frame as the weighted segment sources the kernel sums scatter (docs/coarse-graining.md).

Columns of the particle weights (``PARTICLE_COLUMNS``): mass m [kg], volume V [m^3], momentum
m v (3) [kg m/s], m v v (9, row-major) [kg m^2/s^2]. Frozen (wall) particles are left out.

Contacts (each pair once, force f on i from j, branch b = x_j - x_i with images resolved):

- flowing-flowing: the segment from x_i along b, weight ``-f (x) b`` (row = force component,
  column = branch component), so that compression is positive: ``sigma^c = sum f_ij (x) (x_i - x_j)
  int psi``;
- flowing-frozen: the segment from the contact point p to the flowing particle's centre x_f,
  weight ``F (x) (x_f - p)`` with F the force on the flowing particle, and a point source at p with
  weight F: the boundary interaction force density ``sum F psi(r - p)`` [N/m^3]
  (Weinhart et al. 2012);
- frozen-frozen: left out.

The weights are duck-typed on the frame's attributes (``particles``, ``contacts``, ``box``).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

PARTICLE_COLUMNS = ("mass", "volume", "jx", "jy", "jz",
                    "mvxvx", "mvxvy", "mvxvz", "mvyvx", "mvyvy", "mvyvz", "mvzvx", "mvzvy", "mvzvz")


class Sources(NamedTuple):
    """Segments ``start + s seg`` (s in [0, 1]) with image-polynomial weights w0 + k w1 + k^2 w2."""

    start: np.ndarray  # (M, 3) [m]
    seg: np.ndarray  # (M, 3) [m]
    w0: np.ndarray  # (M, q)
    w1: np.ndarray  # (M, q) or (0, q)
    w2: np.ndarray  # (M, q) or (0, q)


def _empty_terms(q: int) -> np.ndarray:
    return np.zeros((0, q))


def particle_sources(frame) -> Sources:
    """Point sources of the flowing particles, weights as ``PARTICLE_COLUMNS``.

    On a Lees-Edwards box the image k of a particle moves with ``v + k U e_x``
    (U = ``box.shear_velocity``), which gives the w1 and w2 terms.
    """
    p = frame.particles
    flowing = ~np.asarray(p.frozen)
    m = np.asarray(p.mass)[flowing]
    v = np.asarray(p.velocity)[flowing]
    pos = np.ascontiguousarray(np.asarray(p.position)[flowing])
    n = len(m)
    w0 = np.empty((n, len(PARTICLE_COLUMNS)))
    w0[:, 0] = m
    w0[:, 1] = np.asarray(p.volume)[flowing]
    w0[:, 2:5] = m[:, None] * v
    w0[:, 5:14] = (m[:, None, None] * v[:, :, None] * v[:, None, :]).reshape(n, 9)
    box = frame.box
    shear_u = float(box.shear_velocity) if box.periodic[1] else 0.0
    if shear_u != 0.0:
        w1 = np.zeros_like(w0)
        w2 = np.zeros_like(w0)
        w1[:, 2] = m * shear_u
        mvv1 = np.zeros((n, 3, 3))
        mvv1[:, 0, :] += m[:, None] * shear_u * v
        mvv1[:, :, 0] += m[:, None] * shear_u * v
        w1[:, 5:14] = mvv1.reshape(n, 9)
        w2[:, 5] = m * shear_u**2
    else:
        w1 = w2 = _empty_terms(w0.shape[1])
    return Sources(pos, np.zeros_like(pos), w0, w1, w2)


def contact_points(frame) -> np.ndarray:
    """Contact points on the branch next to x_i: ``x_i + alpha b`` (M, 3) [m].

    alpha is the stored point's position along the branch, after bringing the point to the
    image next to x_i: an engine may store it next to another periodic image of i (granmix's
    engine computes it before wrapping the positions it writes), which would move a contact's
    arm by a box length. On the branch, the arms of the two grains add up to the branch.
    """
    c = frame.contacts
    box = frame.box
    x_i = np.asarray(frame.particles.position)[np.asarray(c.i)]
    b = np.asarray(c.branch)
    rel = np.asarray(c.point) - x_i
    L = np.asarray(box.lengths)
    if box.periodic[1]:  # Lees-Edwards: the y image is shifted by xy_offset in x
        k = np.round(rel[:, 1] / L[1])
        rel[:, 1] -= k * L[1]
        rel[:, 0] -= k * float(box.xy_offset)
    for axis in (0, 2):
        if box.periodic[axis]:
            rel[:, axis] -= L[axis] * np.round(rel[:, axis] / L[axis])
    b2 = np.sum(b * b, axis=1)
    alpha = np.where(b2 > 0, np.sum(rel * b, axis=1) / np.where(b2 > 0, b2, 1.0), 0.5)
    return x_i + np.clip(alpha, 0.0, 1.0)[:, None] * b


def contact_sources(frame) -> tuple[Sources, Sources]:
    """Contact-stress segments (weights: 9 tensor components) and boundary force points (3).

    Returns
    -------
    stress : Sources
        Weight ``W`` with ``sigma^c = sum W int psi``, row-major ``W[a, b]`` [N m].
    boundary : Sources
        Point sources at the flowing-frozen contact points, weight the force on the flowing
        particle [N].
    """
    c = frame.contacts
    frozen = np.asarray(frame.particles.frozen)
    pos = np.asarray(frame.particles.position)
    i = np.asarray(c.i)
    j = np.asarray(c.j)
    f = np.asarray(c.force)
    b = np.asarray(c.branch)
    point = contact_points(frame)
    fi, fj = frozen[i], frozen[j]
    both = ~fi & ~fj
    # wall contacts: the flowing particle's centre in the image next to the contact point
    i_flows = ~fi & fj
    j_flows = fi & ~fj
    wall = i_flows | j_flows
    xi = pos[i]
    x_flow = np.where(i_flows[:, None], xi, xi + b)[wall]
    f_flow = np.where(i_flows[:, None], f, -f)[wall]
    p_wall = point[wall]
    arm = x_flow - p_wall
    start = np.concatenate([xi[both], p_wall])
    seg = np.concatenate([b[both], arm])
    weight = np.concatenate([-f[both][:, :, None] * b[both][:, None, :],
                             f_flow[:, :, None] * arm[:, None, :]]).reshape(-1, 9)
    stress = Sources(np.ascontiguousarray(start), np.ascontiguousarray(seg), weight,
                     _empty_terms(9), _empty_terms(9))
    boundary = Sources(np.ascontiguousarray(p_wall), np.zeros_like(p_wall),
                       np.ascontiguousarray(f_flow), _empty_terms(3), _empty_terms(3))
    return stress, boundary
