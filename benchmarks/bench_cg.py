"""Benchmark: coarse graining of one snapshot onto a y-grid, numba kernels vs plain numpy.

A synthetic dense packing: a jittered FCC crystal of N grains between two frozen layers, with a
random subset of its nearest-neighbour bonds as contacts so that Z ~ 4.5 contacts per grain
(random forces and velocities). Times ``CoarseGrainer.compute`` (sources + compiled sums +
kinetic stress) per snapshot after a warm-up call, and the same sums written as dense numpy
matrix products (reference only, not part of the package), and checks they agree.

Run:  .venv/bin/python benchmarks/bench_cg.py [--n 4000] [--bins 50] [--repeats 20]
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from granmix.cg import CoarseGrainer, YGrid
from granmix.cg.kernels import LUCY_NORM_1D
from granmix.cg.sources import contact_sources, particle_sources
from granmix.core.frame import Box, Contacts, Frame, Particles

D = 0.005
FCC_BASIS = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]])


def dense_packing(n_target: int, z_target: float = 4.5, seed: int = 0) -> Frame:
    rng = np.random.default_rng(seed)
    a = D * np.sqrt(2)
    n_xz = 10
    n_y = max(2, round(n_target / (4 * n_xz * n_xz)))
    idx = np.stack(np.meshgrid(np.arange(n_xz), np.arange(n_y), np.arange(n_xz),
                               indexing="ij"), -1).reshape(-1, 3)
    pos = ((idx[:, None, :] + FCC_BASIS[None]).reshape(-1, 3) + 0.25) * a
    n = len(pos)
    box = Box((0, -a, 0), (n_xz * a, n_y * a + a, n_xz * a))
    # neighbour bonds of the perfect lattice (cell list free: the 12 FCC offsets)
    offsets = np.array([[sx, sy, 0] for sx in (-.5, .5) for sy in (-.5, .5)]
                       + [[sx, 0, sz] for sx in (-.5, .5) for sz in (-.5, .5)]
                       + [[0, sy, sz] for sy in (-.5, .5) for sz in (-.5, .5)]) * a
    # sites sit at half-integer multiples of a/2 (the a/4 offset): floor gives exact keys
    key = {tuple(np.floor(p / (a / 2)).astype(int)): k for k, p in enumerate(pos)}
    L = np.array([n_xz, 0, n_xz]) * 2
    pairs = []
    for k, p in enumerate(pos):
        for off in offsets:
            q = np.floor((p + off) / (a / 2)).astype(int)
            q[[0, 2]] %= L[[0, 2]]
            m = key.get(tuple(q))
            if m is not None and m > k:
                pairs.append((k, m, off))
    keep = rng.random(len(pairs)) < z_target * n / 2 / len(pairs)
    i = np.array([p[0] for p, ok in zip(pairs, keep, strict=True) if ok])
    j = np.array([p[1] for p, ok in zip(pairs, keep, strict=True) if ok])
    b = np.array([p[2] for p, ok in zip(pairs, keep, strict=True) if ok])
    pos = pos + rng.normal(0, 0.02 * D, pos.shape)
    layer = np.round((pos[:, 1] - a / 4) / (a / 2)).astype(int)
    frozen = (layer == 0) | (layer == layer.max())
    vel = rng.normal(0, 0.05, (n, 3))
    vel[frozen] = 0
    parts = Particles(np.arange(n), np.zeros(n, np.int32), np.full(n, D / 2),
                      np.full(n, 1050 * np.pi / 6 * D**3), pos, vel, np.zeros((n, 3)), frozen)
    f = rng.normal(size=(len(i), 3))
    contacts = Contacts(i, j, f, b, pos[i] + 0.5 * b)
    return Frame(0.0, box, parts, contacts, {"bottom_y": pos[layer == 0, 1].mean(),
                                            "top_y": pos[layer == layer.max(), 1].mean()})


# ------------------------------------------------------------------- plain numpy reference
def _marginal(y, c):
    b = np.minimum(np.abs(y) / c, 1.0)
    return LUCY_NORM_1D / c * (1 - 5 * b**2 + 15 * b**4 - 16 * b**5 + 5 * b**6)


def _cdf(y, c):
    b = np.minimum(np.abs(y) / c, 1.0)
    g = LUCY_NORM_1D * (b - 5 / 3 * b**3 + 3 * b**5 - 8 / 3 * b**6 + 5 / 7 * b**7)
    return 0.5 + np.sign(y) * g


def numpy_fields(frame: Frame, grid: YGrid, c: float) -> dict:
    """The same fields as CoarseGrainer on a wall-bounded box, as dense matrix products."""
    area = frame.box.lengths[0] * frame.box.lengths[2]
    yp = grid.points[:, None]
    part = particle_sources(frame)
    w = _marginal(yp - part.start[None, :, 1], c)  # (bins, N)
    sums = w @ part.w0 / area
    stress, boundary = contact_sources(frame)
    l = stress.seg[:, 1]
    u = yp - stress.start[None, :, 1]
    short = np.abs(l) < 1e-5 * c
    safe = np.where(short, 1.0, l)
    g = np.where(short, _marginal(u - 0.5 * l, c), (_cdf(u, c) - _cdf(u - l, c)) / safe)
    contact = g @ stress.w0 / area
    bnd = _marginal(yp - boundary.start[None, :, 1], c) @ boundary.w0 / area
    rho, mom = sums[:, 0], sums[:, 2:5]
    mvv = sums[:, 5:14].reshape(-1, 3, 3)
    inv = np.where(rho > 0, 1 / np.where(rho > 0, rho, 1), 0)
    return {"rho": rho, "phi": sums[:, 1], "momentum": mom,
            "kinetic_stress": mvv - mom[:, :, None] * mom[:, None, :] * inv[:, None, None],
            "contact_stress": contact.reshape(-1, 3, 3), "boundary_force": bnd}


def _best_of(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=4000)
    ap.add_argument("--bins", type=int, default=50)
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    frame = dense_packing(args.n)
    c = 2 * D
    grid = YGrid(frame.box.lo[1], frame.box.hi[1], args.bins)
    cg = CoarseGrainer(grid, cutoff=c, keep_frames=True)
    cg.compute(frame)  # compile (or load the cached kernels)
    t_numba = _best_of(lambda: cg.compute(frame, reset=True), args.repeats)
    t_numpy = _best_of(lambda: numpy_fields(frame, grid, c), max(3, args.repeats // 4))
    ref = numpy_fields(frame, grid, c)
    worst = max(float(np.max(np.abs(cg.frame_series(k)[0] - v)) / np.max(np.abs(v)))
                for k, v in ref.items())
    n = len(frame.particles)
    print(json.dumps({
        "n_particles": n, "n_flowing": int((~frame.particles.frozen).sum()),
        "n_contacts": len(frame.contacts),
        "z_per_particle": round(2 * len(frame.contacts) / n, 3), "n_bins": args.bins,
        "cutoff_D": c / D, "seconds_per_snapshot_numba": round(t_numba, 5),
        "seconds_per_snapshot_numpy": round(t_numpy, 5),
        "numpy_over_numba": round(t_numpy / t_numba, 2), "max_rel_difference": worst,
        "threads": 1,
    }, indent=1))


if __name__ == "__main__":
    main()
