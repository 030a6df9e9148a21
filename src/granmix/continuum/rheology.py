"""The local rheology a continuum flow is solved with: mu(I), phi(I), a grain size and density.

A :class:`LocalRheology` holds the six parameters of the paper's laws (eqs. 8-9,
:class:`granmix.rheology.model.RheologyParams`), the mixture's volume-mean diameter D43 [m] and
volume-weighted intrinsic density rho_s [kg/m^3] (the inertial number is built on them, paper
sec. III), and optionally a constant solid fraction that replaces phi(I) (the textbook Bagnold
case). Sources (docs/continuum.md, "Where the laws come from"):

- :func:`from_mixture`: the paper's closed-form laws for any mixture (eqs. 10-33);
- :func:`from_fit`: the parameters of a ``granmix fit`` output (``fit.json``);
- :func:`from_calibration`: the hook for a calibration file of re-derived coefficients: it asks
  ``granmix.rheology.calibration`` (when that module exists) for the parameters of the mixture.

Inverse law used by the solvers: for |mu| in [mu1, mu2) eq. (8) solved for I gives
``I(mu) = I0 (mu - mu1) / (mu2 - mu)``; below mu1 the material does not flow (I = 0).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from granmix.core.errors import InputError
from granmix.materials.mixture import Mixture
from granmix.rheology.model import (
    PARAM_NAMES,
    I_of_mu,
    RheologyParams,
    check_params,
    mixture_params,
)


@dataclass(frozen=True)
class LocalRheology:
    """mu(I) and phi(I) with the scales that turn I into a shear rate.

    Attributes
    ----------
    params : RheologyParams
        mu1, mu2, I0 (eq. 8) and phic, a, gamma (eq. 9), dimensionless.
    d : float
        Grain diameter in I = gammadot d / sqrt(P / rho_s): the mixture's D43 [m].
    rho_s : float
        Intrinsic (grain) density [kg/m^3].
    phi_constant : float or None
        If set, the solid fraction everywhere [-] instead of phi(I).
    source : str
        Where the parameters came from (written into the output's attributes).
    """

    params: RheologyParams
    d: float
    rho_s: float
    phi_constant: float | None = None
    source: str = ""

    def __post_init__(self):
        if not (math.isfinite(self.d) and self.d > 0):
            raise InputError("rheology.d", self.d, "> 0 m")
        if not (math.isfinite(self.rho_s) and self.rho_s > 0):
            raise InputError("rheology.rho_s", self.rho_s, "> 0 kg/m^3")
        if self.phi_constant is not None and not 0.0 < self.phi_constant < 0.74:
            raise InputError("--phi", self.phi_constant, "in (0, 0.74)")
        check_params(self.params)

    def with_constant_phi(self, phi: float | None) -> LocalRheology:
        return replace(self, phi_constant=None if phi is None else float(phi))

    def inertial_number(self, mu) -> np.ndarray:
        """I(|mu|) = I0 (|mu| - mu1) / (mu2 - |mu|) for mu1 <= |mu| < mu2, 0 below mu1 [-].

        Raises InputError-free: |mu| >= mu2 gives inf (no steady flow; the caller says so).
        """
        p = self.params
        return I_of_mu(np.abs(np.asarray(mu, float)), p.mu1, p.mu2, p.I0)

    def solid_fraction(self, I) -> np.ndarray:
        """phi(I) = phic - a I^gamma (eq. 9), or the constant phi [-]."""
        I = np.asarray(I, float)
        if self.phi_constant is not None:
            return np.full(I.shape, self.phi_constant)
        return self.params.phi(I)

    def attrs(self) -> dict:
        out = {f"law_{k}": float(v) for k, v in self.params.as_dict().items()}
        out.update({"D43": self.d, "D43_units": "m", "rho_s": self.rho_s,
                    "rho_s_units": "kg m-3", "law_source": self.source,
                    "phi_law": "constant" if self.phi_constant is not None
                    else "phi(I) = phic - a I^gamma (eq. 9)"})
        if self.phi_constant is not None:
            out["phi_constant"] = self.phi_constant
        return out


def from_mixture(mixture: Mixture, **model_options) -> LocalRheology:
    """The paper's closed-form laws of ``mixture`` (granmix.rheology.model.mixture_params)."""
    params = mixture_params(mixture, **model_options)
    return LocalRheology(params, mixture.D43, mixture.rho_s, source="paper closed-form laws")


def from_fit(path, mixture: Mixture) -> LocalRheology:
    """The parameters of a ``granmix fit`` output (``{"mu1": {"value": ...}, ...}``).

    ``mixture`` gives D43 and rho_s (the fit was made on the inertial number built on them).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError("--fit", str(path), f"a readable fit.json ({exc})") from None
    values = {}
    for name in PARAM_NAMES:
        entry = data.get(name) if isinstance(data, dict) else None
        value = entry.get("value") if isinstance(entry, dict) else None
        if not isinstance(value, (int, float)) or not math.isfinite(value):
            raise InputError(f"--fit {path.name}: {name}", value,
                             "a fitted value (a fit.json written by granmix fit)")
        values[name] = float(value)
    return LocalRheology(RheologyParams(**values), mixture.D43, mixture.rho_s,
                         source=f"granmix fit ({path})")


def from_calibration(path, mixture: Mixture) -> LocalRheology:
    """The closed-form laws of a calibration file (``granmix calibrate``; its schema and version
    check: docs/calibration.md) evaluated for ``mixture``."""
    from granmix.rheology.calibration_file import load_laws

    params = mixture_params(mixture, laws=load_laws(path))
    check_params(params, mixture.summary())
    return LocalRheology(params, mixture.D43, mixture.rho_s, source=f"calibration ({path})")
