"""Neighbour-list build of the polydisperse shear-LE state: what it costs, what a per-size
cell binning would save (a measurement behind a proposal in results/SUMMARY.md).

    .venv/bin/python benchmarks/poly_neighbours.py     # ~1 minute, 1 thread

For the monodisperse (4000) and the polydisperse (poly) states of ``vs_lammps.py`` it prints:

- the engine's list build, timed alone: the fastest of ``--builds`` calls of the Simulation's
  own rebuild (cell sort, list, history hand-over), in CPU ms and per grain;
- the pairs the list holds and the candidate pairs the build tests: one cell grid of width
  >= 2 R_max + skin with the half stencil (the engine today), against a two-level binning as
  LAMMPS' ``neighbor multi`` (Shire, Hanley and Stratford 2021): small-small pairs on a grid of
  width >= 2 R_small + skin, large-large pairs on the coarse grid, small-large pairs by each
  large grain scanning the fine cells within R_l + R_s + skin of its own cell's bounds.

Candidate counts treat the Lees-Edwards box as periodic (the shifted row of cells across y
changes them by a few per cent). The build's time is mostly the candidate loop, so the count
ratio bounds the build's speed-up; what it saves per step is the build's share of the step
(``vs_lammps.py``'s ``neighbour`` fraction) times ``1 - 1/ratio``.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from granmix.campaign.bench import ShearLE  # noqa: E402
from granmix.setup.lammps_data import read_lammps_data  # noqa: E402
from vs_lammps import case_simulation, state_file  # noqa: E402


def cell_counts(pos: np.ndarray, length: np.ndarray, width: float) -> np.ndarray:
    """Grains per cell of the grid with cells at least ``width`` wide (int (nx, ny, nz))."""
    n = np.maximum(1, np.floor(length / width)).astype(int)
    idx = np.minimum((pos / length * n).astype(int), n - 1)
    grid = np.zeros(n, int)
    np.add.at(grid, tuple(idx.T), 1)
    return grid


def half_stencil_candidates(grid: np.ndarray) -> int:
    """Pairs a half-stencil build tests: within each cell, and between each unordered pair of
    adjacent cells (periodic), i.e. the 27-cell stencil visited once per pair."""
    total = int(np.sum(grid * (grid - 1) // 2))
    offsets = [o for o in itertools.product((-1, 0, 1), repeat=3) if o > (0, 0, 0)]
    for o in offsets:  # 13 of the 26 neighbours: each unordered cell pair once
        total += int(np.sum(grid * np.roll(grid, shift=o, axis=(0, 1, 2))))
    return total


def cross_candidates(large_idx: np.ndarray, fine: np.ndarray, reach_cells: int) -> int:
    """Pairs tested when each large grain scans the fine cells within ``reach_cells`` of its
    own (periodic cube of side 2 reach_cells + 1)."""
    box = np.zeros_like(fine)
    span = range(-reach_cells, reach_cells + 1)
    for o in itertools.product(span, span, span):
        box += np.roll(fine, shift=o, axis=(0, 1, 2))  # sum of the fine cells around each cell
    return int(np.sum(box[tuple(large_idx.T)]))


def count(data, skin: float) -> dict:
    """Candidate pairs of the one-grid build and of a two-level build for ``data``."""
    length = data.lengths
    pos = data.wrapped_position() - data.lo
    r = data.radius
    r_max, r_min = float(r.max()), float(r.min())
    one = half_stencil_candidates(cell_counts(pos, length, 2 * r_max + skin))
    out = {"one_grid": one}
    if r_max > r_min:
        small = r == r_min
        fine_w = 2 * r_min + skin
        fine = cell_counts(pos[small], length, fine_w)
        ss = half_stencil_candidates(fine)
        ll = half_stencil_candidates(cell_counts(pos[~small], length, 2 * r_max + skin))
        n_fine = fine.shape
        width = length / np.array(n_fine)
        reach = int(math.ceil((r_max + r_min + skin) / float(width.min())))
        idx = np.minimum((pos[~small] / length * n_fine).astype(int), np.array(n_fine) - 1)
        sl = cross_candidates(idx, fine, reach)
        out.update(two_level=ss + ll + sl, small_small=ss, large_large=ll, small_large=sl,
                   fine_cells=list(n_fine), cross_reach_cells=reach)
    return out


def build_time(sim, builds: int) -> float:
    """Fastest of ``builds`` calls of the engine's own rebuild, in CPU seconds of this process
    (``process_time``: on an oversubscribed machine wall time measures the scheduler)."""
    best = math.inf
    for _ in range(builds):
        t0 = time.process_time()
        sim._rebuild()
        best = min(best, time.process_time() - t0)
    return best


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--builds", type=int, default=30)
    args = parser.parse_args(argv)
    mono = ShearLE()
    rows = []
    for case in ("4000", "poly"):
        data = read_lammps_data(state_file(case, mono, HERE))
        sim, skin = case_simulation(case, data, mono, threads=1)
        sim.run(200)  # compiled, lists built
        t = build_time(sim, args.builds)
        row = {"case": case, "n": len(data), "build_ms": 1e3 * t,
               "build_ns_per_grain": 1e9 * t / len(data), "list_pairs": sim.n_pairs,
               **count(data, skin)}
        rows.append(row)
        print(" ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                       for k, v in row.items()), flush=True)
        if "two_level" in row:
            print(f"# {case}: candidates one grid / two-level = "
                  f"{row['one_grid'] / row['two_level']:.2f}", flush=True)
    return rows


if __name__ == "__main__":
    main()
