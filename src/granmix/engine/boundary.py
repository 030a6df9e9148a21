"""The Boundary: periodic images, Lees-Edwards shear and planar walls in one place (docs/cells.md).

x and z are always periodic. y is either

- ``"bounded"``: not periodic; grains are held by planar walls and/or frozen-particle plates;
- ``"periodic"``: plain periodic;
- ``"lees_edwards"``: periodic with sheared images (optionally at constant pressure: a
  :class:`granmix.engine.BoxServo` rescales y affinely). The image of a particle at ``y + Ly`` sits
  at ``x + xy_offset`` and moves with ``vx + gammadot Ly``; ``xy_offset`` grows at
  ``gammadot Ly`` and is kept wrapped into ``[-Lx/2, Lx/2)`` (the unwrapped value is
  ``strain_offset``). A particle leaving through the top face re-enters at the bottom with
  ``x -= xy_offset`` and ``vx -= gammadot Ly`` (and the reverse), as LAMMPS ``fix deform ...
  remap v`` does.

Kernels read the flat array :attr:`Boundary.params` (layout ``BP_*``), which the run loop updates
in place as the offset grows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from granmix.core.errors import InputError
from granmix.core.frame import Box

BP_LO = 0  # 0..2
BP_L = 3  # 3..5
BP_OFFSET = 6
BP_SHEAR_VELOCITY = 7
BP_Y_PERIODIC = 8
BP_STRAIN_OFFSET = 9
BP_SHEAR_RATE = 10
# Constant-pressure box-height servo (Lees-Edwards only): on flag, target sigma_yy [Pa],
# gain [1/(Pa s)] of the strain rate d ln Ly / dt = gain (sigma_yy - P), Ly at the last build,
# and the last measured sigma_yy [Pa].
BP_SERVO_ON = 11
BP_SERVO_P = 12
BP_SERVO_GAIN = 13
BP_LY_AT_BUILD = 14
BP_SIGMA_YY = 15
# The Lees-Edwards offset (wrapped) and strain offset (unwrapped) at the last neighbour build:
# the per-pair images of granmix.engine.images are continued from them.
BP_OFFSET_AT_BUILD = 16
BP_STRAIN_AT_BUILD = 17
# The reference flow of the neighbour-list criterion (granmix.engine.skin): its shear rate
# [1/s], the time since the build [s] and its share of the offset, int rate Ly dt [m]. (Its
# velocity at each grain's build position is kept in the engine's x0[:, 3].)
BP_REF_RATE = 18
BP_REF_TIME = 19
BP_REF_OFFSET = 20
BP_SIZE = 21

# Columns of the planar-wall table.
PW_Y, PW_SIDE, PW_MU, PW_DAMP, PW_VX, PW_VY, PW_VZ, PW_SIZE = 0, 1, 2, 3, 4, 5, 6, 7

_Y_MODES = ("bounded", "periodic", "lees_edwards")


@dataclass(frozen=True)
class PlanarWall:
    """A flat frictional wall, the plane ``y = position`` (a boundary type of its own).

    Attributes
    ----------
    position : y of the plane [m]
    side : 'bottom' (grains above it, normal +y) or 'top' (grains below, normal -y)
    friction : wall-grain Coulomb coefficient [-]
    restitution : wall-grain normal restitution (0, 1] [-]
    velocity : (3,) wall velocity [m/s]; its y part moves the plane
    name : key of ``<name>_position`` / ``<name>_force`` in frames
    """

    position: float
    side: str = "bottom"
    friction: float = 0.5
    restitution: float = 0.6
    velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = ""

    def __post_init__(self):
        if self.side not in ("bottom", "top"):
            raise InputError("wall.side", self.side, "'bottom' or 'top'")
        if not (self.friction >= 0 and math.isfinite(self.friction)):
            raise InputError("wall.friction", self.friction, ">= 0")
        if not (0 < self.restitution <= 1):
            raise InputError("wall.restitution", self.restitution, "(0, 1]")
        if not self.name:
            object.__setattr__(self, "name", f"{self.side}_wall")


class Boundary:
    """Box, periodicity, Lees-Edwards state and planar walls.

    Parameters
    ----------
    lo, hi : (3,) box corners [m]
    y : 'bounded' | 'periodic' | 'lees_edwards'
    shear_rate : gammadot [1/s] (lees_edwards only)
    xy_offset : initial image offset [m] (lees_edwards only)
    walls : planar walls (y = 'bounded' only)
    """

    def __init__(self, lo, hi, *, y: str = "bounded", shear_rate: float = 0.0,
                 xy_offset: float = 0.0, walls: Sequence[PlanarWall] = ()):
        lo = np.asarray(lo, dtype=np.float64).reshape(3)
        hi = np.asarray(hi, dtype=np.float64).reshape(3)
        if np.any(hi <= lo):
            raise InputError("boundary.hi", hi.tolist(), f"> lo = {lo.tolist()} in x, y, z")
        if y not in _Y_MODES:
            raise InputError("boundary.y", y, " | ".join(map(repr, _Y_MODES)))
        if y != "lees_edwards" and (shear_rate != 0.0 or xy_offset != 0.0):
            raise InputError("boundary.shear_rate", shear_rate, "0 unless y = 'lees_edwards'")
        if y != "bounded" and len(walls):
            raise InputError("boundary.walls", [w.name for w in walls],
                             "no planar walls unless y = 'bounded'")
        names = [w.name for w in walls]
        if len(set(names)) != len(names):
            raise InputError("boundary.walls", names, "distinct wall names")
        self.y_mode = y
        self.walls = tuple(walls)
        self.params = np.zeros(BP_SIZE)
        self.params[BP_LO:BP_LO + 3] = lo
        self.params[BP_L:BP_L + 3] = hi - lo
        self.params[BP_Y_PERIODIC] = 0.0 if y == "bounded" else 1.0
        self.shear_rate = float(shear_rate)
        self.params[BP_STRAIN_OFFSET] = float(xy_offset)
        self.params[BP_OFFSET] = self.wrap_offset(float(xy_offset))
        self.params[BP_STRAIN_AT_BUILD] = self.params[BP_STRAIN_OFFSET]
        self.params[BP_OFFSET_AT_BUILD] = self.params[BP_OFFSET]

    def copy(self) -> Boundary:
        """An independent copy (a Simulation keeps its own, since its offset advances)."""
        new = Boundary.__new__(Boundary)
        new.y_mode, new.walls, new.params = self.y_mode, self.walls, self.params.copy()
        return new

    # ----------------------------------------------------------------- state
    @property
    def lo(self) -> np.ndarray:
        return self.params[BP_LO:BP_LO + 3].copy()

    @property
    def lengths(self) -> np.ndarray:
        return self.params[BP_L:BP_L + 3].copy()

    @property
    def hi(self) -> np.ndarray:
        return self.lo + self.lengths

    @property
    def y_periodic(self) -> bool:
        return self.y_mode != "bounded"

    @property
    def shear_rate(self) -> float:
        """gammadot [1/s]."""
        return float(self.params[BP_SHEAR_RATE])

    @shear_rate.setter
    def shear_rate(self, value: float):
        if self.y_mode != "lees_edwards" and value != 0.0:
            raise InputError("boundary.shear_rate", value, "0 unless y = 'lees_edwards'")
        if not math.isfinite(value):
            raise InputError("boundary.shear_rate", value, "a finite rate [1/s]")
        self.params[BP_SHEAR_RATE] = float(value)
        self.params[BP_SHEAR_VELOCITY] = float(value) * self.params[BP_L + 1]

    @property
    def shear_velocity(self) -> float:
        """Velocity jump across the y period gammadot Ly [m/s]."""
        return float(self.params[BP_SHEAR_VELOCITY])

    @property
    def xy_offset(self) -> float:
        """Image offset wrapped into [-Lx/2, Lx/2) [m]."""
        return float(self.params[BP_OFFSET])

    @property
    def strain_offset(self) -> float:
        """Unwrapped image offset (accumulated gammadot Ly t) [m]."""
        return float(self.params[BP_STRAIN_OFFSET])

    def wrap_offset(self, offset: float) -> float:
        lx = self.params[BP_L]
        return offset - lx * math.floor(offset / lx + 0.5)

    def box(self) -> Box:
        """The core :class:`Box` of a frame."""
        return Box(self.lo, self.hi, (True, self.y_periodic, True), self.xy_offset,
                   self.shear_velocity)

    def wall_table(self, law) -> np.ndarray:
        """(n_walls, PW_SIZE) table for the kernels (``law``: a CompiledLaw)."""
        t = np.zeros((len(self.walls), PW_SIZE))
        for k, w in enumerate(self.walls):
            t[k, PW_Y] = w.position
            t[k, PW_SIDE] = 1.0 if w.side == "bottom" else -1.0
            t[k, PW_MU] = w.friction
            t[k, PW_DAMP] = law.damping_prefactor(w.restitution)
            t[k, PW_VX:PW_VZ + 1] = w.velocity
        return t

    # ----------------------------------------------------------------- geometry (numpy)
    def minimum_image(self, dx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Minimum-image separations (M, 3) [m] and the y image index crossed (M,).

        The relative velocity of the image across y differs by ``-image * shear_velocity``
        in x.
        """
        d = np.array(dx, dtype=np.float64, copy=True).reshape(-1, 3)
        length = self.lengths
        ny = np.zeros(len(d))
        if self.y_periodic:
            ny = np.rint(d[:, 1] / length[1])
            d[:, 1] -= ny * length[1]
            d[:, 0] -= ny * self.xy_offset
        d[:, 0] -= length[0] * np.rint(d[:, 0] / length[0])
        d[:, 2] -= length[2] * np.rint(d[:, 2] / length[2])
        return d, ny

    def wrap(self, position: np.ndarray, velocity: np.ndarray) -> None:
        """Map positions into the box in place (LE crossings shift x and vx)."""
        lo, length = self.lo, self.lengths
        if self.y_periodic:
            ny = np.floor((position[:, 1] - lo[1]) / length[1])
            position[:, 1] -= ny * length[1]
            position[:, 0] -= ny * self.xy_offset
            velocity[:, 0] -= ny * self.shear_velocity
        for a in (0, 2):
            position[:, a] -= length[a] * np.floor((position[:, a] - lo[a]) / length[a])
