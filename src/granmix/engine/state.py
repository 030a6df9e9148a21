"""Particle state as structure-of-arrays (float64), and rigid groups of frozen particles.

Frozen particles (wall grains) are never integrated and have infinite mass in contacts
(``inv_mass = 0`` so ``m* = 1/(1/m_i + 0) = m_i``); they move with their own (imposed)
velocity, which a :class:`RigidGroup` sets for all its members.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granmix.core.errors import InputError

GROUP_NONE = -1


@dataclass
class State:
    """Per-particle arrays (N particles), SI units.

    Attributes
    ----------
    position, velocity, omega : (N, 3) [m], [m/s], [rad/s]
    radius, mass : (N,) [m], [kg]
    phase : int32 (N,) phase index into the mixture
    frozen : bool (N,) wall grains (imposed motion, infinite mass)
    id : int64 (N,) stable identifiers
    group : int32 (N,) rigid-group index or -1
    """

    position: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    phase: np.ndarray
    frozen: np.ndarray
    id: np.ndarray
    group: np.ndarray

    def __post_init__(self):
        n = len(self.radius)
        spec = (("position", np.float64, (n, 3)), ("velocity", np.float64, (n, 3)),
                ("omega", np.float64, (n, 3)), ("radius", np.float64, (n,)),
                ("mass", np.float64, (n,)), ("phase", np.int32, (n,)),
                ("frozen", np.bool_, (n,)), ("id", np.int64, (n,)), ("group", np.int32, (n,)))
        for name, dtype, shape in spec:
            a = np.ascontiguousarray(np.asarray(getattr(self, name)), dtype=dtype)
            if a.shape != shape:
                raise InputError(f"state.{name}", f"shape {a.shape}", f"shape {shape}")
            setattr(self, name, a.copy())
        for name in ("position", "velocity", "omega", "radius", "mass"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise InputError(f"state.{name}", "non-finite entries", "finite numbers")
        if np.any(self.radius <= 0) or np.any(self.mass <= 0):
            raise InputError("state.radius/mass", "entries <= 0", "> 0")
        if len(np.unique(self.id)) != n:
            raise InputError("state.id", "duplicates", "distinct ids")
        if np.any(self.phase < 0):
            raise InputError("state.phase", int(self.phase.min()), ">= 0")
        if np.any((self.group != GROUP_NONE) & ~self.frozen):
            raise InputError("state.group", "a free particle in a rigid group",
                             "rigid groups of frozen particles only")

    def __len__(self) -> int:
        return len(self.radius)

    @property
    def inv_mass(self) -> np.ndarray:
        """1/m for free particles, 0 for frozen ones [1/kg]."""
        return np.where(self.frozen, 0.0, 1.0 / self.mass)

    @property
    def inv_inertia(self) -> np.ndarray:
        """1/I with I = 2/5 m r^2 (solid sphere), 0 for frozen particles [1/(kg m^2)]."""
        return np.where(self.frozen, 0.0, 1.0 / (0.4 * self.mass * self.radius**2))

    @classmethod
    def from_arrays(cls, position, radius, *, density=None, mass=None, phase=None,
                    velocity=None, omega=None, frozen=None, ids=None, group=None) -> State:
        """Build a state; give ``mass`` [kg] or ``density`` [kg/m^3] (scalar or per particle).

        Missing arrays default to zeros (velocity, omega, phase), False (frozen),
        ``arange(N)`` (ids) and -1 (group).
        """
        position = np.asarray(position, dtype=np.float64).reshape(-1, 3)
        n = len(position)
        radius = np.broadcast_to(np.asarray(radius, dtype=np.float64), (n,))
        if (mass is None) == (density is None):
            raise InputError("state.mass/density", "both or neither", "exactly one of them")
        if mass is None:
            mass = np.broadcast_to(np.asarray(density, dtype=np.float64), (n,)) * (
                4.0 / 3.0 * math.pi * radius**3)
        mass = np.broadcast_to(np.asarray(mass, dtype=np.float64), (n,))
        z3 = np.zeros((n, 3))
        return cls(position=position,
                   velocity=z3 if velocity is None else velocity,
                   omega=z3 if omega is None else omega,
                   radius=radius, mass=mass,
                   phase=np.zeros(n, np.int32) if phase is None else
                   np.broadcast_to(np.asarray(phase), (n,)),
                   frozen=np.zeros(n, bool) if frozen is None else
                   np.broadcast_to(np.asarray(frozen), (n,)),
                   id=np.arange(n, dtype=np.int64) if ids is None else ids,
                   group=np.full(n, GROUP_NONE, np.int32) if group is None else
                   np.broadcast_to(np.asarray(group), (n,)))

    @classmethod
    def from_mixture(cls, position, phase, mixture, **kwargs) -> State:
        """Build a state whose radius and density come from each particle's mixture phase."""
        phase = np.asarray(phase, dtype=np.int32)
        if phase.size and (phase.min() < 0 or phase.max() >= mixture.n_phases):
            raise InputError("state.phase", int(phase.max()), f"[0, {mixture.n_phases - 1}]")
        r = np.array([p.radius for p in mixture.phases])[phase]
        rho = np.array([p.density for p in mixture.phases])[phase]
        return cls.from_arrays(position, r, density=rho, phase=phase, **kwargs)


SERVO_MODES = ("damped", "proportional", "relative")


@dataclass
class PressureServo:
    """Force-controlled y motion of a rigid group (a top plate, docs/cells.md#top-plate-servo).

    The external load is ``F_ext = direction * pressure * area`` along y (``direction = -1``
    pushes a top plate down onto the grains). Three laws (docs/servo.md):

    - ``"damped"`` (default): damped rigid-body equation
      ``M dv_y/dt = F_y,contacts + F_ext - c v_y`` with ``M`` = ``mass`` (default: the plate's
      particle mass) and ``c`` = ``damping`` (default: critical damping of the plate on
      ``n_members`` grain contacts, ``c = 2 sqrt(M n_members k_n)``). Over a window the mean
      contact force misses ``-F_ext`` by ``c <v_y>``: the gap's drift biases the pressure.
    - ``"proportional"``: ``v_y = (F_y,contacts + F_ext) / c`` (``c`` = ``damping`` [kg/s],
      default ``sqrt(M n_members k_n)``, so the plate's response time is ~ t_c).
    - ``"relative"``: damping relative to the running mean ``u`` of the plate's velocity,
      plus an optional damping ``c_s`` relative to rest,

          M dv_y/dt = F_y,contacts + F_ext - c (v_y - u) - c_s v_y,    tau du/dt = v_y - u,

      with ``mass`` M [kg], ``damping`` c [kg/s] and ``filter_time`` tau [s] all given and
      ``slow_damping`` c_s [kg/s] (default 0). Its force-to-velocity admittance is
      ``1 / (i w M + c i w tau / (1 + i w tau) + c_s)``: fast motion (w >> 1/tau: collisions,
      a plate grain riding over a bed grain) meets the damper c (an impulse J moves the plate
      by J / c and dies out in M / c); slow motion (w << 1/tau: dilatancy, the bed's
      breathing) is that of a mass M + c tau under the load with the damper c_s only. On a bed
      of stiffness K the slow mode is a damped oscillator of ratio
      ``c_s / (2 sqrt(K (M + c tau)))``: c_s sets it (critical on the softest bed the cell
      expects), c (with tau) the rattling. Why it is safe: (1) it is passive: the servo's
      force removes power ``(c w^2 tau^2 / (1 + w^2 tau^2) + c_s) |v(w)|^2 >= 0`` at every
      frequency, so besides the load's own work (F_ext dy, zero on average in steady state) it
      can only take energy out of the bed, and a passive body on a dissipative bed is stable
      at any bed stiffness (dense or collisional, no gain to retune); (2) over a window T the
      mean contact force misses ``-F_ext`` by ``(M dv_y + c tau du + c_s dy) / T``: changes of
      momentum and of the gap, zero on average in steady state (a fluctuation falling as
      1/T, no bias); (3) the update is implicit in both dampers (stable for any c dt / M)
      and u relaxes exactly (``1 - exp(-dt / tau)``). Choose M / c and tau between the
      contact time and the shear time 1/gammadot (the cell's defaults: docs/servo.md).

    Every law's steady state has ``F_y,contacts = -F_ext`` on average, i.e. the grains push
    on the plate with ``pressure * area``.
    """

    pressure: float
    area: float
    direction: float = -1.0
    mode: str = "damped"
    mass: float | None = None
    damping: float | None = None
    filter_time: float | None = None
    slow_damping: float = 0.0

    def __post_init__(self):
        if self.mode not in SERVO_MODES:
            raise InputError("servo.mode", self.mode, " | ".join(map(repr, SERVO_MODES)))
        if self.mode == "relative":
            for name in ("mass", "damping", "filter_time"):
                value = getattr(self, name)
                if value is None or not (value > 0 and math.isfinite(value)):
                    raise InputError(f"servo.{name}", value,
                                     "a finite value > 0 (kg, kg/s, s) for mode 'relative'")
        if not (self.slow_damping >= 0 and math.isfinite(self.slow_damping)):
            raise InputError("servo.slow_damping", self.slow_damping, "a finite value >= 0 kg/s")
        if not (self.pressure >= 0 and self.area > 0):
            raise InputError("servo.pressure/area", (self.pressure, self.area),
                             "pressure >= 0 Pa, area > 0 m^2")
        if self.direction not in (-1.0, 1.0, -1, 1):
            raise InputError("servo.direction", self.direction, "-1 or +1")


@dataclass
class RigidGroup:
    """A group of frozen particles moving as one body (``state.group == index``).

    Attributes
    ----------
    name : frame keys ``<name>_y``, ``<name>_force``, ``<name>_velocity``
    velocity : (3,) imposed velocity [m/s] (the y part is ignored when a servo drives y)
    servo : optional :class:`PressureServo` for the y motion
    """

    name: str
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    servo: PressureServo | None = None


@dataclass
class BoxServo:
    """Constant-pressure Lees-Edwards box (docs/cells.md#box-servo, bulk alternative).

    Each step the box measures ``sigma_yy = (sum m v_y^2 - sum f_y b_y) / V`` and rescales its
    height affinely with ``d ln Ly / dt = (sigma_yy - pressure) / (modulus * time_constant)``
    (a Berendsen-type barostat on one axis). Defaults: ``modulus = 10 P`` [Pa] and
    ``time_constant = 50 t_c`` [s]: a gas at phi = 0.5 compacts within about a strain unit
    at I = 0.05 and the dense sheared flow then holds sigma_yy = P within 1-2 % over
    windows of ~ 0.3 strain (N = 216, tests/engine). A dense flow responds much faster than
    ``time_constant`` (its modulus is ~1e3 P); give a larger modulus if sigma_yy rings.
    The measured sigma_yy fluctuates from step to step; its time average holds the target.
    """

    pressure: float
    time_constant: float | None = None
    modulus: float | None = None

    def __post_init__(self):
        if not self.pressure > 0:
            raise InputError("box_servo.pressure", self.pressure, "> 0 Pa")
        for name in ("time_constant", "modulus"):
            v = getattr(self, name)
            if v is not None and not v > 0:
                raise InputError(f"box_servo.{name}", v, "> 0")
