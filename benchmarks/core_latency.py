"""Core-to-core latency: how long one core waits for a cache line another core just wrote.

Two numba threads bounce one int64 between them (``rounds`` round trips, release stores and
acquire loads, each spinning on the other's last write); the one-way latency is the wall time
over ``2 rounds`` [ns]. On a 2-core cloud VM it is the number that says whether the two vCPUs
share a last-level cache: measured on the AMD EPYC VM of benchmarks/results/SUMMARY.md, ~40-55 ns
when the host runs them on one L3 and ~170-240 ns when on two, switching every few seconds to
minutes. granmix's two threads read the rows the other thread wrote at every step, so its
2-thread rate follows this number (SUMMARY.md, "Two vCPUs, two speeds"); `vs_lammps.py`
records it at the start and end of a run.

    python benchmarks/core_latency.py [--rounds 200000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from numba import njit, prange, types
from numba.core import cgutils
from numba.extending import intrinsic

#: Spins of one wait after which the bounce gives up (the other thread never ran).
MAX_SPINS = 200_000_000


def _pointer(context, builder, aryty, ary_value, index):
    ary = context.make_array(aryty)(context, builder, ary_value)
    return cgutils.get_item_pointer(context, builder, aryty, ary, [index], wraparound=False)


@intrinsic
def _load_acquire(typingctx, arr, i):
    def codegen(context, builder, signature, args):
        ptr = _pointer(context, builder, signature.args[0], args[0], args[1])
        return builder.load_atomic(ptr, ordering="acquire", align=8)

    return types.int64(arr, i), codegen


@intrinsic
def _store_release(typingctx, arr, i, value):
    def codegen(context, builder, signature, args):
        ptr = _pointer(context, builder, signature.args[0], args[0], args[1])
        builder.store_atomic(args[2], ptr, ordering="release", align=8)
        return context.get_dummy_value()

    return types.void(arr, i, value), codegen


@njit(parallel=True)
def _bounce(flag, rounds):
    """Thread 0 writes 2k + 1 and waits for 2k + 2; thread 1 answers. Returns 0, or 1 when a
    wait exceeded MAX_SPINS."""
    failed = np.zeros(2, dtype=np.int64)
    for t in prange(2):
        for k in range(rounds):
            if t == 0:
                _store_release(flag, 0, np.int64(2 * k + 1))
                wait_for = 2 * k + 2
            else:
                wait_for = 2 * k + 1
            spins = 0
            while _load_acquire(flag, 0) != wait_for and spins < MAX_SPINS:
                spins += 1
            if spins >= MAX_SPINS:
                failed[t] = 1
                break
            if t == 1:
                _store_release(flag, 0, np.int64(2 * k + 2))
    return failed.max()


def one_way_latency_ns(rounds: int = 200_000, repeats: int = 5) -> float | None:
    """Fastest of ``repeats`` measured one-way core-to-core latencies [ns]; None with fewer than
    two numba threads or when a bounce gave up."""
    if numba.get_num_threads() < 2:
        return None
    # One int64 per 64-byte line, alone in its line: nothing else shares it.
    flag = np.zeros(16, dtype=np.int64)[8:9]
    numba.set_num_threads(2)
    try:
        _bounce(flag, 10)  # compile, start the threads
        best = None
        for _ in range(repeats):
            flag[0] = 0
            t0 = time.perf_counter()
            failed = _bounce(flag, rounds)
            wall = time.perf_counter() - t0
            if failed:
                return None
            ns = wall / (2 * rounds) * 1e9
            best = ns if best is None else min(best, ns)
        return best
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    ns = one_way_latency_ns(args.rounds, args.repeats)
    print("core-to-core latency: needs two numba threads" if ns is None
          else f"core-to-core latency one-way: {ns:.0f} ns")


if __name__ == "__main__":
    main()
