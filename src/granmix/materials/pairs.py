"""Per-phase-pair tables for the contact law (docs/contact-law.md#per-pair-tables).

A wall (frozen) particle has infinite mass, so against it the effective mass m* is the flowing
grain's mass. Tables are symmetric ``(n_phases, n_phases)`` float64 arrays, ready to hand to
compiled kernels.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from granmix.core.errors import InputError
from granmix.materials.mixture import Mixture
from granmix.materials.phase import check_range

FrictionRule = Literal["mean", "min", "geometric"]


def effective_mass(m_i: float, m_j: float) -> float:
    """m* = m_i m_j / (m_i + m_j) [kg]; an infinite mass (wall) gives m* = the other mass."""
    if math.isinf(m_i):
        return m_j
    if math.isinf(m_j):
        return m_i
    return m_i * m_j / (m_i + m_j)


def pair_friction(mu_i: float, mu_j: float, rule: FrictionRule = "mean") -> float:
    """Pair friction mu_ij from the two phases' mu_p by the chosen rule [-]."""
    if rule == "mean":
        return 0.5 * (mu_i + mu_j)
    if rule == "min":
        return min(mu_i, mu_j)
    if rule == "geometric":
        return math.sqrt(mu_i * mu_j)
    raise InputError("friction_rule", rule, "'mean', 'min' or 'geometric'")


def damping_ratio(e: float) -> float:
    """beta(e) = |ln e| / sqrt(pi^2 + ln^2 e) [-], so that eta_n = 2 beta sqrt(m* k_n).

    This is the MFIX-DEM relation between the normal restitution e and the dashpot of the linear
    spring-dashpot (docs/contact-law.md#damping); e = 1 gives 0, e -> 0 gives 1 (critical damping).
    """
    e = check_range("restitution", e, 0.0, 1.0, lo_open=True)
    le = math.log(e)
    return abs(le) / math.sqrt(math.pi**2 + le * le)


@dataclass(frozen=True)
class PairTables:
    """Symmetric per-phase-pair properties of a mixture.

    Attributes
    ----------
    effective_mass : (n, n) [kg]   m* between grains of phases a and b
    wall_effective_mass : (n,) [kg] m* against a frozen wall particle (= the grain's mass)
    friction : (n, n) [-]          mu_ab
    restitution : (n, n) [-]       e_ab
    damping_ratio : (n, n) [-]     beta(e_ab)
    """

    effective_mass: np.ndarray
    wall_effective_mass: np.ndarray
    friction: np.ndarray
    restitution: np.ndarray
    damping_ratio: np.ndarray


def pair_tables(mixture: Mixture, *, friction_rule: FrictionRule = "mean",
                restitution: float | Mapping[tuple[int, int], float] | None = None
                ) -> PairTables:
    """Build the pair tables of ``mixture``.

    Parameters
    ----------
    friction_rule : 'mean' (default), 'min' or 'geometric'
    restitution : None (default: pair (a, b) gets the mean of the two phases' e; every phase
        defaults to 0.6 so every pair is 0.6 as in the paper), a float for every pair, or a
        mapping ``{(a, b): e}`` overriding individual pairs (symmetric).
    """
    ph = mixture.phases
    n = len(ph)
    m = np.array([p.mass for p in ph])
    mstar = np.empty((n, n))
    mu = np.empty((n, n))
    e = np.empty((n, n))
    for a in range(n):
        for b in range(n):
            mstar[a, b] = effective_mass(m[a], m[b])
            mu[a, b] = pair_friction(ph[a].friction, ph[b].friction, friction_rule)
            e[a, b] = 0.5 * (ph[a].restitution + ph[b].restitution)
    if isinstance(restitution, Mapping):
        for (a, b), val in restitution.items():
            if not (0 <= a < n and 0 <= b < n):
                raise InputError("restitution pair", (a, b), f"phase indices in [0, {n - 1}]")
            v = check_range(f"restitution[{a},{b}]", val, 0.0, 1.0, lo_open=True)
            e[a, b] = e[b, a] = v
    elif restitution is not None:
        e[:] = check_range("restitution", restitution, 0.0, 1.0, lo_open=True)
    beta = np.vectorize(damping_ratio)(e)
    return PairTables(mstar, m.copy(), mu, e, beta)
