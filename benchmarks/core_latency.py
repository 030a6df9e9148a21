"""Core-to-core latency of this machine, one line (:mod:`granmix.campaign.bench.latency`).

On the 2-core AMD EPYC VM of benchmarks/results/SUMMARY.md it read ~30-55 ns when the host ran
the two vCPUs on one L3 and ~170-240 ns when on two; `vs_lammps.py` and `granmix bench` record
it around every multi-thread row.

    python benchmarks/core_latency.py [--rounds 200000] [--repeats 5]
"""

from __future__ import annotations

import argparse

from granmix.campaign.bench.latency import one_way_latency_ns


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    ns = one_way_latency_ns(args.rounds, args.repeats)
    print("core-to-core latency: needs two numba threads that both run" if ns is None
          else f"core-to-core latency one-way: {ns:.0f} ns")


if __name__ == "__main__":
    main()
