"""``granmix bench``: time the engine on the shear-LE problem (:mod:`.problem`)."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
from numba import njit

from granmix.campaign.bench.latency import latency_text, one_way_latency_ns
from granmix.campaign.bench.problem import (
    ShearLE,
    bench_state,
    contact_number,
    make_simulation,
)
from granmix.core import InputError
from granmix.engine.integrate import integrate
from granmix.engine.loop import forces_now
from granmix.setup.lammps_data import LammpsData


def array_bytes(obj, _seen=None) -> int:
    """Bytes of every distinct numpy array reachable from ``obj`` through attributes,
    dicts, lists and tuples (views counted once, by their base)."""
    seen = set() if _seen is None else _seen
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        base = obj if obj.base is None else obj.base
        if base is not obj and id(base) in seen:
            return 0
        seen.add(id(base))
        return int(base.nbytes) if isinstance(base, np.ndarray) else int(obj.nbytes)
    if isinstance(obj, dict):
        return sum(array_bytes(v, seen) for v in obj.values())
    if isinstance(obj, (list, tuple)):
        return sum(array_bytes(v, seen) for v in obj)
    fields = getattr(obj, "__dict__", None)
    return array_bytes(fields, seen) if isinstance(fields, dict) else 0


def kernel_split(sim, steps: int = 500, blocks: int = 5) -> dict[str, float]:
    """Seconds per step of the force kernel and of the integrator, each timed alone on a copy
    of ``sim``, fastest of ``blocks`` blocks of ``steps // blocks`` calls made from compiled
    code, as the run loop makes them (a call from Python would add the unboxing of every
    bundle array, ~10 us). Engine internals: returns {} if they changed."""
    import time

    def fastest(repeat) -> float:
        repeat(1)  # compiled, caches warm
        per = max(1, steps // blocks)
        best = math.inf
        for _ in range(blocks):
            t0 = time.perf_counter()
            repeat(per)
            best = min(best, (time.perf_counter() - t0) / per)
        return best

    try:
        copy = type(sim).from_state(sim.export_state(), _copy_boundary(sim.boundary), sim.law,
                                    threads=sim.threads)
        b = copy.bundles()
        dt = b.settings.dt
        t_force = fastest(lambda n: _repeat_forces(n, dt, b.box, b.grains, b.pairs, b.law,
                                                   b.walls, b.chunks))
        t_int = fastest(lambda n: _repeat_integrate(n, dt, b.settings.gravity, b.box, b.grains,
                                                    b.chunks))
    except Exception:  # noqa: BLE001 - a diagnostic only; the benchmark goes on without it
        return {}
    return {"forces_s_per_step": t_force, "integrate_s_per_step": t_int}


@njit(cache=True)
def _repeat_forces(n, dt, box, grains, pairs, law, walls, chunks):
    for _ in range(n):
        forces_now(dt, box, grains, pairs, law, walls, chunks)


@njit(cache=True)
def _repeat_integrate(n, dt, gravity, box, grains, chunks):
    for _ in range(n):
        integrate(True, 1.0, True, dt, gravity, box, grains, chunks)


def _copy_boundary(boundary):
    from granmix.engine import Boundary

    return Boundary(boundary.lo, boundary.hi, y=boundary.y_mode, shear_rate=boundary.shear_rate,
                    xy_offset=boundary.strain_offset)


def time_engine(data: LammpsData, problem: ShearLE = ShearLE(), *, threads: int = 1,
                steps: int = 10_000, repeats: int = 3, warmup: int = 1000,
                integrator: str = "euler", skin: float | None = None,
                budget_s: float = math.inf, make=make_simulation) -> dict:
    """Time granmix on shear-LE from ``data``: ``warmup`` steps (compilation, first lists),
    then ``repeats`` runs of ``steps`` steps (fewer, but at least two, once ``budget_s`` seconds
    are spent). The rate is N x steps / wall of the fastest repeat (the others carry the noise
    of a shared machine); also Z, memory and where the time goes, and with two or more threads
    ``core_to_core_ns``, the core-to-core latency [ns] just before and after the timed runs
    (:mod:`granmix.campaign.bench.latency`: the rate follows it on a cloud VM).
    ``make(data, problem, threads=, integrator=, skin=)`` builds the Simulation (another
    problem, e.g. a mixture, brings its own)."""
    import time
    import tracemalloc

    t0 = time.perf_counter()
    sim = make(data, problem, threads=threads, integrator=integrator, skin=skin)
    sim.run(warmup)
    setup_s = time.perf_counter() - t0
    for key in sim.timings:
        sim.timings[key] = 0 * sim.timings[key]
    latency = [one_way_latency_ns()] if threads >= 2 else []
    walls = []
    for k in range(repeats):
        if k >= 2 and sum(walls) > budget_s:
            break
        t0 = time.perf_counter()
        sim.run(steps)
        walls.append(time.perf_counter() - t0)
    if latency:
        latency.append(one_way_latency_ns())
    repeats = len(walls)
    n = len(data)
    timings = dict(sim.timings)
    total = sum(walls)
    split = kernel_split(sim, steps=max(200, int(4e6 // n)))  # ~0.2 s per kernel
    lo, hi = sim.boundary.lo, sim.boundary.hi
    out = {
        "engine": "granmix", "n": n, "threads": threads, "integrator": integrator,
        "threading_layer": _threading_layer(),
        "skin_m": sim.skin, "steps": steps, "repeats": repeats, "wall_s": walls,
        "setup_s": setup_s, "rate": n * steps / min(walls),
        "rate_median": n * steps / float(np.median(walls)),
        "Z": contact_number(sim.x, sim.radius, lo, hi, sim.boundary.xy_offset),
        "Z_engine": sim.mean_contact_number(), "phi": data.volume_fraction,
        "rebuilds": timings.get("rebuilds", 0),
        "neighbour_fraction": timings.get("neighbour_s", 0.0) / total,
        "bytes_per_particle": array_bytes(sim) / n,
        "engine_bytes_per_particle": sim.memory_bytes() / n,
    }
    if latency:
        out["core_to_core_ns"] = latency
    if split:
        per_step = (total - timings.get("neighbour_s", 0.0)) / (repeats * steps)
        kernels = split["forces_s_per_step"] + split["integrate_s_per_step"]
        share = min(1.0, kernels / per_step)
        # the loop's time, split in the proportion of the kernels timed alone
        for key, name in (("forces_s_per_step", "forces"), ("integrate_s_per_step", "integrate")):
            out[f"{name}_fraction"] = (1.0 - out["neighbour_fraction"]) * share * (
                split[key] / kernels)
        out["other_fraction"] = 1.0 - out["neighbour_fraction"] - out["forces_fraction"] - out[
            "integrate_fraction"]  # loop overhead, offset, checks, and waiting on a busy machine
        out.update(split)
    tracemalloc.start()
    sim.run(min(steps, 2000))
    out["transient_bytes_per_particle"] = tracemalloc.get_traced_memory()[1] / n
    tracemalloc.stop()
    return out


def _threading_layer() -> str:
    import numba

    try:
        return numba.threading_layer()
    except ValueError:  # no parallel region has run
        return str(numba.config.THREADING_LAYER)


# --------------------------------------------------------------------------- the benchmark
def machine_info() -> dict:
    """CPU model, core count, load average, library versions: the context of a timing."""
    import platform

    import numba

    model = platform.processor()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg() if hasattr(os, "getloadavg") else (math.nan,) * 3
    return {"cpu": model, "cores": os.cpu_count(), "loadavg": list(load),
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "platform": platform.platform(),
            "env": {k: os.environ[k] for k in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT",
                                               "NUMBA_NUM_THREADS", "OMP_NUM_THREADS")
                    if k in os.environ}}


def run_bench(cases: tuple[str, ...] = ("4000",), threads: tuple[int, ...] = (1, 2), *,
              steps: int = 10_000, repeats: int = 3, warmup: int = 1000,
              integrator: str = "euler", cache_dir: Path | None = None,
              problem: ShearLE = ShearLE(), console=None) -> dict:
    """``granmix bench``: granmix alone on shear-LE, each case at each thread count.

    Parameters
    ----------
    cases : any of '500', '4000', '32000', 'dense' (phi = 0.585)
    threads : numba thread counts (each at most ``numba.config.NUMBA_NUM_THREADS``)
    steps, repeats, warmup : timed steps per repeat, repeats (the fastest counts), untimed steps
    console : a ``rich.console.Console`` to print the table to (None: print nothing)

    Returns
    -------
    dict with ``problem``, ``machine`` and ``results`` (one dict per case and thread count,
    see :func:`time_engine`, plus ``case`` and ``state``).
    """
    from dataclasses import asdict
    from datetime import UTC, datetime

    import numba

    for t in threads:
        if not 1 <= int(t) <= numba.config.NUMBA_NUM_THREADS:
            raise InputError("bench.threads", t, f"1..{numba.config.NUMBA_NUM_THREADS}")
    out = {"benchmark": "shear-LE", "date": datetime.now(UTC).isoformat(timespec="seconds"),
           "problem": {**asdict(problem), "dt": problem.dt, "shear_rate": problem.shear_rate},
           "machine": machine_info(), "results": []}
    for case in cases:
        data, how = bench_state(str(case), problem, cache_dir=cache_dir)
        for t in threads:
            res = time_engine(data, problem, threads=int(t), steps=steps, repeats=repeats,
                              warmup=warmup, integrator=integrator)
            out["results"].append({"case": str(case), "state": how, **res})
    out["machine"]["loadavg_end"] = list(os.getloadavg()) if hasattr(os, "getloadavg") else []
    if console is not None:
        console.print(results_table(out["results"]))
    return out


def results_table(results: list[dict]):
    """A ``rich`` table of :func:`run_bench` (or ``vs_lammps``) results."""
    from rich.table import Table

    table = Table(title="shear-LE (particle-steps/s = N x steps / wall, fastest repeat)")
    for name in ("case", "engine", "N", "phi", "cores", "particle-steps/s", "Z",
                 "B/particle", "forces", "integrate", "neighbour", "core-to-core ns"):
        table.add_column(name, justify="right")

    def pct(r, key):
        return f"{100 * r[key]:.0f} %" if key in r else "-"

    def latency(r):
        return latency_text(r["core_to_core_ns"]) if "core_to_core_ns" in r else "-"

    for r in results:
        mem = f"{r['bytes_per_particle']:.0f}" if "bytes_per_particle" in r else "-"
        table.add_row(str(r.get("case", "")), r["engine"], str(r["n"]), f"{r['phi']:.3f}",
                      str(r.get("cores", r.get("threads"))), f"{r['rate']:.3e}",
                      f"{r['Z']:.2f}", mem, pct(r, "forces_fraction"),
                      pct(r, "integrate_fraction"), pct(r, "neighbour_fraction"), latency(r))
    return table
