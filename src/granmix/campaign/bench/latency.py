"""Core-to-core latency: how long one core waits for a cache line another core just wrote.

Two numba threads bounce one int64 between them (``rounds`` round trips, release stores and
acquire loads, each thread spinning on the other's last write); the one-way latency is the
wall time over ``2 rounds`` [ns]. On a cloud VM it says whether the host runs the two vCPUs on
one last-level cache: measured on a 2-core AMD EPYC VM, ~30-55 ns on one L3 and ~170-240 ns on
two, the host switching between them every few seconds to minutes. granmix's threads read, at
every step, the rows another thread wrote (:mod:`granmix.engine.forces`), so a multi-thread rate
follows this number (benchmarks/results/SUMMARY.md, "Two vCPUs, two speeds"): ``time_engine``
records it before and after each multi-thread timing.
"""

from __future__ import annotations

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


@njit(cache=True, parallel=True)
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
    """Fastest of ``repeats`` measured one-way core-to-core latencies [ns]; None when numba has
    fewer than two threads or a bounce gave up (the two threads did not run side by side)."""
    if numba.config.NUMBA_NUM_THREADS < 2:
        return None
    # The flag is element 8 of 16 (128 bytes, aligned to at least 16): its 64-byte cache line
    # lies inside the buffer, so nothing else shares it.
    flag = np.zeros(16, dtype=np.int64)[8:9]
    previous = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        if _bounce(flag, 10):  # compile, start the threads
            return None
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
        numba.set_num_threads(previous)


def latency_text(values) -> str:
    """Latencies [ns] as ``"41/43"``, ``"?"`` for a probe that gave none (one thread, or the
    bounce gave up): the form of the benchmark tables and lines."""
    return "/".join("?" if ns is None else f"{ns:.0f}" for ns in values)
