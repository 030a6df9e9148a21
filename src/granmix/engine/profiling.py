"""Phase-by-phase timing of the step (neighbour build, forces, integration) for benchmarks."""

from __future__ import annotations

import time as _time

import numba

from granmix.core.errors import InputError
from granmix.engine.boundary import BP_L
from granmix.engine.integrate import integrate
from granmix.engine.loop import _advance_offset, forces_now, update_groups
from granmix.engine.skin import advance_reference, rebuild_due


def profile_steps(sim, n_steps: int) -> dict:
    """Run ``n_steps`` symplectic-Euler steps phase by phase and time each phase [s].

    Same arithmetic as :meth:`run` (forces, integration, groups, rebuilds) but one compiled
    call per phase per step, so Python overhead (a few us per call) is included in each
    phase. Returns ``{"forces_s", "integrate_s", "neighbour_s", "steps", "rebuilds"}``.
    """
    if sim.integrator != "euler":
        raise InputError("integrator", sim.integrator, "'euler' for profile()")

    numba.set_num_threads(sim.threads)
    out = {"forces_s": 0.0, "integrate_s": 0.0, "neighbour_s": 0.0, "steps": 0,
           "rebuilds": 0}
    args = sim._kernel_args()
    box = sim.boundary.params
    for _ in range(int(n_steps)):
        t0 = _time.perf_counter()
        forces_now(sim.chunks, *args)
        t1 = _time.perf_counter()
        advance_reference(box, sim.dt)
        _advance_offset(box, sim.dt, box[BP_L])
        integrate(sim.chunks, sim.spill_start, sim.spill, True, 1.0, True, sim.dt, sim.x, sim.v,
                  sim.w, sim.f, sim.torque, sim.fbuf, sim.tbuf, sim.mass, sim.inv_mass,
                  sim.inv_inertia, sim.gravity, box, sim.x0, sim.report)
        if len(sim.groups):
            update_groups(sim.dt, sim.f, sim.v, sim.groups_table, sim.members,
                          sim.group_start, sim.group_acc)
        t2 = _time.perf_counter()
        out["forces_s"] += t1 - t0
        out["integrate_s"] += t2 - t1
        out["steps"] += 1
        sim.step_count += 1
        sim.time += sim.dt
        max_d2 = float(sim.report[:, 0].max())
        if rebuild_due(box, max_d2, sim.skin, sim.cutoff):
            t3 = _time.perf_counter()
            sim._rebuild()
            out["neighbour_s"] += _time.perf_counter() - t3
            out["rebuilds"] += 1
            args = sim._kernel_args()
    return out
