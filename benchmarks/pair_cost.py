"""What one step of the pair kernel pays for: a contact, and a listed pair that does not touch
(a measurement behind "where the time goes" in results/SUMMARY.md).

    .venv/bin/python benchmarks/pair_cost.py     # ~1 minute; a quiet machine (wall time)

For the monodisperse (4000) and the polydisperse (poly) states of ``vs_lammps.py``, after 500
steps (compiled, lists built), the engine's own ``pair_forces`` is timed alone on the state,
the fastest of ``--blocks`` interleaved blocks of ``--calls`` calls, four ways:

- on the full Verlet list (what a step runs);
- on an empty list: the kernel's cost per grain row (its buffer rows zeroed and summed) and
  the parallel region's start;
- on the same list restricted to the pairs that touch now (``|x_ij| < R_i + R_j``, their
  springs and image codes carried along), i.e. the contacts alone;
- restricted to the pairs within ``--near`` d_min of touching (the list an inner skin of that
  width would keep);

each from compiled code, as the run loop calls it. Per contact = (contacts alone - empty) /
contacts; per non-touching pair = (full - contacts alone) / (pairs - contacts). The repeated
calls advance the springs of the contacts (the state itself does not move), which changes no
branch that matters for the cost. One and two threads (``--threads``).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numba
import numpy as np
from numba import njit

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from granmix.campaign.bench import ShearLE  # noqa: E402
from granmix.engine.forces import pair_forces  # noqa: E402
from granmix.engine.images import IMAGE_MASK, update_image_shifts  # noqa: E402
from granmix.setup.lammps_data import read_lammps_data  # noqa: E402
from vs_lammps import case_simulation, state_file  # noqa: E402


@njit
def repeated_pair_forces(calls, dt, grains, pairs, law, chunks):
    """``calls`` calls of the pair kernel from compiled code, as the run loop makes them (a
    call from Python unboxes every array of the bundles, some 30 us a call)."""
    for _ in range(calls):
        pair_forces(dt, grains, pairs, law, chunks)


def seconds_per_call(calls: int, dt, grains, pairs, law, chunks) -> float:
    t0 = time.perf_counter()
    repeated_pair_forces(calls, dt, grains, pairs, law, chunks)
    return (time.perf_counter() - t0) / calls


def gaps(bundles) -> tuple[np.ndarray, np.ndarray]:
    """Row of each listed pair and its gap |x_ij| - R_i - R_j [m] (images as the kernel's)."""
    pairs, grains = bundles.pairs, bundles.grains
    update_image_shifts(bundles.box, pairs.shift)
    n_listed = int(pairs.offsets[-1])
    rows = np.repeat(np.arange(len(pairs.offsets) - 1), np.diff(pairs.offsets))
    nbr = pairs.nbr[:n_listed]
    code = pairs.image[:n_listed] & IMAGE_MASK
    sep = grains.x[nbr] - grains.x[rows] + pairs.shift[code, :3]
    gap = np.sqrt((sep * sep).sum(axis=1)) - grains.radius[rows] - grains.radius[nbr]
    return rows, gap


def restricted(pairs, rows: np.ndarray, keep: np.ndarray):
    """The pair list with only the pairs ``keep``, as the kernel reads it."""
    n_listed = len(keep)
    counts = np.bincount(rows[keep], minlength=len(pairs.offsets) - 1)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(pairs.offsets.dtype)
    return pairs._replace(offsets=offsets, nbr=pairs.nbr[:n_listed][keep].copy(),
                          image=pairs.image[:n_listed][keep].copy(),
                          xi=pairs.xi[:n_listed][keep].copy())


def measure(sim, near_d: float, calls: int, blocks: int) -> dict:
    b = sim.bundles()
    dt = b.settings.dt
    rows, gap = gaps(b)
    touching = gap < 0.0
    d_min = 2.0 * float(b.grains.radius.min())
    lists = {"empty": restricted(b.pairs, rows, np.zeros_like(touching)),
             "contacts": restricted(b.pairs, rows, touching),
             "near": restricted(b.pairs, rows, gap < near_d * d_min), "full": b.pairs}
    best = dict.fromkeys(lists, math.inf)
    for block in range(blocks + 1):  # interleaved: a slow spell of the machine hits all alike
        for name, pairs in lists.items():
            t = seconds_per_call(calls, dt, b.grains, pairs, b.law, b.chunks)
            if block:  # the first block compiles and warms
                best[name] = min(best[name], t)
    n_pairs, n_contacts = len(gap), int(touching.sum())
    n_near = int((gap < near_d * d_min).sum())
    return {"pairs": n_pairs, "contacts": n_contacts, "near_pairs": n_near,
            **{f"{name}_us": 1e6 * t for name, t in best.items()},
            "ns_per_row": 1e9 * best["empty"] / (len(b.pairs.offsets) - 1),
            "ns_per_contact": 1e9 * (best["contacts"] - best["empty"]) / max(n_contacts, 1),
            "ns_per_apart": 1e9 * (best["full"] - best["contacts"]) / max(n_pairs - n_contacts, 1)}


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--threads", type=int, nargs="*", default=[1, 2])
    parser.add_argument("--near", type=float, default=0.01,
                        help="inner-skin width of the third timing [d_min]")
    parser.add_argument("--calls", type=int, default=200)
    parser.add_argument("--blocks", type=int, default=5)
    args = parser.parse_args(argv)
    mono = ShearLE()
    rows = []
    for case in ("4000", "poly"):
        data = read_lammps_data(state_file(case, mono, HERE))
        for threads in args.threads:
            sim, _ = case_simulation(case, data, mono, threads)
            sim.run(500)
            numba.set_num_threads(threads)  # as Simulation.run does around its steps
            row = {"case": case, "threads": threads,
                   **measure(sim, args.near, args.calls, args.blocks)}
            rows.append(row)
            print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                           for k, v in row.items()), flush=True)
    return rows


if __name__ == "__main__":
    main()
