"""The protocol's steady-state test (docs/protocol.md#steady-state).

Over a window of the last ``STEADY_CHUNKS`` transient chunks, every monitored series but the gap
must pass :func:`granmix.rheology.steady_state.steady_start` with ``rel_tol``, and the gap ten
times tighter: the pressure error of the sampling window is the servo's mean velocity over its
damping speed, i.e. the gap's drift. The test must also hold for the window ending
``STEADY_PERSISTENCE`` chunks (half a window) earlier: the halves of one window agree at the
turning point of an overshoot too (a bed dilating past its steady gap and settling back, the
top at the window's centre), and the window half a window earlier then straddles the rise.
"""

from __future__ import annotations

import numpy as np

from granmix.rheology.steady_state import steady_start

STEADY_CHUNKS = 10  # chunks per steady window (the criterion's sample count)
STEADY_PERSISTENCE = STEADY_CHUNKS // 2  # the window this many chunks earlier must pass too
GAP_TIGHTER = 10  # the gap must settle this many times tighter than the other series


def _window_passes(last: list[dict], rel_tol: float) -> bool:
    series = {k: np.array([h[k] for h in last]) for k in last[0]}
    gap = series.pop("gap")
    rest_ok = steady_start(series, STEADY_CHUNKS, rel_tol) is not None
    gap_ok = steady_start({"gap": gap}, STEADY_CHUNKS, rel_tol / GAP_TIGHTER) is not None
    return rest_ok and gap_ok


def is_steady(history: list[dict], rel_tol: float) -> bool:
    """Whether the windows of STEADY_CHUNKS entries of ``history`` (dicts of series values, one
    of them ``"gap"``) ending at its last entry and STEADY_PERSISTENCE entries before it pass."""
    n = len(history)
    if n < STEADY_CHUNKS + STEADY_PERSISTENCE:
        return False
    return all(_window_passes(history[end - STEADY_CHUNKS:end], rel_tol)
               for end in (n - STEADY_PERSISTENCE, n))
