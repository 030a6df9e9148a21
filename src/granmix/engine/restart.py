"""Export / import of a running system as plain numpy arrays (exact restart, docs/design.md).

The export holds the particles in the engine's internal (cell-sorted) order, the neighbour list
with every pair's tangential spring, the wall springs, the displacement reference and the
Lees-Edwards state, so a restored run continues bit-identically (same thread count).
"""

from __future__ import annotations

import numpy as np

_ARRAYS = ("x", "v", "w", "f", "torque", "radius", "mass", "phase", "frozen", "id", "group",
           "xi_wall", "x0", "walls", "wall_force_table", "groups_table", "group_acc")


def export_arrays(sim) -> dict:
    n_pairs = int(sim.offsets[-1])
    data = {name: np.array(getattr(sim, name), copy=True) for name in _ARRAYS}
    data.update(
        offsets=sim.offsets.copy(), nbr=sim.nbr[:n_pairs].copy(),
        image=sim.image[:n_pairs].copy(), xi=sim.xi[:n_pairs].copy(),
        boundary_params=sim.boundary.params.copy(), time=sim.time, step_count=sim.step_count,
        dt=sim.dt, skin=sim.skin,
        integrator=sim.integrator, threads=sim.threads, chunks=sim.n_chunks)
    return data


def restore_arrays(sim, data: dict) -> None:
    for name in _ARRAYS:
        src = np.asarray(data[name])
        dst = getattr(sim, name)
        if dst.shape != src.shape:
            raise ValueError(f"restart array {name}: shape {src.shape}, expected {dst.shape}")
        setattr(sim, name, np.ascontiguousarray(src, dtype=dst.dtype).copy())
    params = np.asarray(data["boundary_params"])
    if params.shape != sim.boundary.params.shape or "image" not in data:
        raise ValueError("restart data from an older engine (no per-pair images): start the run "
                         "again")
    sim.boundary.params[:] = params
    sim._update_cells()
    sim.offsets = np.asarray(data["offsets"], np.int64).copy()
    n_pairs = int(sim.offsets[-1])
    sim._allocate_list(max(16, int(1.25 * n_pairs)))
    sim.nbr[:n_pairs] = data["nbr"]
    sim.image[:n_pairs] = data["image"]
    sim.xi[:n_pairs] = data["xi"]
    sim.time = float(data["time"])
    sim.step_count = int(data["step_count"])
    sim._partition()
