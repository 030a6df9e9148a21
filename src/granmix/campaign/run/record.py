"""run.json of one experiment, the same keys for both engines and both cells
(docs/protocol.md#run-json).

The protocol's measurement (:meth:`granmix.protocol.ProtocolResult.to_json`) plus what the run
was: its config echo, versions, the engine and its settings, the grains and the contact law's
scales. Engine-specific details go under ``engine`` only.
"""

from __future__ import annotations

import math

from granmix.core.errors import GranmixError


def run_record(cfg, cell, measured: dict, *, label: str, versions: dict, engine: dict,
               wall_time: float, restarts: int, sampling_steps: int,
               sampling_wall: float, started_from: str = "compaction") -> dict:
    """run.json's content; refuses a run whose measured normal stress is not finite.

    ``started_from``: "compaction" (a fresh packing) or the job a chained run started from."""
    if not math.isfinite(measured["pressure_error"]):
        raise GranmixError("run: the measured normal stress is not finite during sampling "
                           "(did the top plate lose contact with the bed?)")
    sim = cell.simulation
    return {
        "complete": True, "label": label, "config": cfg.resolved(), "versions": versions,
        "engine": engine, "seed": cfg.seed, "wall_time": wall_time, "restarts": restarts,
        "target_inertial_number": cfg.state.inertial_number, "pressure": cfg.state.pressure,
        "D43": cell.D43, "rho_s": cell.rho_s, "k_n": sim.law.k_n, "dt": sim.dt, "t_c": sim.t_c,
        "n_particles": cell.n_free, "n_wall_particles": cell.n_frozen,
        "geometry": cfg.cell.kind, "started_from": started_from,
        "particle_steps_per_second": cell.n_free * sampling_steps / max(sampling_wall, 1e-9),
        **measured,
    }
