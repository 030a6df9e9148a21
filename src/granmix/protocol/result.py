"""What the protocol measured: the engine-independent half of run.json (docs/protocol.md#run-json).

One schema for both engines and both cells. Keys that do not apply to a cell are absent:
a plate cell reports ``plate_normal_stress`` and ``plate_friction`` (shear over normal stress
on the top plate), a periodic box ``box_normal_stress`` (its sigma_yy); the bulk friction of
either comes from coarse graining (docs/measures.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class ProtocolResult:
    """Measured by :class:`granmix.protocol.machine.ProtocolRun` (SI units).

    Attributes
    ----------
    surface : ``"plate"`` or ``"box"`` (the driver's)
    steady : the steady-state test passed (False: sampled after max_transient_strain)
    steady_strain : transient strain when sampling started [-]
    steady_time : simulated time when sampling started [s]
    top_speed : drive V [m/s]
    gap : plate gap or box height at the end [m]
    n_snapshots : snapshots in the sampling window
    sampling_strain : strain between the first and the last snapshot [-]
    chunk_stresses : the sampling chunks' mean stresses [Pa]
    mean_contact_number : at the end [-]
    pressure : the target P [Pa]
    sampling_steps, sampling_wall : engine steps and wall time of the sampling chunks [s]
    sampling_ended_by : ``"window"`` (the fixed window), ``"target"`` (target errors met) or
        ``"cap"`` (the strain cap reached first: the targets were not met)
    sampling_errors : with targets, the run-time errors when sampling stopped
        (``mu_rel_stderr``, ``phi_stderr``, ``converged``, ``transient_snapshots``); None without
    inertial_matching : with ``match_inertial_number``, one {"strain", "V" [m/s], "steady",
        "I_bulk"} per window tried (the last one's V was sampled); None without
    """

    surface: str
    steady: bool
    steady_strain: float
    steady_time: float
    top_speed: float
    gap: float
    n_snapshots: int
    sampling_strain: float
    chunk_stresses: list[dict]
    mean_contact_number: float
    pressure: float
    sampling_steps: int
    sampling_wall: float
    sampling_ended_by: str | None = None
    sampling_errors: dict | None = None
    inertial_matching: list[dict] | None = None

    @property
    def transient_snapshots(self) -> int:
        """Leading snapshots of the window that sampling to a target set aside as transient
        (docs/protocol.md#sampling-to-a-target-error); coarse graining leaves them out. 0 for
        a fixed window."""
        return int((self.sampling_errors or {}).get("transient_snapshots", 0))

    @property
    def normal_stress(self) -> float:
        """Mean normal stress over the sampling chunks [Pa]."""
        if not self.chunk_stresses:
            return math.nan
        return float(np.mean([x["normal_stress"] for x in self.chunk_stresses]))

    def to_json(self) -> dict:
        """The run.json keys of the measurement."""
        normal = self.normal_stress
        out = {"steady": self.steady, "steady_strain": self.steady_strain,
               "steady_time": self.steady_time, "top_speed": self.top_speed, "gap": self.gap,
               "n_snapshots": self.n_snapshots, "sampling_strain": self.sampling_strain,
               f"{self.surface}_normal_stress": normal,
               "pressure_error": abs(normal - self.pressure) / self.pressure,
               "chunk_stresses": self.chunk_stresses,
               "mean_contact_number": self.mean_contact_number,
               "sampling_ended_by": self.sampling_ended_by,
               "transient_snapshots": self.transient_snapshots}
        if self.sampling_errors is not None:
            out["sampling_errors"] = self.sampling_errors
        if self.inertial_matching is not None:
            out["inertial_matching"] = self.inertial_matching
        if self.surface == "plate":
            shear = float(np.mean([x["shear_stress"] for x in self.chunk_stresses]))
            out["plate_friction"] = shear / normal if normal else None
        return out
