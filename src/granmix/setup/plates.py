"""Rough plates: random dense monolayers of frozen grains, seamless across periodic x and z.

A layer is made in two dimensions: discs (the grains seen from above) are dropped at random in
the periodic Lx x Lz rectangle, as many as give the requested coverage (disc area / plate area),
then moved apart by minimising their overlap energy (minimum image) until no two overlap.
Working on the periodic rectangle from the start is what makes the seam invisible: a disc near
x = Lx is separated from one near x = 0 exactly as from any other neighbour. All centres of the
first layer lie in the plane ``y``: the plane facing the flow, ``walls["bottom_y"]`` and
``walls["top_y"]`` of a Frame.

Random monolayers with coverage up to about 0.84 (random close packing of discs) can be relaxed;
the limit here is 0.82 (relaxation stays fast), and the default 0.80 leaves holes much smaller
than a grain. The optional second layer (docs/cells.md#rough-plates) is another relaxed layer, each
grain moved behind the first layer (away from the flow) until it just touches the first-layer
grains in front of it, so that it nests into and closes the holes of the first layer.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.spatial import KDTree

from granmix.core.errors import GranmixError, InputError
from granmix.materials import Mixture
from granmix.setup.rng import as_generator
from granmix.setup.sizes import grains_from_counts, largest_remainder

DEFAULT_COVERAGE = 0.80
MAX_COVERAGE = 0.82  # below random close packing of discs (~0.84): relaxation converges
PLATE_SIZES = ("mixture", "d_max")
_SEPARATION_MARGIN = 1e-9  # relative: nested-layer grains end this much farther than touching
HOLE_GRID_PER_D_MIN = 10  # probe spacing d_min / 10 for coverage and hole estimates
_RELAX_MARGIN = 1e-3  # relative overshoot of each push: converges in far fewer sweeps
_MAX_ROUNDS = 30


@dataclass(frozen=True)
class RoughPlate:
    """A plate of frozen grains.

    Attributes
    ----------
    position : (N, 3) [m]; radius : (N,) [m]; mass : (N,) [kg]; phase : int32 (N,)
    layer : int8 (N,)        1 = the layer facing the flow, 2 = the nested layer behind it
    y : float [m]            centre plane of layer 1
    facing : int             +1 if the flow is above the plate (bottom plate), -1 below (top)
    coverage : float [-]     disc area of layer 1 / (Lx Lz) (exact: the discs do not overlap)
    projected_coverage : float [-]  area covered by the union of all layers' discs / (Lx Lz),
                              estimated on a grid of spacing d_min / 10 (exact for one layer)
    max_hole_diameter : float [m]  diameter of the largest circle free of discs in the union
                              of the layers' projections (grid estimate, low by at most
                              0.14 d_min): a grain of smaller diameter can fall through
    """

    position: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    phase: np.ndarray
    layer: np.ndarray
    y: float
    facing: int
    coverage: float
    projected_coverage: float
    max_hole_diameter: float

    def __len__(self) -> int:
        return len(self.radius)

    @property
    def facing_extent(self) -> float:
        """The y of the plate's outermost surface towards the flow [m]."""
        top = self.position[:, 1] + self.facing * self.radius
        return float(top.max() if self.facing > 0 else top.min())


def plate_grains(mixture: Mixture, area: float, coverage: float, sizes: str):
    """Phases, radii, masses of the discs of one layer of the given coverage.

    ``sizes="mixture"``: the layer's grains have the mixture's volume fractions (the bed's own
    size distribution); ``"d_max"``: all grains of the largest phase.
    """
    if sizes == "d_max":
        present = np.flatnonzero(mixture.volume_fractions > 0)
        largest = present[np.argmax(mixture.diameters[present])]  # first of equal sizes
        eps = np.zeros(mixture.n_phases)
        eps[largest] = 1.0
    elif sizes == "mixture":
        eps = mixture.volume_fractions
    else:
        raise InputError("plate.sizes", sizes, f"one of {PLATE_SIZES}")
    d = mixture.diameters
    number = eps / d**3
    number /= number.sum()
    disc_area_per_grain = float(np.dot(number, np.pi * d**2 / 4.0))
    n = max(1, int(np.rint(coverage * area / disc_area_per_grain)))
    counts = largest_remainder(n * number, n)
    return grains_from_counts(mixture, counts)


def _overlap_energy(flat, i, j, target, lengths):
    """E = 1/2 sum_pairs max(0, target - dist)^2 and its gradient (minimum-image distances)."""
    xz = flat.reshape(-1, 2)
    delta = xz[j] - xz[i]
    delta -= lengths * np.rint(delta / lengths)
    dist = np.maximum(np.hypot(delta[:, 0], delta[:, 1]), 1e-300)
    overlap = np.maximum(target - dist, 0.0)
    g = (overlap / dist)[:, None] * delta  # dE/dx_i = +g, dE/dx_j = -g
    n = len(xz)
    grad = np.empty_like(xz)
    for axis in (0, 1):
        grad[:, axis] = (np.bincount(i, g[:, axis], minlength=n)
                         - np.bincount(j, g[:, axis], minlength=n))
    return 0.5 * float(np.dot(overlap, overlap)), grad.ravel()


def relax_discs(xz: np.ndarray, radius: np.ndarray, lengths, max_rounds: int = _MAX_ROUNDS):
    """Move discs in the periodic rectangle until no two overlap.

    Minimises the harmonic overlap energy of discs inflated by a relative margin
    (:data:`_RELAX_MARGIN`) by conjugate gradients (scipy; 2-4x faster than L-BFGS here), the
    pair list taken with a skin and renewed each round, until no pair of the true discs
    overlaps. Returns positions wrapped into [0, L).

    Raises
    ------
    GranmixError
        Still overlapping after ``max_rounds`` rounds (coverage near or above jamming).
    """
    # work in units of the largest radius, so that the minimiser's tolerances are meaningful
    unit = float(np.max(radius))
    L = np.asarray(lengths, dtype=np.float64) / unit
    xz = np.mod(np.array(xz, dtype=np.float64) / unit, L)
    radius = np.asarray(radius, dtype=np.float64) / unit
    if len(radius) < 2:
        return xz * unit
    scale = 1.0 + _RELAX_MARGIN
    skin = 0.5 * float(radius.min())
    for _ in range(max_rounds):
        pairs = KDTree(xz, boxsize=L).query_pairs(2.0 * scale + skin, output_type="ndarray")
        if len(pairs) == 0:
            return xz * unit
        i, j = pairs[:, 0], pairs[:, 1]
        contact = radius[i] + radius[j]
        delta = xz[j] - xz[i]
        delta -= L * np.rint(delta / L)
        dist = np.hypot(delta[:, 0], delta[:, 1])
        if np.all(dist >= contact):
            return xz * unit
        # each pair within its own contact distance plus the skin: the list stays valid while
        # grains move less than skin / 2; a pair missed beyond that is caught next round
        keep = dist < contact * scale + skin
        i, j, contact = i[keep], j[keep], contact[keep]
        result = minimize(_overlap_energy, xz.ravel(), args=(i, j, contact * scale, L),
                          jac=True, method="CG", options={"maxiter": 5000, "gtol": 1e-12})
        xz = np.mod(result.x.reshape(-1, 2), L)
    raise GranmixError(f"could not place the plate grains without overlap in {max_rounds} "
                       f"rounds: lower the plate coverage (max {MAX_COVERAGE})")


def survey_holes(xz, radius, lengths, spacing):
    """Covered area fraction and largest hole of the discs' union, on a probe grid.

    At each probe point of a periodic grid of the given spacing, the distance to the nearest
    disc edge (negative inside a disc) is the minimum over its 12 nearest centres (exact for
    moderate size ratios). Returns (covered fraction, largest empty-circle radius [m]); the grid
    underestimates the largest hole by at most ``spacing / sqrt(2)``.
    """
    L = np.asarray(lengths, dtype=np.float64)
    nx, nz = np.ceil(L / spacing).astype(int)
    gx = (np.arange(nx) + 0.5) * L[0] / nx
    gz = (np.arange(nz) + 0.5) * L[1] / nz
    grid = np.stack(np.meshgrid(gx, gz, indexing="ij"), axis=-1).reshape(-1, 2)
    k = min(12, len(radius))
    dist, idx = KDTree(np.mod(xz, L), boxsize=L).query(grid, k=k)
    dist, idx = dist.reshape(len(grid), k), idx.reshape(len(grid), k)
    edge = np.min(dist - radius[idx], axis=1)
    return float(np.mean(edge < 0.0)), float(max(edge.max(), 0.0))


def rough_plate(mixture: Mixture, Lx: float, Lz: float, y: float, *, seed=0,
                sizes: str = "mixture", coverage: float = DEFAULT_COVERAGE, layers: int = 1,
                facing: int = +1) -> RoughPlate:
    """A random dense monolayer of frozen grains covering Lx x Lz, periodic in x and z.

    Parameters
    ----------
    mixture : Mixture
    Lx, Lz : float [m]          plate size (the cell's periodic lengths)
    y : float [m]               centre plane of the layer facing the flow
    seed : int >= 0 or Generator
    sizes : {"mixture", "d_max"} grains drawn from the mixture (volume fractions) or all d_max
    coverage : float            disc area / plate area of each layer, in (0, 0.84]
    layers : {1, 2}             2 adds the nested layer behind (on the side away from the flow)
    facing : {+1, -1}           +1: flow above (bottom plate); -1: flow below (top plate)
    """
    for name, v in (("plate.Lx", Lx), ("plate.Lz", Lz)):
        if not np.isfinite(v) or v <= 2 * mixture.d_max:
            raise InputError(name, v, f"> 2 d_max = {2 * mixture.d_max:g} m")
    if not (isinstance(coverage, (int, float)) and 0 < coverage <= MAX_COVERAGE):
        raise InputError("plate.coverage", coverage, f"(0, {MAX_COVERAGE}] (disc area / area)")
    if layers not in (1, 2):
        raise InputError("plate.layers", layers, "1 or 2")
    if facing not in (1, -1):
        raise InputError("plate.facing", facing, "+1 (flow above) or -1 (flow below)")
    rng = as_generator(seed)
    lengths = np.array([Lx, Lz], dtype=np.float64)
    parts = []
    for layer in range(1, layers + 1):
        phase, radius, mass = plate_grains(mixture, Lx * Lz, coverage, sizes)
        xz = relax_discs(rng.uniform(0.0, 1.0, (len(radius), 2)) * lengths, radius, lengths)
        parts.append((phase, radius, mass, xz, np.full(len(radius), layer, np.int8)))
    ys = [np.full(len(parts[0][1]), float(y))]
    if layers == 2:
        ys.append(_nested_heights(parts[0][3], parts[0][1], parts[1][3], parts[1][1],
                                  lengths, float(y), facing))
    phase, radius, mass, xz, layer = (np.concatenate(a) for a in zip(*parts, strict=True))
    position = np.column_stack([xz[:, 0], np.concatenate(ys), xz[:, 1]])
    first = layer == 1
    cover1 = float(np.sum(np.pi * radius[first] ** 2) / (Lx * Lz))
    projected, hole = survey_holes(xz, radius, lengths, mixture.d_min / HOLE_GRID_PER_D_MIN)
    if layers == 1:
        projected = cover1  # exact for one layer
    for a in (position, radius, mass, phase, layer):
        a.setflags(write=False)
    return RoughPlate(position=position, radius=radius, mass=mass, phase=phase, layer=layer,
                      y=float(y), facing=int(facing), coverage=cover1,
                      projected_coverage=projected, max_hole_diameter=2.0 * hole)


def _nested_heights(xz1, r1, xz2, r2, lengths, y, facing):
    """y of each second-layer grain: behind layer 1, just touching the first-layer grains it
    sits under (vertical gap sqrt((r1 + r2)^2 - s^2) at horizontal distance s), or in the plane
    of layer 1 where it sits in a hole large enough for it."""
    hits = KDTree(xz2, boxsize=lengths).sparse_distance_matrix(
        KDTree(xz1, boxsize=lengths), float(r1.max() + r2.max()), output_type="ndarray")
    reach = r2[hits["i"]] + r1[hits["j"]]
    close = hits["v"] < reach
    gap = np.zeros(len(r2))
    np.maximum.at(gap, hits["i"][close], np.sqrt(reach[close] ** 2 - hits["v"][close] ** 2))
    # a hair more than touching, so that plate grains never overlap one another
    return y - facing * gap * (1 + _SEPARATION_MARGIN)
