"""Coarse-grain a run's frames into planar profiles, and write Datasets as netCDF atomically.

The run-folder entry point that adds the rheological measures and ``summary.json`` is
:func:`granmix.rheology.measures.coarse_grain_run` (the measures and block errors live in the
rheology layer, above this one).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import xarray as xr

from granmix.cg.coarse_grainer import CoarseGrainer
from granmix.cg.grids import YGrid
from granmix.core.errors import InputError

DEFAULT_CUTOFF_D43 = 2.0  # docs/coarse-graining.md#cutoff-and-standard-deviation
DEFAULT_WALL_EXCLUSION_D43 = 3.0  # docs/measures.md#analysis-modes
DEFAULT_N_BINS = 50


def profile_frames(frames: Iterable, *, cutoff: float, n_bins: int = DEFAULT_N_BINS,
                   y_range: tuple[float, float] | None = None,
                   phases: bool | None = None) -> CoarseGrainer:
    """Coarse-grain every frame onto one y-grid, keeping each frame's fields.

    Parameters
    ----------
    frames : iterable of Frame-like
    cutoff : float
        Lucy cutoff c [m].
    n_bins : int
        Number of y bins.
    y_range : (float, float), optional
        [m]; default the first frame's box height (a Lees-Edwards box whose height changes is
        still handled: the grid stays fixed and the kernel sums see the current images).
    phases : bool, optional
        Also each phase's share (:class:`CoarseGrainer`'s ``phases``; default: for a mixture).
    """
    cg = None
    for frame in frames:
        if cg is None:
            lo, hi = y_range if y_range is not None else (frame.box.lo[1], frame.box.hi[1])
            cg = CoarseGrainer(YGrid(lo, hi, n_bins), cutoff=cutoff, keep_frames=True,
                               phases=phases)
        cg.compute(frame)
    if cg is None:
        raise InputError("frames", "none", "at least one snapshot")
    return cg


def _netcdf_safe_attrs(attrs: dict) -> dict:
    out = {}
    for key, value in attrs.items():
        if value is None:
            continue
        if isinstance(value, (bool, np.bool_)):
            value = int(value)
        out[key] = value
    return out


def write_netcdf(ds: xr.Dataset, path) -> Path:
    """Write ``ds`` to ``path`` (netCDF4 via h5netcdf, compressed) atomically.

    The file is written under a temporary name in the same folder and moved over ``path`` with
    ``os.replace``, so readers never see a partial file.
    """
    path = Path(path)
    ds = ds.copy()
    ds.attrs = _netcdf_safe_attrs(ds.attrs)
    for var in ds.variables.values():
        var.attrs = _netcdf_safe_attrs(var.attrs)
    encoding = {name: {"zlib": True, "complevel": 4} for name, var in ds.data_vars.items()
                if var.dtype.kind == "f" and var.size > 1}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
