"""The interface one cell on one engine offers the protocol (docs/protocol.md#drivers).

Four drivers implement it: the numba plane-shear cell and Lees-Edwards box
(:mod:`granmix.campaign.cells`), and the same two cells inside LAMMPS
(:mod:`granmix.campaign.backends.lammps`: bulk_driver.py, plane_driver.py). The protocol
(:class:`granmix.protocol.machine.ProtocolRun`) only talks to this interface.
"""

from __future__ import annotations

from typing import Protocol

from granmix.protocol.capabilities import Capabilities


class Driver(Protocol):
    """One cell on one engine, as the protocol sees it.

    Attributes
    ----------
    capabilities : what the engine honours (checkpoints, integrators, ...)
    surface : ``"plate"`` (a plate's contact force gives the stresses) or ``"box"`` (the
        periodic box's stress): run.json names the measured stresses after it
    dt : time step [s]
    granularity : chunk lengths are whole multiples of this many steps (1: any length)
    """

    capabilities: Capabilities
    surface: str
    dt: float
    granularity: int

    def gap(self) -> float:
        """Plate gap or box height [m]."""

    def set_drive(self, V: float) -> None:
        """Velocity difference across the gap [m/s] from now on."""

    def start_shear(self) -> None:
        """Switch from compaction to shear (the servo of the shear phase, fresh springs...)."""

    def segment(self, n_steps: int, at_most: int) -> int:
        """Longest ``advance`` inside a chunk of ``n_steps`` between two safe points, given
        the protocol's wish ``at_most`` (a driver without checkpoints returns n_steps)."""

    def begin_chunk(self, n_steps: int) -> None:
        """Start the stress means of a chunk of n_steps."""

    def advance(self, n_steps: int) -> None:
        """Run n_steps (a part of the current chunk)."""

    def end_chunk(self) -> dict:
        """Chunk means [Pa]: ``normal_stress`` and, on plates, ``shear_stress``."""

    def chunk_state(self) -> dict:
        """The running chunk's own progress (JSON-able; checkpoints)."""

    def load_chunk_state(self, n_steps: int, state: dict) -> None:
        """Continue a chunk from :meth:`chunk_state` output."""

    def steady_series(self, stress: dict) -> dict:
        """What must stop drifting besides the gap, after a transient chunk."""

    def snapshot(self, index: int) -> None:
        """Record snapshot ``index`` of the sampling window."""

    def time(self) -> float:
        """Simulated time [s]."""

    def contact_number(self) -> float:
        """Mean contacts per free grain [-]."""
