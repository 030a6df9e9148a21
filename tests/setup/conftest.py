"""Independent checks for the setup tests: brute-force distances (no KDTree), handed out as a
fixture (the suite runs with --import-mode=importlib)."""

from __future__ import annotations

import numpy as np
import pytest


def min_gap(position, radius, lengths, periodic):
    """Smallest surface gap |x_i - x_j| - (r_i + r_j) over all pairs, with minimum-image
    distances in the periodic directions; negative means an overlap."""
    x = np.asarray(position, dtype=np.float64)
    r = np.asarray(radius, dtype=np.float64)
    L = np.asarray(lengths, dtype=np.float64)
    per = np.asarray(periodic, dtype=bool)
    best = np.inf
    for start in range(0, len(x), 256):
        d = x[start:start + 256, None, :] - x[None, :, :]
        d = np.where(per, d - L * np.rint(d / L), d)
        gap = np.sqrt(np.sum(d * d, axis=-1)) - (r[start:start + 256, None] + r[None, :])
        rows = np.arange(start, min(start + 256, len(x)))
        gap[rows - start, rows] = np.inf
        best = min(best, float(gap.min()))
    return best


def hole_radius(probes_xz, disc_xz, disc_r, lengths):
    """For each probe point, the distance to the nearest disc edge (0 inside a disc), periodic."""
    L = np.asarray(lengths, dtype=np.float64)
    d = probes_xz[:, None, :] - disc_xz[None, :, :]
    d -= L * np.rint(d / L)
    edge = np.sqrt(np.sum(d * d, axis=-1)) - disc_r[None, :]
    return np.maximum(edge.min(axis=1), 0.0)


class Checks:
    min_gap = staticmethod(min_gap)
    hole_radius = staticmethod(hole_radius)


@pytest.fixture(scope="session")
def checks():
    return Checks
