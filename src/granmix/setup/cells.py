"""The cells of docs/cells.md, as plain descriptions that build an InitialState.

:class:`PlaneShearCell`: Lx x H x Lz, periodic in x and z, a fixed rough bottom plate, a loose
bed, and a rough top plate (a rigid group: the engine imposes its x-velocity and servo-controls
its height). :class:`LeesEdwardsCell`: a fully periodic box of loose grains for homogeneous shear
at constant pressure (no walls).

``bed_height`` (and the LE box height) is the size the bed should have once compacted: the
number of grains is ``phi_compacted * Lx * Lz * bed_height / (grain volume)`` with
``phi_compacted`` an estimate of the sheared solid fraction (default 0.58, close to phic =
0.5858 of the paper's monodisperse fit, docs/model.md). The grains are inserted at the loose
solid fraction ``phi_loose`` (default 0.30) in a correspondingly taller region; the engine
compacts them under the confining pressure. The actual bed height comes out of the engine.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from granmix.core.errors import InputError
from granmix.core.frame import Box
from granmix.materials import Mixture
from granmix.setup.packing import CLOSE_PACKING, MAX_INSERTION_SOLID_FRACTION, insert_spheres
from granmix.setup.plates import DEFAULT_COVERAGE, MAX_COVERAGE, PLATE_SIZES, rough_plate
from granmix.setup.rng import check_seed, child_generators
from granmix.setup.sizes import counts_for_volume, grains_from_counts
from granmix.setup.state import (
    GROUP_BED,
    GROUP_BOTTOM_PLATE,
    GROUP_TOP_PLATE,
    InitialState,
    freeze_arrays,
)

MIN_CELL_SIZE_D43 = 4.0  # thinner cells than 4 D43 have no bulk between the wall layers
DEFAULT_LENGTH_D43 = 10.0  # Lx = Lz = 10 D43 (docs/cells.md)
DEFAULT_BED_HEIGHT_D43 = 20.0
DEFAULT_PHI_COMPACTED = 0.58
DEFAULT_PHI_LOOSE = 0.30


def _length(field, value, default_d43, mixture):
    D43 = mixture.D43
    v = default_d43 * D43 if value is None else value
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
        raise InputError(field, value, "a finite length [m]")
    v = float(v)
    lowest = max(MIN_CELL_SIZE_D43 * D43, 2.0 * mixture.d_max)
    if v < lowest * (1 - 1e-12):
        raise InputError(field, value, f">= {lowest:g} m (4 D43 and 2 d_max; D43 = {D43:g} m)")
    return v


def _fractions(phi_loose, phi_compacted):
    if not (isinstance(phi_loose, (int, float)) and 0 < phi_loose <= MAX_INSERTION_SOLID_FRACTION):
        raise InputError("phi_loose", phi_loose, f"(0, {MAX_INSERTION_SOLID_FRACTION}] (random "
                                                 "insertion; compaction happens in the engine)")
    if not (isinstance(phi_compacted, (int, float)) and phi_loose <= phi_compacted
            <= CLOSE_PACKING):
        raise InputError("phi_compacted", phi_compacted,
                         f"[phi_loose = {phi_loose:g}, {CLOSE_PACKING:.4f}] (close packing)")
    return float(phi_loose), float(phi_compacted)


def _bed(mixture, Lx, Lz, height, phi_loose, phi_compacted, lo_y, periodic, rng):
    """Bed grains for a compacted height, inserted loosely above ``lo_y``. Returns the arrays,
    the loose region's height and its solid fraction."""
    counts = counts_for_volume(mixture, phi_compacted * Lx * Lz * height)
    phase, radius, mass = grains_from_counts(mixture, counts)
    solid = float(np.sum((4.0 / 3.0) * np.pi * radius**3))
    loose_height = solid / (phi_loose * Lx * Lz)
    if not periodic[1]:
        # grains keep their centres a radius away from the region's walls: add one d_max so the
        # accessible volume, not just the nominal one, has the loose solid fraction
        loose_height += mixture.d_max
    lo = np.array([0.0, lo_y, 0.0])
    hi = np.array([Lx, lo_y + loose_height, Lz])
    position = insert_spheres(radius, lo, hi, periodic, rng)
    return phase, radius, mass, position, loose_height, solid / (Lx * Lz * loose_height)


def _warn_if_leaky(bottom, top, d_min, layers):
    """Warn when a plate has a hole wide enough for the smallest grains to fall through."""
    hole = max(bottom.max_hole_diameter, top.max_hole_diameter)
    if hole >= d_min:
        hint = "use plate_layers=2" if layers == 1 else "raise plate_coverage"
        warnings.warn(f"the rough plates have holes up to {hole:.3g} m wide, which grains of "
                      f"d_min = {d_min:.3g} m can fall through; {hint}", RuntimeWarning,
                      stacklevel=3)


@dataclass(frozen=True)
class PlaneShearCell:
    """The plane-shear cell of docs/cells.md (paper Fig. 1), before compaction.

    Parameters
    ----------
    mixture : Mixture
    Lx, Lz : float [m], optional      periodic lengths; default 10 D43; at least 4 D43, 2 d_max
    bed_height : float [m], optional  compacted bed height (sets N); default 20 D43; >= 4 D43
    plate_sizes : {"mixture", "d_max"} plate grains from the mixture or all of d_max
    plate_layers : {1, 2}             2: a nested second layer behind each plate. A one-layer
                                      plate at coverage 0.8 has holes of about 0.6-0.8 d_max:
                                      mixtures with d_min below that need 2 (``build`` warns)
    plate_coverage : float            disc area / plate area of each layer, (0, 0.82]
    phi_loose : float                 solid fraction of the inserted bed, (0, 0.35]
    phi_compacted : float             expected solid fraction after compaction, <= 0.7405
    seed : int >= 0                   one seed for bed and both plates (independent streams)
    """

    mixture: Mixture
    Lx: float | None = None
    Lz: float | None = None
    bed_height: float | None = None
    plate_sizes: str = "mixture"
    plate_layers: int = 1
    plate_coverage: float = DEFAULT_COVERAGE
    phi_loose: float = DEFAULT_PHI_LOOSE
    phi_compacted: float = DEFAULT_PHI_COMPACTED
    seed: int = 0

    def __post_init__(self):
        if not isinstance(self.mixture, Mixture):
            raise InputError("cell.mixture", type(self.mixture).__name__, "a Mixture")
        m = self.mixture
        object.__setattr__(self, "Lx", _length("cell.Lx", self.Lx, DEFAULT_LENGTH_D43, m))
        object.__setattr__(self, "Lz", _length("cell.Lz", self.Lz, DEFAULT_LENGTH_D43, m))
        object.__setattr__(self, "bed_height", _length("cell.bed_height", self.bed_height,
                                                       DEFAULT_BED_HEIGHT_D43, m))
        if self.plate_sizes not in PLATE_SIZES:
            raise InputError("cell.plate_sizes", self.plate_sizes, f"one of {PLATE_SIZES}")
        if self.plate_layers not in (1, 2) or isinstance(self.plate_layers, bool):
            raise InputError("cell.plate_layers", self.plate_layers, "1 or 2")
        if not (isinstance(self.plate_coverage, (int, float))
                and 0 < self.plate_coverage <= MAX_COVERAGE):
            raise InputError("cell.plate_coverage", self.plate_coverage, f"(0, {MAX_COVERAGE}]")
        _fractions(self.phi_loose, self.phi_compacted)
        object.__setattr__(self, "seed", check_seed(self.seed))

    @property
    def plate_d_max(self) -> float:
        """Largest plate grain diameter [m]."""
        return self.mixture.d_max

    def build(self) -> InitialState:
        """Bottom plate at y = 1.5 d_max, the loose bed on it, the top plate on the bed.

        Nothing overlaps: the bed region starts a plate radius above the bottom plate's centre
        plane and the top plate sits a plate radius above the bed region.
        """
        m, Lx, Lz = self.mixture, self.Lx, self.Lz
        rng_bed, rng_bottom, rng_top = child_generators(self.seed, 3)
        d_plate = self.plate_d_max
        plate_kw = {"sizes": self.plate_sizes, "coverage": self.plate_coverage,
                    "layers": self.plate_layers}
        # 1.5 d_max leaves room for a nested second layer (at most d_max lower) above y = 0
        y_bottom = 1.5 * d_plate
        bottom = rough_plate(m, Lx, Lz, y_bottom, seed=rng_bottom, facing=+1, **plate_kw)
        bed_lo = y_bottom + 0.5 * d_plate
        phase, radius, mass, position, loose_height, phi_inserted = _bed(
            m, Lx, Lz, self.bed_height, self.phi_loose, self.phi_compacted, bed_lo,
            (True, False, True), rng_bed)
        y_top = bed_lo + loose_height + 0.5 * d_plate
        top = rough_plate(m, Lx, Lz, y_top, seed=rng_top, facing=-1, **plate_kw)
        n_bed = len(radius)
        _warn_if_leaky(bottom, top, m.d_min, self.plate_layers)
        arrays = freeze_arrays(
            position=np.concatenate([position, bottom.position, top.position]),
            radius=np.concatenate([radius, bottom.radius, top.radius]),
            mass=np.concatenate([mass, bottom.mass, top.mass]),
            phase=np.concatenate([phase, bottom.phase, top.phase]),
            frozen=np.concatenate([np.zeros(n_bed, bool), np.ones(len(bottom) + len(top), bool)]),
            group=np.concatenate([np.full(n_bed, GROUP_BED), np.full(len(bottom),
                                  GROUP_BOTTOM_PLATE), np.full(len(top), GROUP_TOP_PLATE)]),
            id=np.arange(n_bed + len(bottom) + len(top)))
        box = Box(lo=[0.0, 0.0, 0.0], hi=[Lx, y_top + 1.5 * d_plate, Lz],
                  periodic=(True, False, True))
        info = {"n_bed": n_bed, "n_bottom_plate": len(bottom), "n_top_plate": len(top),
                "bottom_coverage": bottom.coverage, "top_coverage": top.coverage,
                "bottom_projected_coverage": bottom.projected_coverage,
                "top_projected_coverage": top.projected_coverage,
                "bottom_max_hole_diameter": bottom.max_hole_diameter,
                "top_max_hole_diameter": top.max_hole_diameter,
                "loose_bed_height": loose_height, "phi_inserted": phi_inserted,
                "expected_bed_height": self.bed_height, "phi_compacted": self.phi_compacted,
                "top_plate_mass": float(top.mass.sum()), "seed": self.seed}
        return InitialState(box=box, geometry="plane_shear",
                            walls={"bottom_y": y_bottom, "top_y": y_top}, info=info, **arrays)


@dataclass(frozen=True)
class LeesEdwardsCell:
    """A wall-free, fully periodic bulk box for Lees-Edwards shear at constant pressure.

    Parameters
    ----------
    mixture : Mixture
    Lx, Ly, Lz : float [m], optional  compacted box lengths; default 10 D43 each; >= 4 D43
        (Ly sets N with ``phi_compacted``; the loose box is taller by phi_compacted/phi_loose,
        the engine's servo then shrinks Ly to hold P)
    phi_loose, phi_compacted, seed : as :class:`PlaneShearCell`
    """

    mixture: Mixture
    Lx: float | None = None
    Ly: float | None = None
    Lz: float | None = None
    phi_loose: float = DEFAULT_PHI_LOOSE
    phi_compacted: float = DEFAULT_PHI_COMPACTED
    seed: int = 0

    def __post_init__(self):
        if not isinstance(self.mixture, Mixture):
            raise InputError("cell.mixture", type(self.mixture).__name__, "a Mixture")
        for name in ("Lx", "Ly", "Lz"):
            object.__setattr__(self, name, _length(f"cell.{name}", getattr(self, name),
                                                   DEFAULT_LENGTH_D43, self.mixture))
        _fractions(self.phi_loose, self.phi_compacted)
        object.__setattr__(self, "seed", check_seed(self.seed))

    def build(self) -> InitialState:
        (rng,) = child_generators(self.seed, 1)
        phase, radius, mass, position, loose_height, phi_inserted = _bed(
            self.mixture, self.Lx, self.Lz, self.Ly, self.phi_loose, self.phi_compacted, 0.0,
            (True, True, True), rng)
        n = len(radius)
        arrays = freeze_arrays(position=position, radius=radius, mass=mass, phase=phase,
                               frozen=np.zeros(n, bool), group=np.full(n, GROUP_BED),
                               id=np.arange(n))
        box = Box(lo=[0.0, 0.0, 0.0], hi=[self.Lx, loose_height, self.Lz],
                  periodic=(True, True, True))
        info = {"n_bed": n, "loose_box_height": loose_height, "phi_inserted": phi_inserted,
                "expected_box_height": self.Ly, "phi_compacted": self.phi_compacted,
                "seed": self.seed}
        return InitialState(box=box, geometry="lees_edwards", walls={}, info=info, **arrays)
