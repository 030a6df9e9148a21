"""Where fields are evaluated: a y-grid for planar profiles and a regular 3D grid.

Both place their points at the centres of equal cells. On a :class:`YGrid` the fields are x-z
averages over the periodic box (computed with the kernel's exact x-z marginal); on a
:class:`Grid3D` they are point values. A 3D grid spans the box in x and z so that the periodic
images are grid rolls; in y it may cover any range (docs/coarse-graining.md#planar-profiles).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granmix.core.errors import InputError
from granmix.core.frame import Box


def _check_count(field: str, n) -> int:
    if int(n) != n or int(n) < 1:
        raise InputError(field, n, "an integer >= 1")
    return int(n)


@dataclass(frozen=True)
class YGrid:
    """``n_bins`` points at the bin centres of [lo, hi] along y [m] (planar profiles)."""

    lo: float
    hi: float
    n_bins: int

    def __post_init__(self):
        object.__setattr__(self, "n_bins", _check_count("cg.n_bins", self.n_bins))
        if not float(self.hi) > float(self.lo):
            raise InputError("cg.y_range", (self.lo, self.hi), "hi > lo")
        object.__setattr__(self, "lo", float(self.lo))
        object.__setattr__(self, "hi", float(self.hi))

    @classmethod
    def from_box(cls, box: Box, n_bins: int) -> YGrid:
        """A y-grid over the whole box height."""
        return cls(float(box.lo[1]), float(box.hi[1]), n_bins)

    @property
    def spacing(self) -> float:
        """Bin width [m]."""
        return (self.hi - self.lo) / self.n_bins

    @property
    def edges(self) -> np.ndarray:
        """Bin edges (n_bins + 1,) [m]."""
        return np.linspace(self.lo, self.hi, self.n_bins + 1)

    @property
    def points(self) -> np.ndarray:
        """Bin centres (n_bins,) [m], where the fields are evaluated."""
        return self.lo + (np.arange(self.n_bins) + 0.5) * self.spacing


@dataclass(frozen=True)
class Grid3D:
    """A regular grid of ``shape`` cells over [lo, hi] [m]; fields at the cell centres.

    In x and z the grid must span the box's periodic length (checked against each frame), so
    that a kernel reaching past the box wraps onto the grid's other side.
    """

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    shape: tuple[int, int, int]

    def __post_init__(self):
        lo = tuple(float(v) for v in np.asarray(self.lo, float).reshape(3))
        hi = tuple(float(v) for v in np.asarray(self.hi, float).reshape(3))
        shape = tuple(_check_count(f"cg.shape[{k}]", n) for k, n in enumerate(self.shape))
        if len(shape) != 3:
            raise InputError("cg.shape", self.shape, "three cell counts (nx, ny, nz)")
        if any(h <= l for l, h in zip(lo, hi, strict=True)):
            raise InputError("cg.grid", (lo, hi), "hi > lo in every direction")
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "shape", shape)

    @classmethod
    def from_box(cls, box: Box, shape, y_range: tuple[float, float] | None = None) -> Grid3D:
        """A grid over the whole box in x and z, and over ``y_range`` (default the box) in y."""
        lo = np.array(box.lo, float)
        hi = np.array(box.hi, float)
        if y_range is not None:
            lo[1], hi[1] = y_range
        return cls(tuple(lo), tuple(hi), tuple(shape))

    @property
    def spacing(self) -> np.ndarray:
        """Cell sizes (hx, hy, hz) [m]."""
        return (np.array(self.hi) - np.array(self.lo)) / np.array(self.shape)

    def axis_points(self, axis: int) -> np.ndarray:
        """Cell centres along one axis [m]."""
        return self.lo[axis] + (np.arange(self.shape[axis]) + 0.5) * self.spacing[axis]

    def check_spans(self, box: Box) -> None:
        """Raise unless the grid spans the box in its periodic directions x and z."""
        for axis, name in ((0, "x"), (2, "z")):
            if not box.periodic[axis]:
                continue
            span = (self.lo[axis], self.hi[axis])
            if not np.allclose(span, (box.lo[axis], box.hi[axis]), rtol=0, atol=1e-12 * max(
                    1.0, abs(box.hi[axis] - box.lo[axis]))):
                raise InputError(f"cg.grid.{name}", span,
                                 f"the box's periodic range {(box.lo[axis], box.hi[axis])}")
