"""The Frame: one instant of a particle system, the only type that crosses from the engine
(or a foreign engine's output read back) to snapshots, coarse graining and rheology.

Arrays are structure-of-arrays, float64 for real quantities, SI units. Frames are frozen
dataclasses holding read-only arrays; analysis code accepts any object with the same attributes.

Conventions (docs/cells.md): x = flow, y = gradient (wall-normal), z = vorticity; periodic in
x and z. A Lees-Edwards box is periodic in y too, with the image at ``y + Ly`` shifted by
``xy_offset`` in x (and moving with ``+ gammadot * Ly`` in x).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np


def _readonly(a, dtype, shape_tail=()) -> np.ndarray:
    arr = np.array(a, dtype=dtype, copy=True)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != tuple(shape_tail):
        raise ValueError(f"expected shape (n, {', '.join(map(str, shape_tail))}) got {arr.shape}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Box:
    """An orthogonal simulation box, possibly sheared (Lees-Edwards) in x across y.

    Attributes
    ----------
    lo, hi : ndarray (3,)
        Lower and upper corners [m].
    periodic : tuple of 3 bool
        Periodicity in x, y, z.
    xy_offset : float
        Lees-Edwards image offset [m]: the image of a particle across the upper y face is shifted
        by ``+xy_offset`` in x. Zero for a wall-bounded cell.
    shear_velocity : float
        Velocity jump across the y period [m/s] (``gammadot * Ly``); zero without Lees-Edwards.
    """

    lo: np.ndarray
    hi: np.ndarray
    periodic: tuple[bool, bool, bool] = (True, False, True)
    xy_offset: float = 0.0
    shear_velocity: float = 0.0

    def __post_init__(self):
        lo = np.array(self.lo, dtype=np.float64).reshape(3)
        hi = np.array(self.hi, dtype=np.float64).reshape(3)
        if np.any(hi <= lo):
            raise ValueError(f"box hi {hi} must exceed lo {lo} in every direction")
        lo.setflags(write=False)
        hi.setflags(write=False)
        object.__setattr__(self, "lo", lo)
        object.__setattr__(self, "hi", hi)
        object.__setattr__(self, "periodic", tuple(bool(p) for p in self.periodic))

    @property
    def lengths(self) -> np.ndarray:
        """Edge lengths (Lx, Ly, Lz) [m]."""
        return self.hi - self.lo

    @property
    def volume(self) -> float:
        """Box volume [m^3]."""
        return float(np.prod(self.lengths))


@dataclass(frozen=True)
class Particles:
    """Per-particle arrays of one frame (N particles).

    Attributes
    ----------
    id : int64 (N,)        stable particle identifiers
    phase : int32 (N,)     phase index into the mixture (walls carry their material's phase)
    radius : (N,) [m]
    mass : (N,) [kg]
    position : (N, 3) [m]
    velocity : (N, 3) [m/s]
    omega : (N, 3) [rad/s]  angular velocity
    frozen : bool (N,)     True for wall particles (infinite mass, imposed motion)
    """

    id: np.ndarray
    phase: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    frozen: np.ndarray

    def __post_init__(self):
        for name, dtype, tail in (
            ("id", np.int64, ()),
            ("phase", np.int32, ()),
            ("radius", np.float64, ()),
            ("mass", np.float64, ()),
            ("position", np.float64, (3,)),
            ("velocity", np.float64, (3,)),
            ("omega", np.float64, (3,)),
            ("frozen", np.bool_, ()),
        ):
            object.__setattr__(self, name, _readonly(getattr(self, name), dtype, tail))
        n = len(self.id)
        for name in ("phase", "radius", "mass", "position", "velocity", "omega", "frozen"):
            if len(getattr(self, name)) != n:
                rows = len(getattr(self, name))
                raise ValueError(f"particles.{name} has {rows} rows, id has {n}")

    def __len__(self) -> int:
        return len(self.id)

    @property
    def volume(self) -> np.ndarray:
        """Sphere volumes 4/3 pi r^3 [m^3]."""
        return (4.0 / 3.0) * np.pi * self.radius**3


@dataclass(frozen=True)
class Contacts:
    """Per-contact arrays of one frame (M contacts, each pair once).

    Attributes
    ----------
    i, j : int64 (M,)      row indices into the frame's particle arrays
    force : (M, 3) [N]     total contact force on i exerted by j (normal + tangential)
    branch : (M, 3) [m]    x_j - x_i with periodic / Lees-Edwards images resolved
    point : (M, 3) [m]     contact point (on the radical plane), unwrapped next to i
    """

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray
    branch: np.ndarray
    point: np.ndarray

    def __post_init__(self):
        for name, dtype, tail in (
            ("i", np.int64, ()),
            ("j", np.int64, ()),
            ("force", np.float64, (3,)),
            ("branch", np.float64, (3,)),
            ("point", np.float64, (3,)),
        ):
            object.__setattr__(self, name, _readonly(getattr(self, name), dtype, tail))
        m = len(self.i)
        for name in ("j", "force", "branch", "point"):
            if len(getattr(self, name)) != m:
                raise ValueError(f"contacts.{name} has {len(getattr(self, name))} rows, i has {m}")

    def __len__(self) -> int:
        return len(self.i)

    @classmethod
    def empty(cls) -> Contacts:
        z3 = np.zeros((0, 3))
        return cls(np.zeros(0, np.int64), np.zeros(0, np.int64), z3, z3, z3)


@dataclass(frozen=True)
class Frame:
    """One instant of a system: time, box, particles, contacts and named wall data.

    ``walls`` maps names to small float arrays. Conventions for the plane-shear cell:

    - ``"bottom_y"``, ``"top_y"``: mean centre height of the particles of the plate layer that
      faces the flow [m] (the reference for the wall exclusion zone of coarse graining);
    - ``"bottom_force"``, ``"top_force"``: (3,) total contact force exerted on the plate by the
      flowing grains [N] (grains below push the top plate up: the confining pressure is
      ``+top_force[1] / (Lx Lz)``);
    - ``"top_velocity"``: (3,) velocity of the rigid top plate [m/s].

    Planar (flat) walls may add ``"<name>_position"`` and ``"<name>_force"``.
    A Lees-Edwards frame has no walls; its shear state is in ``box``.
    """

    time: float
    box: Box
    particles: Particles
    contacts: Contacts = field(default_factory=Contacts.empty)
    walls: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        walls = {}
        for k, v in dict(self.walls).items():
            a = np.array(v, dtype=np.float64)
            a.setflags(write=False)
            walls[str(k)] = a
        object.__setattr__(self, "walls", MappingProxyType(walls))
        object.__setattr__(self, "time", float(self.time))
        n = len(self.particles)
        for name in ("i", "j"):
            idx = getattr(self.contacts, name)
            if len(idx) and (idx.min() < 0 or idx.max() >= n):
                raise ValueError(f"contacts.{name} indexes outside the {n} particles")
