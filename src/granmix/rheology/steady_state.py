"""Steady-state detection for a sheared run (docs/protocol.md#steady-state).

Criterion (documented, tested): a set of monitored time series (the top plate's shear force and
the bed height, or any others) is steady at sample k when, over the trailing window of ``window``
samples ending at k, the means of the window's first and second halves differ by less than
``rel_tol`` times the magnitude of the window mean, for every series. A drifting series (a
compaction, a dilation after a speed change, a shear-force overshoot) fails it; a stationary one
passes once the window averages out its fluctuations. The first k that passes is the steady start.

Choosing ``window``: long enough that the fluctuations of a half-window mean are well below
``rel_tol`` (the shear force of a small cell fluctuates by tens of per cent from sample to sample,
so the window should hold at least ~20 decorrelated samples; the shear-cell protocol uses a
window of about one strain unit).

After the fact, :func:`mser_truncation` finds how much of a recorded series' start still
belongs to the transient (sampling to a target error uses it on the sampled mu and phi: a drift
too slow for the window above).
"""

from __future__ import annotations

import numpy as np

from granmix.core.errors import InputError


def half_window_drift(x: np.ndarray) -> float:
    """|mean(second half) - mean(first half)| / |mean(all)| of a 1D series [-].

    Returns inf when the mean is zero (a relative drift is undefined there).
    """
    x = np.asarray(x, dtype=float)
    h = len(x) // 2
    if h == 0:
        return np.inf
    scale = abs(np.mean(x))
    if scale == 0.0:
        return np.inf
    return abs(np.mean(x[-h:]) - np.mean(x[:h])) / scale


def steady_start(series: dict[str, np.ndarray], window: int, rel_tol: float = 0.02) -> int | None:
    """Index of the first sample at which every series is steady, or None.

    Parameters
    ----------
    series : dict name -> 1D array, all of the same length (samples in time order)
    window : int >= 4, trailing window length in samples
    rel_tol : float > 0, allowed relative drift between the window's halves
    """
    if window < 4:
        raise InputError("window", window, "an integer >= 4 samples")
    if not rel_tol > 0:
        raise InputError("rel_tol", rel_tol, "> 0")
    arrays = [np.asarray(v, dtype=float) for v in series.values()]
    if not arrays:
        raise InputError("series", {}, "at least one monitored series")
    n = len(arrays[0])
    if any(len(a) != n for a in arrays):
        raise InputError("series", {k: len(v) for k, v in series.items()}, "equal lengths")
    for k in range(window, n + 1):
        if all(half_window_drift(a[k - window:k]) < rel_tol for a in arrays):
            return k - 1
    return None


#: Batch size of the truncation rule (MSER-5: White, Cobb & Spratt 2000).
MSER_BATCH = 5


def mser_truncation(x: np.ndarray, batch: int = MSER_BATCH) -> int:
    """Leading samples of ``x`` that belong to the initial transient, by MSER-``batch``.

    The marginal standard error rule (White, Simulation 69, 323, 1997; batched, White, Cobb &
    Spratt, Proc. Winter Sim. Conf. 2000): with ``z_1 .. z_k`` the means of consecutive batches
    of ``batch`` samples, truncate the ``d`` batches that minimise

        MSER(d) = sum_{j > d} (z_j - mean(z_{d+1..k}))^2 / (k - d)^2,

    the squared standard error of the truncated mean, as if its batches were independent.
    Dropping a drifting start lowers the variance more than it shortens the series; dropping
    part of a stationary series raises MSER on average (~sigma^2 / (k - d)), so the minimum
    stays near the start. ``d`` is searched over the first half of the batches, the rule's
    usual bound (a minimum over a short tail is the noise of a few batches): a series still
    drifting, or too short to tell, loses its first half, and what is judged is its second.
    Returns ``d * batch`` (0 for fewer than 4 batches).
    """
    x = np.asarray(x, dtype=float)
    k = len(x) // batch
    if k < 4:
        return 0
    z = x[: k * batch].reshape(k, batch).mean(axis=1)
    z = z - z.mean()  # the sums below then lose no digits to a large mean
    tail_n = np.arange(k, 0, -1, dtype=float)  # k - d for d = 0 .. k-1
    s1 = np.cumsum(z[::-1])[::-1]
    s2 = np.cumsum((z * z)[::-1])[::-1]
    mser = (s2 - s1 * s1 / tail_n) / tail_n**2
    return int(np.argmin(mser[: k // 2 + 1])) * batch
