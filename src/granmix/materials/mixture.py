"""A mixture of phases by volume fraction, and its statistics (docs/model.md#mixture-statistics).

Statistics follow the paper: D43 = sum d^4 / sum d^3 over particles, rho_s and mu_p,mix volume
weighted, and the polydispersity delta and skewness S of the NUMBER distribution of radii
(Ogarko & Luding 2012; docs/model.md#mixture-statistics explains the choice;
``psd_weighting="volume"`` is the option).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from granmix.core.errors import InputError
from granmix.materials.phase import (
    DEFAULT_DENSITY,
    DEFAULT_FRICTION,
    DEFAULT_RESTITUTION,
    Phase,
    check_range,
)

FRACTION_SUM_TOLERANCE = 1e-9
# Diameters that differ by less than this fraction of the largest are one size: a mixture whose
# phases differ only in density or friction has delta = S = 0 exactly, whatever the rounding of
# its moments (docs/model.md#size-corrections).
SAME_SIZE_TOLERANCE = 1e-9
PSDWeighting = Literal["number", "volume"]


@dataclass(frozen=True)
class Mixture:
    """Phases with volume fractions eps_i (sum 1 within 1e-9).

    Use :meth:`normalised` to rescale fractions that do not sum to one, and
    :meth:`from_diameters` to build a mixture from an explicit list of grain diameters.
    """

    phases: tuple[Phase, ...]
    fractions: tuple[float, ...]

    def __post_init__(self):
        phases = tuple(self.phases)
        if len(phases) == 0:
            raise InputError("mixture.phases", [], "at least one phase")
        if len(self.fractions) != len(phases):
            raise InputError("mixture.fractions", list(self.fractions),
                             f"one fraction per phase ({len(phases)})")
        fr = tuple(check_range(f"phase[{k}].fraction", f, 0.0, 1.0)
                   for k, f in enumerate(self.fractions))
        total = math.fsum(fr)
        if abs(total - 1.0) > FRACTION_SUM_TOLERANCE:
            raise InputError("mixture.fractions", list(fr),
                             f"fractions summing to 1 within {FRACTION_SUM_TOLERANCE:g} "
                             f"(sum is {total:.12g}; to rescale them set normalise = true "
                             f"in [mixture], or pass --normalise)")
        if not any(f > 0 for f in fr):
            raise InputError("mixture.fractions", list(fr), "at least one fraction > 0")
        object.__setattr__(self, "phases", phases)
        object.__setattr__(self, "fractions", fr)

    # ----------------------------------------------------------------- constructors
    @classmethod
    def monodisperse(cls, phase: Phase | None = None) -> Mixture:
        """A one-phase mixture (default: the paper's 5 mm, 1050 kg/m^3, mu_p = 0.53 grain)."""
        return cls((phase or Phase(),), (1.0,))

    @classmethod
    def normalised(cls, phases: Sequence[Phase], fractions: Sequence[float]) -> Mixture:
        """Build a mixture after rescaling non-negative fractions to sum to one."""
        fr = [check_range(f"phase[{k}].fraction", f, 0.0, math.inf)
              for k, f in enumerate(fractions)]
        total = math.fsum(fr)
        if not total > 0:
            raise InputError("mixture.fractions", list(fractions), "at least one fraction > 0")
        return cls(tuple(phases), tuple(f / total for f in fr))

    @classmethod
    def from_diameters(cls, diameters: Sequence[float], *, density: float = DEFAULT_DENSITY,
                       friction: float = DEFAULT_FRICTION,
                       restitution: float = DEFAULT_RESTITUTION) -> Mixture:
        """A mixture from an explicit list of grain diameters [m] (a sampled or measured PSD).

        Grains of identical diameter form one phase; the volume fraction of a phase is its share
        of the total grain volume, so every statistic equals the one computed over the list.
        """
        d = np.asarray(diameters, dtype=np.float64).ravel()
        if d.size == 0:
            raise InputError("diameters", [], "at least one diameter")
        if not np.all(np.isfinite(d)) or np.any(d <= 0):
            bad = d[~(np.isfinite(d) & (d > 0))][0]
            raise InputError("diameters", float(bad), "finite numbers > 0 m")
        uniq, counts = np.unique(d, return_counts=True)
        vol = counts * uniq**3
        eps = vol / vol.sum()
        phases = tuple(Phase(float(u), density, friction, restitution, name=f"d{k}")
                       for k, u in enumerate(uniq))
        # Fractions are renormalised in floating point so they sum to 1 within tolerance.
        return cls.normalised(phases, eps.tolist())

    @classmethod
    def from_diameter_file(cls, path, **kwargs) -> Mixture:
        """Read one diameter per line [m] (``#`` comments allowed) and call from_diameters."""
        try:
            d = np.loadtxt(path, comments="#", ndmin=1)
        except (OSError, ValueError) as exc:
            raise InputError("diameter_file", str(path), f"a readable file of numbers ({exc})") \
                from None
        return cls.from_diameters(d, **kwargs)

    # ----------------------------------------------------------------- statistics
    @property
    def n_phases(self) -> int:
        return len(self.phases)

    @property
    def volume_fractions(self) -> np.ndarray:
        """eps_i [-]."""
        return np.array(self.fractions)

    @property
    def diameters(self) -> np.ndarray:
        """d_i [m]."""
        return np.array([p.diameter for p in self.phases])

    @property
    def number_fractions(self) -> np.ndarray:
        """n_i = (eps_i / d_i^3) / sum_k (eps_k / d_k^3) [-]."""
        w = self.volume_fractions / self.diameters**3
        return w / w.sum()

    @property
    def D43(self) -> float:
        """Volume-mean diameter sum d^4 / sum d^3 = sum eps_i d_i [m] (paper eq. 5)."""
        return float(np.dot(self.volume_fractions, self.diameters))

    @property
    def d_min(self) -> float:
        return float(self.diameters[self.volume_fractions > 0].min())

    @property
    def d_max(self) -> float:
        return float(self.diameters[self.volume_fractions > 0].max())

    @property
    def rho_s(self) -> float:
        """Volume-weighted intrinsic density sum eps_i rho_i [kg/m^3] (paper sec. III)."""
        return float(np.dot(self.volume_fractions, [p.density for p in self.phases]))

    @property
    def mu_p(self) -> float:
        """Volume-weighted particle friction mu_p,mix = sum eps_i mu_p,i [-]."""
        return float(np.dot(self.volume_fractions, [p.friction for p in self.phases]))

    @property
    def is_single_size(self) -> bool:
        """True when every phase has the same diameter (within SAME_SIZE_TOLERANCE relative)."""
        d = self.diameters
        return float(d.max() - d.min()) <= SAME_SIZE_TOLERANCE * float(d.max())

    def radius_moments(self, weighting: PSDWeighting = "number") -> tuple[float, float, float]:
        """(<r>, <dr^2>, <dr^3>) with dr = r - <r>, over the number (default) or volume PSD.

        A single-size mixture has <dr^2> = <dr^3> = 0 exactly (not round-off).
        """
        if weighting == "number":
            w = self.number_fractions
        elif weighting == "volume":
            w = self.volume_fractions
        else:
            raise InputError("psd_weighting", weighting, "'number' or 'volume'")
        r = 0.5 * self.diameters
        mean = float(np.dot(w, r))
        if self.is_single_size:
            return mean, 0.0, 0.0
        dr = r - mean
        return mean, float(np.dot(w, dr**2)), float(np.dot(w, dr**3))

    def polydispersity(self, weighting: PSDWeighting = "number") -> float:
        """delta = sqrt(<dr^2>) / <r> [-] (paper sec. II, after Gu et al. 2017)."""
        mean, m2, _ = self.radius_moments(weighting)
        return math.sqrt(max(m2, 0.0)) / mean

    def skewness(self, weighting: PSDWeighting = "number") -> float:
        """S = <dr^3> / <dr^2>^(3/2) [-]; defined as 0 for a single-size set."""
        mean, m2, m3 = self.radius_moments(weighting)
        # Also 0 where the spread is below round-off of <r> (a phase of vanishing fraction):
        # S enters the model only as S delta^2, which is 0 there anyway.
        if m2 <= (1e-12 * mean) ** 2:
            return 0.0
        return m3 / m2**1.5

    def summary(self, weighting: PSDWeighting = "number") -> dict[str, float]:
        """The statistics the model needs, SI units: D43, rho_s, mu_p, delta, S."""
        return {
            "D43": self.D43,
            "rho_s": self.rho_s,
            "mu_p": self.mu_p,
            "delta": self.polydispersity(weighting),
            "S": self.skewness(weighting),
        }
