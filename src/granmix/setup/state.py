"""The initial state handed from setup to the engine: plain arrays plus the box and walls."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from granmix.core.frame import Box, Frame, Particles

#: Group ids: which body a grain belongs to. The engine integrates GROUP_BED grains freely,
#: holds GROUP_BOTTOM_PLATE fixed and moves GROUP_TOP_PLATE as one rigid body.
GROUP_BED = 0
GROUP_BOTTOM_PLATE = 1
GROUP_TOP_PLATE = 2
GROUP_NAMES = {GROUP_BED: "bed", GROUP_BOTTOM_PLATE: "bottom_plate", GROUP_TOP_PLATE: "top_plate"}


@dataclass(frozen=True)
class InitialState:
    """Grains at rest, ready for the engine (SI units, read-only arrays).

    Attributes
    ----------
    position : (N, 3) [m]   radius : (N,) [m]   mass : (N,) [kg]
    phase : int32 (N,)      phase index into the mixture (plate grains carry their phase)
    frozen : bool (N,)      True for plate grains (infinite mass for contacts, imposed motion)
    group : int32 (N,)      GROUP_BED, GROUP_BOTTOM_PLATE or GROUP_TOP_PLATE
    id : int64 (N,)         0..N-1 (bed first, then bottom plate, then top plate)
    box : core.Box          periodic (True, False, True) for the wall cell, all True for LE
    geometry : str          "plane_shear" or "lees_edwards"
    walls : dict            plane-shear cell: "bottom_y", "top_y" (centre planes of the plates'
                            layers facing the flow) [m]; empty for LE
    info : dict             numbers worth reporting (counts, coverages, solid fractions, seed)
    """

    position: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    phase: np.ndarray
    frozen: np.ndarray
    group: np.ndarray
    id: np.ndarray
    box: Box
    geometry: str
    walls: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.radius)

    def members(self, group: int) -> np.ndarray:
        """Row indices of the grains of one group."""
        return np.flatnonzero(self.group == group)

    def to_frame(self, time: float = 0.0) -> Frame:
        """The state as a core Frame at rest (for an initial snapshot or a VTK file)."""
        n = len(self)
        zeros = np.zeros((n, 3))
        particles = Particles(id=self.id, phase=self.phase, radius=self.radius, mass=self.mass,
                              position=self.position, velocity=zeros, omega=zeros,
                              frozen=self.frozen)
        return Frame(time=time, box=self.box, particles=particles, walls=dict(self.walls))


def freeze_arrays(**arrays) -> dict:
    """Copies of the arrays with the dtypes of InitialState, made read-only."""
    dtypes = {"position": np.float64, "radius": np.float64, "mass": np.float64,
              "phase": np.int32, "frozen": np.bool_, "group": np.int32, "id": np.int64}
    out = {}
    for name, a in arrays.items():
        b = np.array(a, dtype=dtypes[name], copy=True)
        b.setflags(write=False)
        out[name] = b
    return out
