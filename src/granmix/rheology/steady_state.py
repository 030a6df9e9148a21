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
