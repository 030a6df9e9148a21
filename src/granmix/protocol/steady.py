"""The protocol's steady-state test (docs/protocol.md#steady-state).

Over the last ``STEADY_CHUNKS`` transient chunks, every monitored series but the gap must pass
:func:`granmix.rheology.steady_state.steady_start` with ``rel_tol``, and the gap ten times
tighter: the pressure error of the sampling window is the servo's mean velocity over its
damping speed, i.e. the gap's drift.
"""

from __future__ import annotations

import numpy as np

from granmix.rheology.steady_state import steady_start

STEADY_CHUNKS = 10  # chunks per steady window (the criterion's sample count)
GAP_TIGHTER = 10  # the gap must settle this many times tighter than the other series


def is_steady(history: list[dict], rel_tol: float) -> bool:
    """Whether the last STEADY_CHUNKS entries of ``history`` (dicts of series values, one of
    them ``"gap"``) pass the criterion."""
    if len(history) < STEADY_CHUNKS:
        return False
    last = history[-STEADY_CHUNKS:]
    series = {k: np.array([h[k] for h in last]) for k in last[0]}
    gap = series.pop("gap")
    rest_ok = steady_start(series, STEADY_CHUNKS, rel_tol) is not None
    gap_ok = steady_start({"gap": gap}, STEADY_CHUNKS, rel_tol / GAP_TIGHTER) is not None
    return rest_ok and gap_ok
