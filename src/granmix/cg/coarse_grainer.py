"""The coarse-graining compute object: grid x kernel x fields, accumulating frames (freud style).

>>> cg = CoarseGrainer(YGrid(0.0, 0.1, 50), cutoff=0.01)   # doctest: +SKIP
>>> for frame in frames:
...     cg.compute(frame)
>>> cg.stress            # time-averaged total stress (n_bins, 3, 3) [Pa]
>>> ds = cg.to_dataset() # xarray.Dataset, units and long names in attrs

Fields (docs/coarse-graining.md, MercuryCG definitions), per frame, then averaged over frames:
rho = sum m psi, phi = sum V psi, j = sum m v psi, sigma^k = sum m v v psi - j j / rho,
sigma^c = sum f_ij (x) (x_i - x_j) int psi (compression positive), boundary interaction force
density t = sum F psi(r - p) at flowing-frozen contacts. Time-averaged velocity V = <j> / <rho>
(mass weighted), temperature T = tr <sigma^k> / (3 <rho>). On a :class:`YGrid` the fields are
x-z averages, computed with the kernel's exact x-z marginal.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from granmix.cg.fields import FIELD_META, frame_fields, new_accumulators
from granmix.cg.grids import Grid3D, YGrid
from granmix.cg.kernels import KERNEL_NAMES, kernel_std
from granmix.cg.phases import (
    PHASE_DERIVED_META,
    PHASE_META,
    derived_phase_fields,
    flowing_phase_count,
    phase_frame_fields,
    phase_summary,
)
from granmix.core.errors import InputError

COMPONENTS = ("x", "y", "z")


class CoarseGrainer:
    """Coarse-grain frames onto a grid with the Lucy kernel.

    Parameters
    ----------
    grid : YGrid or Grid3D
        Where the fields are evaluated (x-z averaged profiles, or 3D point values).
    kernel : str
        Kernel name; only ``"lucy"`` (docs/coarse-graining.md#lucy-kernel).
    cutoff : float
        Kernel cutoff c [m] (default 2 D43). Its standard deviation per axis is c / sqrt(12).
    keep_frames : bool, optional
        Keep every frame's fields (needed for block-averaged errors). Default: True on a YGrid,
        False on a Grid3D.
    phases : bool, optional
        Also coarse-grain each phase's share (:mod:`granmix.cg.phases`). Default: when the first
        frame's flowing grains belong to more than one phase (a mixture).
    """

    def __init__(self, grid: YGrid | Grid3D, kernel: str = "lucy", *, cutoff: float,
                 keep_frames: bool | None = None, phases: bool | None = None):
        if not isinstance(grid, (YGrid, Grid3D)):
            raise InputError("cg.grid", type(grid).__name__, "YGrid or Grid3D")
        if kernel not in KERNEL_NAMES:
            raise InputError("cg.kernel", kernel, f"one of {KERNEL_NAMES}")
        if not (np.isfinite(cutoff) and cutoff > 0):
            raise InputError("cg.cutoff", cutoff, "> 0 m")
        self._grid = grid
        self._kernel = kernel
        self._cutoff = float(cutoff)
        self._keep = isinstance(grid, YGrid) if keep_frames is None else bool(keep_frames)
        self._phases_wanted = phases
        self._reset()

    def _reset(self) -> None:
        self._sums = None
        self._phase_sums: dict[str, np.ndarray] | None = None
        self._n_phases = 0
        self._frames: list[dict[str, np.ndarray]] = []
        self._times: list[float] = []
        self._walls: list[dict[str, np.ndarray]] = []

    # ------------------------------------------------------------------ parameters
    @property
    def grid(self) -> YGrid | Grid3D:
        return self._grid

    @property
    def kernel(self) -> str:
        return self._kernel

    @property
    def cutoff(self) -> float:
        """Kernel cutoff c [m]."""
        return self._cutoff

    @property
    def kernel_std(self) -> float:
        """Kernel standard deviation along one axis [m] (c / sqrt(12) for Lucy)."""
        return kernel_std(self._cutoff)

    # ------------------------------------------------------------------ compute
    def compute(self, frame, reset: bool = False) -> CoarseGrainer:
        """Coarse-grain one frame and add it to the running time average; returns self.

        Parameters
        ----------
        frame : Frame-like
            Any object with ``time``, ``box``, ``particles``, ``contacts`` (and ``walls``).
        reset : bool
            Discard the frames accumulated so far first.
        """
        if reset:
            self._reset()
        fields = frame_fields(frame, self._grid, self._cutoff)
        if self._sums is None:
            self._sums = new_accumulators(fields)
        for name, value in fields.items():
            self._sums[name] += value
        self._add_phases(frame, fields)
        if self._keep:
            self._frames.append(fields)
        self._times.append(float(frame.time))
        walls = getattr(frame, "walls", {}) or {}
        self._walls.append({k: np.array(v) for k, v in walls.items()})
        return self

    def _add_phases(self, frame, fields) -> None:
        count = flowing_phase_count(frame)
        if not self._times:  # first frame: decide once whether phases are resolved
            wanted = self._phases_wanted
            self._n_phases = count if (wanted or (wanted is None and count > 1)) else 0
        if not self._n_phases:
            return
        if count > self._n_phases:
            raise InputError("frame.particles.phase", count - 1,
                             f"< {self._n_phases} (the phases of the first frame)")
        shares = phase_frame_fields(frame, self._grid, self._cutoff, self._n_phases, fields)
        if self._phase_sums is None:
            self._phase_sums = {k: np.zeros_like(v) for k, v in shares.items()}
        for name, value in shares.items():
            self._phase_sums[name] += value

    # ------------------------------------------------------------------ results
    def _mean(self, name: str) -> np.ndarray:
        if self._sums is None:
            raise AttributeError(f"{name} is not available: call compute(frame) first")
        out = self._sums[name] / len(self._times)
        out.setflags(write=False)
        return out

    @property
    def n_frames(self) -> int:
        return len(self._times)

    @property
    def times(self) -> np.ndarray:
        """Times of the accumulated frames [s]."""
        return np.array(self._times)

    @property
    def density(self) -> np.ndarray:
        """Time-averaged mass density rho [kg/m^3]."""
        return self._mean("rho")

    @property
    def solid_fraction(self) -> np.ndarray:
        """Time-averaged solid fraction phi [1]."""
        return self._mean("phi")

    @property
    def momentum_density(self) -> np.ndarray:
        """Time-averaged momentum density j (..., 3) [kg/(m^2 s)]."""
        return self._mean("momentum")

    @property
    def velocity(self) -> np.ndarray:
        """Mass-weighted mean velocity V = <j> / <rho> (..., 3) [m/s]; NaN where rho = 0."""
        rho = self.density
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(rho[..., None] > 0, self.momentum_density / rho[..., None], np.nan)

    @property
    def kinetic_stress(self) -> np.ndarray:
        """Time-averaged kinetic stress sigma^k (..., 3, 3) [Pa]."""
        return self._mean("kinetic_stress")

    @property
    def contact_stress(self) -> np.ndarray:
        """Time-averaged contact stress sigma^c (..., 3, 3) [Pa], compression positive."""
        return self._mean("contact_stress")

    @property
    def stress(self) -> np.ndarray:
        """Time-averaged total stress sigma = sigma^k + sigma^c (..., 3, 3) [Pa]."""
        return self.kinetic_stress + self.contact_stress

    @property
    def boundary_force_density(self) -> np.ndarray:
        """Time-averaged boundary interaction force density (..., 3) [N/m^3]."""
        return self._mean("boundary_force")

    @property
    def granular_temperature(self) -> np.ndarray:
        """T = tr <sigma^k> / (3 <rho>) [m^2/s^2]; NaN where rho = 0."""
        rho = self.density
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(rho > 0, np.trace(self.kinetic_stress, axis1=-2, axis2=-1)
                            / (3.0 * rho), np.nan)

    @property
    def n_phases(self) -> int:
        """Number of phases resolved (0: mixture fields only)."""
        return self._n_phases

    def phase_fields(self) -> dict[str, np.ndarray]:
        """Time-averaged per-phase fields (leading phase axis): the densities of
        :data:`granmix.cg.phases.PHASE_META` and the derived velocity, concentration, stress
        share and temperature (:data:`granmix.cg.phases.PHASE_DERIVED_META`). Empty without
        phases."""
        if not self._n_phases or self._phase_sums is None:
            return {}
        means = {k: v / len(self._times) for k, v in self._phase_sums.items()}
        return {**means, **derived_phase_fields(means, self.solid_fraction)}

    def phase_summary(self, mask) -> list[dict]:
        """Each phase's concentration and stress shares over the y bins ``mask`` (YGrid)."""
        fields = self.phase_fields()
        if not fields:
            return []
        mixture = {"stress": self.stress, "phi": self.solid_fraction}
        return phase_summary(fields, mixture, np.asarray(mask, bool))

    def frame_series(self, name: str) -> np.ndarray:
        """One field of every accumulated frame, stacked (n_frames, ...).

        ``name`` is one of rho, phi, momentum, kinetic_stress, contact_stress, boundary_force.
        """
        if not self._keep:
            raise AttributeError("frames were not kept: construct with keep_frames=True")
        if not self._frames:
            raise AttributeError(f"{name} is not available: call compute(frame) first")
        if name not in FIELD_META:
            raise InputError("cg.field", name, f"one of {tuple(FIELD_META)}")
        return np.stack([f[name] for f in self._frames])

    def mean_wall(self, key: str) -> float | None:
        """Mean over frames of a scalar wall entry (e.g. ``"bottom_y"``), or None if absent."""
        values = [float(np.asarray(w[key]).reshape(-1)[0]) for w in self._walls if key in w]
        return float(np.mean(values)) if values else None

    # ------------------------------------------------------------------ output
    def _coords(self) -> tuple[tuple[str, ...], dict]:
        if isinstance(self._grid, YGrid):
            return ("y",), {"y": ("y", self._grid.points, {"units": "m",
                                                            "long_name": "bin centre height"})}
        names = ("x", "y", "z")
        return names, {n: (n, self._grid.axis_points(k), {"units": "m",
                                                           "long_name": f"cell centre {n}"})
                       for k, n in enumerate(names)}

    def attrs(self) -> dict:
        """Dataset attributes: kernel, cutoff and its standard deviation, grid, conventions."""
        grid = self._grid
        return {
            "kernel": self._kernel,
            "kernel_cutoff": self._cutoff,
            "kernel_cutoff_units": "m",
            "kernel_std_per_axis": self.kernel_std,
            "kernel_std_per_axis_units": "m",
            "grid": type(grid).__name__,
            "averaging": "x-z average (exact marginal)" if isinstance(grid, YGrid)
            else "point values",
            "n_frames": self.n_frames,
            "stress_sign": "compression positive",
            "definitions": "Weinhart et al. 2013 / MercuryCG; granmix docs/coarse-graining.md",
        }

    def to_dataset(self, include_frames: bool = False) -> xr.Dataset:
        """Time-averaged fields as an xarray.Dataset with units and long names in attrs.

        With ``include_frames`` (and frames kept) every per-frame field is added as
        ``<name>_frames`` with a leading ``frame`` dimension and a ``time`` coordinate.
        """
        dims, coords = self._coords()
        coords = dict(coords)
        coords["i"] = ("i", list(COMPONENTS), {"long_name": "tensor row / vector component"})
        coords["j"] = ("j", list(COMPONENTS), {"long_name": "tensor column"})
        values = {
            "rho": self.density, "phi": self.solid_fraction, "momentum": self.momentum_density,
            "velocity": self.velocity, "kinetic_stress": self.kinetic_stress,
            "contact_stress": self.contact_stress, "stress": self.stress,
            "boundary_force": self.boundary_force_density, "T": self.granular_temperature,
        }
        data_vars = {}
        for name, value in values.items():
            meta = FIELD_META[name]
            data_vars[name] = (dims + meta["tail"], np.asarray(value),
                               {"units": meta["units"], "long_name": meta["long_name"]})
        meta = {**PHASE_META, **PHASE_DERIVED_META}
        phase_fields = self.phase_fields()
        if phase_fields:
            coords["phase"] = ("phase", np.arange(self._n_phases),
                               {"long_name": "phase index into the mixture"})
        for name, value in phase_fields.items():
            data_vars[name] = (("phase",) + dims + meta[name]["tail"], value,
                               {"units": meta[name]["units"],
                                "long_name": meta[name]["long_name"]})
        if include_frames and self._keep and self._frames:
            coords["time"] = ("frame", self.times, {"units": "s", "long_name": "frame time"})
            for name in new_accumulators(self._frames[0]):
                meta = FIELD_META[name]
                data_vars[f"{name}_frames"] = (("frame",) + dims + meta["tail"],
                                               self.frame_series(name),
                                               {"units": meta["units"],
                                                "long_name": meta["long_name"] + ", per frame"})
        return xr.Dataset(data_vars, coords=coords, attrs=self.attrs())
