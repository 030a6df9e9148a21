"""How many grains of each phase: integer counts that reproduce a mixture's volume fractions.

Counts are allocated, not drawn: the exact (real) count of each phase is rounded by the largest
remainder method, so the solid volume of phase i differs from the requested eps_i V_s by less
than one grain of that phase (a random draw would add a sampling error of order
sqrt(n_i) grains). The randomness of a packing is in the positions.
"""

from __future__ import annotations

import numpy as np

from granmix.core.errors import InputError
from granmix.materials import Mixture


def largest_remainder(exact: np.ndarray, total: int) -> np.ndarray:
    """Round non-negative reals ``exact`` to integers summing to ``total`` (Hamilton's method)."""
    exact = np.asarray(exact, dtype=np.float64)
    counts = np.floor(exact).astype(np.int64)
    short = int(total) - int(counts.sum())
    if short > 0:
        # stable sort: ties go to the earlier phase, so the result is deterministic
        order = np.argsort(-(exact - counts), kind="stable")
        counts[order[:short]] += 1
    elif short < 0:
        order = np.argsort(exact - counts, kind="stable")
        for k in order:
            if short == 0:
                break
            if counts[k] > 0:
                counts[k] -= 1
                short += 1
    return counts


def counts_for_number(mixture: Mixture, n_particles: int) -> np.ndarray:
    """Counts per phase summing to ``n_particles``, in the mixture's number fractions."""
    if isinstance(n_particles, bool) or int(n_particles) != n_particles or n_particles < 1:
        raise InputError("n_particles", n_particles, "an integer >= 1")
    n = int(n_particles)
    return largest_remainder(n * mixture.number_fractions, n)


def counts_for_volume(mixture: Mixture, solid_volume: float) -> np.ndarray:
    """Counts per phase whose grain volume is ``solid_volume`` [m^3] split as eps_i.

    The exact count of phase i is eps_i V_s / v_i (v_i = pi d_i^3 / 6); the total is the rounded
    sum of the exact counts (at least 1).
    """
    if not np.isfinite(solid_volume) or solid_volume <= 0:
        raise InputError("solid_volume", solid_volume, "a finite number > 0 m^3")
    grain_volume = np.pi * mixture.diameters**3 / 6.0
    exact = mixture.volume_fractions * solid_volume / grain_volume
    return largest_remainder(exact, max(1, int(np.rint(exact.sum()))))


def grains_from_counts(mixture: Mixture, counts: np.ndarray):
    """Per-grain arrays for the given counts, largest grains first.

    Returns
    -------
    phase : int32 (N,), radius : (N,) [m], mass : (N,) [kg]
    """
    counts = np.asarray(counts, dtype=np.int64)
    order = np.argsort(-mixture.diameters, kind="stable")
    phase = np.repeat(order.astype(np.int32), counts[order])
    radius = 0.5 * mixture.diameters[phase]
    density = np.array([p.density for p in mixture.phases])[phase]
    mass = density * (np.pi / 6.0) * (2.0 * radius) ** 3
    return phase, radius, mass


def phase_volume_fractions(mixture: Mixture, phase: np.ndarray) -> np.ndarray:
    """Volume fractions of each phase among the given grains (for checks and reports)."""
    v = np.bincount(np.asarray(phase), weights=mixture.diameters[np.asarray(phase)] ** 3,
                    minlength=mixture.n_phases)
    return v / v.sum()
