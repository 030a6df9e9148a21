"""Loose random packings without overlaps, by random sequential insertion (RSA).

Grains are inserted largest first (large grains find room only while the region is empty) at
uniformly random positions; a candidate overlapping a placed grain or an earlier candidate of its
batch is dropped. Periodic directions use minimum-image distances (``scipy.spatial.KDTree`` with
``boxsize``, 0 marking a non-periodic direction); in a non-periodic direction the grains lie
wholly inside the region (its faces are walls). Candidates are tried in batches so each step is
vectorised; the batch grows as the acceptance rate falls.

RSA of monodisperse spheres jams at a solid fraction of about 0.38 (Torquato, Uche & Stillinger,
Phys. Rev. E 74, 061308, 2006), and slows down well before; insertion is therefore limited to
:data:`MAX_INSERTION_SOLID_FRACTION` = 0.35. Denser states come from compaction in the engine.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import KDTree

from granmix.core.errors import GranmixError, InputError
from granmix.core.frame import Box
from granmix.materials import Mixture
from granmix.setup.rng import as_generator
from granmix.setup.sizes import (
    counts_for_number,
    counts_for_volume,
    grains_from_counts,
    phase_volume_fractions,
)

MAX_INSERTION_SOLID_FRACTION = 0.35
CLOSE_PACKING = np.pi / np.sqrt(18.0)  # 0.7405, densest packing of equal spheres (Kepler)
# Give up after this many candidates per grain of a size class: ~3 s for 1300 grains; enough to
# reach 0.35 in a periodic box (and 0.34 between walls, whose excluded layers lower the limit).
MAX_CANDIDATES_PER_GRAIN = 2000
_MAX_BATCH = 20_000


class InsertionError(GranmixError, RuntimeError):
    """Random insertion stalled before every grain found a place (region too full)."""


@dataclass(frozen=True)
class Packing:
    """Grains placed in a region.

    Attributes
    ----------
    position : (N, 3) [m]   centres, inside [lo, hi) (wrapped in periodic directions)
    radius : (N,) [m]
    mass : (N,) [kg]
    phase : int32 (N,)      phase index into the mixture; grains sorted by decreasing size
    lo, hi : (3,) [m]       the region
    periodic : tuple of 3 bool
    """

    position: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    phase: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    periodic: tuple[bool, bool, bool]

    def __len__(self) -> int:
        return len(self.radius)

    @property
    def solid_fraction(self) -> float:
        """Grain volume / region volume [-]."""
        return float((4.0 / 3.0) * np.pi * np.sum(self.radius**3) / np.prod(self.hi - self.lo))

    def volume_fractions(self, mixture: Mixture) -> np.ndarray:
        """Volume fraction of each phase among the grains [-]."""
        return phase_volume_fractions(mixture, self.phase)


def _region(region, periodic):
    if isinstance(region, Box):
        return region.lo.copy(), region.hi.copy(), region.periodic if periodic is None \
            else tuple(bool(p) for p in periodic)
    arr = np.asarray(region, dtype=np.float64)
    if arr.shape == (3,):
        lo, hi = np.zeros(3), arr.copy()
    elif arr.shape == (2, 3):
        lo, hi = arr[0].copy(), arr[1].copy()
    else:
        raise InputError("region", region, "(Lx, Ly, Lz) [m], ((lo), (hi)) or a core.Box")
    if not np.all(np.isfinite(arr)) or np.any(hi <= lo):
        raise InputError("region", region, "finite edge lengths > 0 m")
    per = (True, False, True) if periodic is None else tuple(bool(p) for p in periodic)
    return lo, hi, per


def check_solid_fraction(field: str, value: float, limit: float = MAX_INSERTION_SOLID_FRACTION):
    """Refuse a solid fraction that random insertion cannot reach (or no packing can)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(field, value, f"a number in (0, {limit:g}]") from None
    if not np.isfinite(v) or v <= 0:
        raise InputError(field, value, f"a number in (0, {limit:g}]")
    if v > CLOSE_PACKING:
        raise InputError(field, value, f"(0, {limit:g}]: above {CLOSE_PACKING:.4f} (close packing "
                                       "of spheres) no packing exists")
    if v > limit:
        raise InputError(field, value, f"(0, {limit:g}] for random insertion (RSA jams near 0.38)"
                                       "; insert loosely and let the engine compact under P")
    return v


def insert_spheres(radius: np.ndarray, lo, hi, periodic, rng: np.random.Generator,
                   max_candidates_per_grain: int = MAX_CANDIDATES_PER_GRAIN) -> np.ndarray:
    """Positions (N, 3) [m] for spheres of the given radii, in the given order, no overlaps.

    Raises
    ------
    InsertionError
        Insertion stalled: ``max_candidates_per_grain`` times the number of grains of a size
        were tried and some still found no place.
    """
    radius = np.asarray(radius, dtype=np.float64)
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    length = hi - lo
    per = np.asarray(periodic, dtype=bool)
    boxsize = np.where(per, length, 0.0)
    placed = np.empty((len(radius), 3))
    n_placed = 0
    # inside the region in a walled direction; anywhere in a periodic one
    for r_value in np.unique(radius)[::-1]:
        idx = np.flatnonzero(radius == r_value)
        low = np.where(per, 0.0, r_value)
        high = np.where(per, length, length - r_value)
        if np.any(high <= low):
            raise InputError("region", length.tolist(), f"edges longer than a grain "
                                                        f"(diameter {2 * r_value:g} m)")
        need, tried, rate = len(idx), 0, 1.0
        while need > 0:
            batch = int(min(_MAX_BATCH, max(64, 2 * need / max(rate, 1e-4))))
            cand = rng.uniform(low, high, size=(batch, 3))
            cand = np.where(per, np.mod(cand, np.where(per, length, 1.0)), cand)
            ok = np.ones(batch, dtype=bool)
            if n_placed:
                r_placed = radius[:n_placed]
                tree_p = KDTree(placed[:n_placed], boxsize=boxsize)
                tree_c = KDTree(cand, boxsize=boxsize)
                hits = tree_c.sparse_distance_matrix(tree_p, r_value + r_placed.max(),
                                                     output_type="ndarray")
                clash = hits["v"] < r_value + r_placed[hits["j"]]
                ok[hits["i"][clash]] = False
            free = np.flatnonzero(ok)
            if len(free) > 1:
                # among the candidates that fit, one loses to every earlier one it overlaps
                pairs = KDTree(cand[free], boxsize=boxsize).query_pairs(
                    2.0 * r_value, output_type="ndarray")
                if len(pairs):
                    ok[free[pairs.max(axis=1)]] = False
            good = np.flatnonzero(ok)[:need]
            placed[n_placed:n_placed + len(good)] = cand[good]
            n_placed += len(good)
            need -= len(good)
            tried += batch
            rate = max(len(good), 1) / batch
            if need and tried > max_candidates_per_grain * len(idx):
                raise InsertionError(
                    f"random insertion stalled: {need} of {len(radius)} grains (diameter "
                    f"{2 * r_value:g} m) found no free place after {tried} tries; lower the "
                    f"solid fraction or enlarge the region")
    return placed + lo


def random_loose_packing(mixture: Mixture, region, *, n_particles: int | None = None,
                         solid_fraction: float | None = None, seed=0,
                         periodic=None) -> Packing:
    """A random loose packing of ``mixture`` grains without overlaps.

    Parameters
    ----------
    mixture : Mixture
        Grain sizes and densities; the counts reproduce its volume fractions to within one grain
        per phase (:mod:`granmix.setup.sizes`).
    region : (Lx, Ly, Lz) [m], ((xlo, ylo, zlo), (xhi, yhi, zhi)) [m] or core.Box
    n_particles : int, optional
        Number of grains (in the mixture's number fractions). Give this or ``solid_fraction``.
    solid_fraction : float, optional
        Target grain volume / region volume, in (0, 0.35].
    seed : int >= 0 or numpy Generator
        Same seed, same packing.
    periodic : 3 bools, optional
        Default: the Box's, or (True, False, True) (the shear cell: periodic in x and z).

    Returns
    -------
    Packing

    Raises
    ------
    InputError
        Neither or both of n_particles / solid_fraction; a solid fraction above 0.35 (random
        insertion) or 0.7405 (impossible), also when implied by ``n_particles``.
    InsertionError
        Insertion stalled (seldom below 0.3; walls and large size ratios lower the limit).
    """
    if not isinstance(mixture, Mixture):
        raise InputError("mixture", type(mixture).__name__, "a granmix.materials.Mixture")
    if (n_particles is None) == (solid_fraction is None):
        raise InputError("packing", {"n_particles": n_particles, "solid_fraction": solid_fraction},
                         "exactly one of n_particles and solid_fraction")
    lo, hi, per = _region(region, periodic)
    volume = float(np.prod(hi - lo))
    if solid_fraction is not None:
        phi = check_solid_fraction("solid_fraction", solid_fraction)
        counts = counts_for_volume(mixture, phi * volume)
    else:
        counts = counts_for_number(mixture, n_particles)
    phase, radius, mass = grains_from_counts(mixture, counts)
    implied = (4.0 / 3.0) * np.pi * np.sum(radius**3) / volume
    if solid_fraction is None:
        check_solid_fraction("solid_fraction (implied by n_particles)", implied)
    position = insert_spheres(radius, lo, hi, per, as_generator(seed))
    for a in (position, radius, mass, phase, lo, hi):
        a.setflags(write=False)
    return Packing(position=position, radius=radius, mass=mass, phase=phase, lo=lo, hi=hi,
                   periodic=per)
