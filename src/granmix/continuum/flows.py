"""Steady, fully developed 1-D flows with a local mu(I)-phi(I) rheology (docs/continuum.md).

Coordinates as the DEM cells: x = flow, y = across the bed (0 at the bottom, H at the top),
gravity of magnitude g tilted by the angle theta from -y towards +x, g = g (sin theta, -cos theta).
Momentum balance of the slab between y and the top (no x-gradients, steady):

    P(y)   = P_top   + rho_s g cos(theta) m(y),   m(y) = int_y^H phi dy'    [Pa]
    tau(y) = tau_top + rho_s g sin(theta) m(y)                              [Pa]

with P the normal stress sigma_yy (the local rheology takes the normal stresses equal) and tau
the shear stress sigma_xy that the material above y exerts on the material below. The local
rheology closes it: mu = tau / P, I = I(mu) (eq. 8 inverted), phi = phi(I) (eq. 9), and the shear
rate gammadot = I sqrt(P / rho_s) / d; the velocity u(y) = int_0^y gammadot (no slip at y = 0).
phi enters m(y): the profile is found by fixed-point iteration on phi.

- :func:`slope_flow`: a layer of thickness H on a rough base with a free surface
  (P_top = tau_top = 0): mu = tan(theta) everywhere, so I and phi are uniform and
  u(y) = (2/3) (I / d) sqrt(phi g cos theta) (H^(3/2) - (H - y)^(3/2)) (Bagnold profile).
- :func:`plane_shear`: between a fixed bottom plate and a top plate at normal stress P moving at
  V; the top shear stress tau_top is the root of int_0^H gammadot dy = V (bisection: the plate
  velocity grows monotonically with tau_top).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from granmix.continuum.rheology import LocalRheology
from granmix.core.errors import GranmixError, InputError

DEFAULT_POINTS = 2001
G_EARTH = 9.81  # [m/s^2]
_PHI_TOL = 1e-13  # fixed-point tolerance on phi [-]
_PHI_ITERATIONS = 200
_BISECTIONS = 200


class NoSteadyFlow(GranmixError, ValueError):
    """The requested flow has no steady solution (too steep, or the stress ratio above mu2)."""


@dataclass(frozen=True, eq=False)
class FlowProfile:
    """Profiles of one steady flow, SI units; arrays over the points ``y``."""

    geometry: str
    y: np.ndarray  # [m]
    velocity: np.ndarray  # u_x [m/s]
    shear_rate: np.ndarray  # du/dy [1/s]
    phi: np.ndarray  # [-]
    I: np.ndarray  # [-]
    mu: np.ndarray  # tau / P [-]
    P: np.ndarray  # sigma_yy [Pa]
    tau: np.ndarray  # sigma_xy [Pa]
    rheology: LocalRheology
    inputs: dict = field(default_factory=dict)

    @property
    def height(self) -> float:
        return float(self.y[-1] - self.y[0])

    @property
    def flow_rate(self) -> float:
        """Volume flow rate per unit width Q = int u dy [m^2/s]."""
        return float(np.trapezoid(self.velocity, self.y))

    @property
    def mass_flow_rate(self) -> float:
        """Mass flow rate per unit width int rho_s phi u dy [kg/(m s)]."""
        return float(np.trapezoid(self.rheology.rho_s * self.phi * self.velocity, self.y))

    def summary(self) -> dict:
        return {"geometry": self.geometry, "height": self.height,
                "flow_rate": self.flow_rate, "mass_flow_rate": self.mass_flow_rate,
                "top_velocity": float(self.velocity[-1]),
                "mean_velocity": self.flow_rate / self.height,
                "tau_top": float(self.tau[-1]), "tau_bottom": float(self.tau[0]),
                "P_top": float(self.P[-1]), "P_bottom": float(self.P[0]),
                **self.inputs, **self.rheology.attrs()}

    def to_dataset(self) -> xr.Dataset:
        """The profiles as an xarray.Dataset laid out like ``granmix cg``'s profiles.nc
        (``velocity`` and ``stress`` as vector / tensor fields, units in attributes)."""
        n = self.y.size
        vel = np.zeros((n, 3))
        vel[:, 0] = self.velocity
        stress = np.zeros((n, 3, 3))
        for k in range(3):
            stress[:, k, k] = self.P
        stress[:, 0, 1] = stress[:, 1, 0] = self.tau
        rho_s = self.rheology.rho_s
        t = {"units": "1"}
        data = {
            "velocity": (("y", "i"), vel, {"units": "m s-1", "long_name": "velocity"}),
            "gammadot": ("y", self.shear_rate, {"units": "s-1", "long_name": "shear rate du/dy"}),
            "phi": ("y", self.phi, {**t, "long_name": "solid fraction"}),
            "I": ("y", self.I, {**t, "long_name": "inertial number gammadot d / sqrt(P/rho_s)"}),
            "mu": ("y", self.mu, {**t, "long_name": "stress ratio tau / P"}),
            "P": ("y", self.P, {"units": "Pa", "long_name": "pressure sigma_yy"}),
            "tau": ("y", self.tau, {"units": "Pa", "long_name": "shear stress sigma_xy"}),
            "stress": (("y", "i", "j"), stress,
                       {"units": "Pa", "long_name": "stress, compression positive"}),
            "rho": ("y", rho_s * self.phi, {"units": "kg m-3", "long_name": "bulk density"}),
        }
        coords = {"y": ("y", self.y, {"units": "m", "long_name": "height above the base"}),
                  "i": ("i", ["x", "y", "z"]), "j": ("j", ["x", "y", "z"])}
        attrs = {k: v for k, v in self.summary().items() if v is not None}
        attrs.update({"flow_rate_units": "m2 s-1", "mass_flow_rate_units": "kg m-1 s-1",
                      "solver": "granmix.continuum (steady 1-D, local mu(I)-phi(I))"})
        return xr.Dataset(data, coords=coords, attrs=attrs)


def _check_positive(name: str, value: float, unit: str) -> float:
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise InputError(name, value, f"> 0 {unit}")
    return value


def _grid(height: float, n_points: int) -> np.ndarray:
    if int(n_points) < 11:
        raise InputError("--points", n_points, ">= 11")
    return np.linspace(0.0, height, int(n_points))


def _overburden(y: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """m(y) = int_y^H phi dy' by the trapezoid rule [m]."""
    seg = 0.5 * (phi[1:] + phi[:-1]) * np.diff(y)
    return np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])


def _column(law: LocalRheology, y, p_top, tau_top, g, theta):
    """Stresses, I and phi of the column for given top stresses (fixed point on phi)."""
    gx, gy = law.rho_s * g * math.sin(theta), law.rho_s * g * math.cos(theta)
    phi = law.solid_fraction(np.zeros_like(y))
    for _ in range(_PHI_ITERATIONS):
        m = _overburden(y, phi)
        P = p_top + gy * m
        tau = tau_top + gx * m
        with np.errstate(divide="ignore", invalid="ignore"):
            # at a free surface (P = 0) mu is the limit tau / P -> tan(theta)
            mu = np.where(P > 0, tau / np.where(P > 0, P, 1.0), math.tan(theta))
        I = law.inertial_number(mu)
        if not np.all(np.isfinite(I)):
            return P, tau, mu, I, phi
        new = law.solid_fraction(I)
        if np.max(np.abs(new - phi)) < _PHI_TOL:
            phi = new
            break
        phi = new
    else:
        raise GranmixError("continuum: the solid-fraction iteration did not converge")
    m = _overburden(y, phi)
    return p_top + gy * m, tau_top + gx * m, mu, I, phi


def _velocity(law: LocalRheology, y, P, I, mu):
    rate = np.sign(mu) * I * np.sqrt(np.maximum(P, 0.0) / law.rho_s) / law.d
    seg = 0.5 * (rate[1:] + rate[:-1]) * np.diff(y)
    return rate, np.concatenate([[0.0], np.cumsum(seg)])


def slope_flow(law: LocalRheology, *, height: float, angle_deg: float, g: float = G_EARTH,
               n_points: int = DEFAULT_POINTS) -> FlowProfile:
    """A layer of thickness ``height`` [m] down a rough slope of ``angle_deg`` [deg].

    Steady only for atan(mu1) < theta < atan(mu2); outside, :class:`NoSteadyFlow` says why.
    """
    height = _check_positive("--height", height, "m")
    g = _check_positive("--gravity", g, "m/s^2")
    if not 0.0 < float(angle_deg) < 90.0:
        raise InputError("--angle", angle_deg, "in (0, 90) degrees")
    theta = math.radians(float(angle_deg))
    p = law.params
    lo, hi = math.degrees(math.atan(p.mu1)), math.degrees(math.atan(p.mu2))
    if math.tan(theta) <= p.mu1:
        raise NoSteadyFlow(f"--angle: got {angle_deg!r}, allowed > atan(mu1) = {lo:.3f} deg: "
                           f"below the friction angle the layer does not flow (mu1 = "
                           f"{p.mu1:.4g})")
    if math.tan(theta) >= p.mu2:
        raise NoSteadyFlow(f"--angle: got {angle_deg!r}, allowed < atan(mu2) = {hi:.3f} deg: "
                           f"steeper than that the layer accelerates (no steady flow, mu2 = "
                           f"{p.mu2:.4g})")
    y = _grid(height, n_points)
    P, tau, mu, I, phi = _column(law, y, 0.0, 0.0, g, theta)
    rate, u = _velocity(law, y, P, I, mu)
    return FlowProfile("slope", y, u, rate, phi, I, mu, P, tau, law,
                       {"angle_deg": float(angle_deg), "gravity": g})


def bagnold_velocity(y, *, height: float, angle_deg: float, I: float, phi: float, d: float,
                     g: float = G_EARTH) -> np.ndarray:
    """Closed-form Bagnold profile u(y) = (2/3)(I/d) sqrt(phi g cos theta)
    (H^(3/2) - (H - y)^(3/2)) [m/s] of a layer with uniform I and phi."""
    c = math.cos(math.radians(angle_deg))
    y = np.asarray(y, float)
    return (2.0 / 3.0) * (I / d) * math.sqrt(phi * g * c) * (height**1.5 - (height - y) ** 1.5)


def plane_shear(law: LocalRheology, *, pressure: float, top_speed: float, height: float,
                g: float = 0.0, angle_deg: float = 0.0,
                n_points: int = DEFAULT_POINTS) -> FlowProfile:
    """Shear between a fixed bottom plate and a top plate at normal stress ``pressure`` [Pa]
    moving at ``top_speed`` [m/s], gap ``height`` [m]; gravity ``g`` [m/s^2] tilted by
    ``angle_deg`` from -y towards +x (0: across the bed; g = 0: simple shear)."""
    pressure = _check_positive("--pressure", pressure, "Pa")
    top_speed = _check_positive("--speed", top_speed, "m/s")
    height = _check_positive("--height", height, "m")
    g = float(g)
    if not (math.isfinite(g) and g >= 0):
        raise InputError("--gravity", g, ">= 0 m/s^2")
    if not 0.0 <= float(angle_deg) < 90.0:
        raise InputError("--angle", angle_deg, "in [0, 90) degrees")
    theta = math.radians(float(angle_deg))
    y = _grid(height, n_points)
    mu2 = law.params.mu2

    def top_velocity(tau_top):
        P, tau, mu, I, phi = _column(law, y, pressure, tau_top, g, theta)
        if not np.all(np.isfinite(I)):
            return math.copysign(math.inf, tau_top + 1e-300), None
        rate, u = _velocity(law, y, P, I, mu)
        return u[-1], (P, tau, mu, I, phi, rate, u)

    # |mu| < mu2 everywhere brackets the root: the top stress lies within mu2 times the largest
    # normal stress, the top one plus the weight of a bed at random close packing
    p_max = pressure + law.rho_s * g * math.cos(theta) * law.params.phic * height
    lo, hi = -mu2 * p_max, mu2 * pressure
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        v, _ = top_velocity(mid)
        if v < top_speed:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-14 * max(abs(hi), abs(lo), 1.0):
            break
    v, fields = top_velocity(lo)
    if fields is None or not math.isclose(v, top_speed, rel_tol=1e-6):
        raise NoSteadyFlow(f"--speed: got {top_speed!r}, no steady solution with the stress "
                           f"ratio below mu2 = {mu2:.4g} everywhere (the bed would accelerate)")
    P, tau, mu, I, phi, rate, u = fields
    return FlowProfile("plane_shear", y, u, rate, phi, I, mu, P, tau, law,
                       {"pressure": pressure, "top_speed": top_speed, "gravity": g,
                        "angle_deg": float(angle_deg)})
