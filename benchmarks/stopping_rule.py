"""How honest is sampling to a target error? The stopping rule on series of known error.

Sampling to a target (granmix.protocol.target) decides again and again on a growing series;
this script runs that decision, as the protocol does, on seeded AR(1) noise whose mean and
standard error are known exactly, and reports per correlation time:

- coverage: how often the reported 95 % interval (mean +- 1.96 stderr at the stop) holds the
  true mean (0.95 for an honest error);
- P(true > 1.1 target): how often the true standard error at the stop exceeds the target by
  more than 10 %;
- the median snapshots sampled (the cost), against what the target needs in truth;
- one drifting case: the same noise with a start 3 sigma high relaxing over 60 snapshots (a
  chained run that compacted past its steady density).

Only phi carries a target (0.002, noise sd 0.01, window 20 snapshots, cap 4000); mu is white
noise without a target (it still enters the transient cut, as in a run). Run it from the
repository (one core, about 10 s):

    python benchmarks/stopping_rule.py [--trials 300]
"""

from __future__ import annotations

import argparse
import math

import numpy as np
from scipy.signal import lfilter

from granmix.protocol.target import sampling_decision

SD, TARGET, WINDOW, CAP = 0.01, 0.002, 20, 4000


def ar1(n: int, tau: float, rng) -> np.ndarray:
    """Unit-variance AR(1) series of correlation time ``tau`` samples, started stationary."""
    a = math.exp(-1.0 / tau)
    e = rng.standard_normal(n) * math.sqrt(1.0 - a * a)
    e[0] = rng.standard_normal()
    return lfilter([1.0], [1.0, -a], e)


def true_stderr(n: int, tau: float) -> float:
    """Exact standard error of the mean of n samples of SD x ar1(tau)."""
    a = math.exp(-1.0 / tau)
    g = (1 + a) / (1 - a) - 2 * a * (1 - a**n) / (n * (1 - a) ** 2)
    return SD * math.sqrt(g / n)


def stop(x: np.ndarray, mu: np.ndarray):
    """Run the protocol's decisions on phi = ``x``: (snapshots sampled, set aside, decision)."""
    n = WINDOW
    while True:
        d = sampling_decision([{"mu": m, "phi": p} for m, p in zip(mu[:n], x[:n], strict=True)],
                              n, CAP, None, TARGET)
        if d.extra == 0:
            return n, d.transient, d
        n += d.extra


def case(tau: float, trials: int, seed: int, drift: tuple[float, float] | None = None) -> dict:
    rng = np.random.default_rng(seed)
    covered, over, sampled = [], [], []
    for _ in range(trials):
        x = SD * ar1(CAP, tau, rng)
        if drift is not None:
            x += drift[0] * SD * np.exp(-np.arange(CAP) / drift[1])
        n, cut, d = stop(x, 0.4 + 0.02 * rng.standard_normal(CAP))
        covered.append(abs(x[cut:n].mean()) <= 1.96 * d.phi_stderr)
        over.append(true_stderr(n - cut, tau) > 1.1 * TARGET)
        sampled.append(n)
    a = math.exp(-1.0 / tau)
    needed = (SD / TARGET) ** 2 * (1 + a) / (1 - a)
    return {"coverage": float(np.mean(covered)), "over": float(np.mean(over)),
            "median_n": float(np.median(sampled)), "needed_n": needed}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print("case          coverage  P(true>1.1 target)  median n  (needed)")
    for tau in (1, 2, 5, 10):
        r = case(tau, args.trials, args.seed)
        print(f"tau {tau:<4g}      {r['coverage']:.3f}     {r['over']:.2f}"
              f"                {r['median_n']:6.0f}    ({r['needed_n']:.0f})", flush=True)
    r = case(2, args.trials, args.seed, drift=(3.0, 60.0))
    print(f"tau 2, drift  {r['coverage']:.3f}     {r['over']:.2f}"
          f"                {r['median_n']:6.0f}    ({r['needed_n']:.0f})")


if __name__ == "__main__":
    main()
