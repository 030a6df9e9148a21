"""A granular phase: one kind of grain (docs/model.md#mixture-statistics)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from granmix.core.errors import InputError

#: Paper defaults (docs/contact-law.md#per-pair-tables).
DEFAULT_DENSITY = 1050.0  # [kg/m^3]
DEFAULT_FRICTION = 0.53  # [-]
DEFAULT_RESTITUTION = 0.6  # [-]
DEFAULT_DIAMETER = 5e-3  # [m]


def check_positive(field: str, value: float, unit: str = "") -> float:
    """Return ``float(value)`` if finite and > 0, else raise :class:`InputError`."""
    v = _as_float(field, value)
    if not v > 0.0 or not math.isfinite(v):
        raise InputError(field, value, f"a finite number > 0{(' ' + unit) if unit else ''}")
    return v


def check_range(field: str, value: float, lo: float, hi: float, *, lo_open=False, hi_open=False,
                unit: str = "") -> float:
    """Return ``float(value)`` if it lies in the interval, else raise :class:`InputError`."""
    v = _as_float(field, value)
    ok_lo = v > lo if lo_open else v >= lo
    ok_hi = v < hi if hi_open else v <= hi
    if not (math.isfinite(v) or hi == math.inf) or not (ok_lo and ok_hi) or math.isnan(v):
        lb = "(" if lo_open else "["
        rb = ")" if hi_open else "]"
        hi_s = "inf" if hi == math.inf else f"{hi:g}"
        raise InputError(field, value, f"{lb}{lo:g}, {hi_s}{rb}{(' ' + unit) if unit else ''}")
    return v


def _as_float(field: str, value) -> float:
    if isinstance(value, bool):
        raise InputError(field, value, "a number")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InputError(field, value, "a number") from None


@dataclass(frozen=True)
class Phase:
    """One solid phase.

    Attributes
    ----------
    diameter : float [m], > 0
    density : float [kg/m^3], > 0 (intrinsic grain density rho)
    friction : float [-], >= 0 (particle-particle Coulomb coefficient mu_p)
    restitution : float [-], in (0, 1] (normal restitution e against its own kind)
    name : str, optional label
    """

    diameter: float = DEFAULT_DIAMETER
    density: float = DEFAULT_DENSITY
    friction: float = DEFAULT_FRICTION
    restitution: float = DEFAULT_RESTITUTION
    name: str = ""

    def __post_init__(self):
        label = f"phase[{self.name}]" if self.name else "phase"
        object.__setattr__(self, "diameter", check_positive(f"{label}.diameter", self.diameter,
                                                            "m"))
        object.__setattr__(self, "density", check_positive(f"{label}.density", self.density,
                                                           "kg/m^3"))
        object.__setattr__(self, "friction", check_range(f"{label}.friction", self.friction,
                                                         0.0, math.inf))
        object.__setattr__(self, "restitution", check_range(f"{label}.restitution",
                                                            self.restitution, 0.0, 1.0,
                                                            lo_open=True))

    @property
    def radius(self) -> float:
        """Radius d/2 [m]."""
        return 0.5 * self.diameter

    @property
    def volume(self) -> float:
        """Grain volume pi d^3 / 6 [m^3]."""
        return math.pi * self.diameter**3 / 6.0

    @property
    def mass(self) -> float:
        """Grain mass rho pi d^3 / 6 [kg]."""
        return self.density * self.volume
