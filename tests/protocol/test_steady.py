"""The protocol's steady-state test (granmix.protocol.steady) on series of known shape."""

import numpy as np

from granmix.protocol.steady import GAP_TIGHTER, STEADY_CHUNKS, STEADY_PERSISTENCE, is_steady
from granmix.rheology.steady_state import steady_start

REL_TOL = 0.05


def _history(gap):
    return [{"gap": float(g), "shear": 1.0} for g in gap]


def test_a_flat_history_is_steady_once_it_persists():
    flat = np.ones(STEADY_CHUNKS + STEADY_PERSISTENCE)
    assert is_steady(_history(flat), REL_TOL)
    assert not is_steady(_history(flat[:-1]), REL_TOL)  # one window short


def test_the_turning_point_of_an_overshoot_is_not_steady():
    """A gap that dilates 2 % past its final value and settles back (a parabola, top at the
    centre of the last window): that window's halves agree exactly, so the one-window criterion
    passes there; the window half a window earlier straddles the rise and fails, so the test
    fails."""
    n = STEADY_CHUNKS + STEADY_PERSISTENCE
    t = np.arange(n) - (n - 1 - (STEADY_CHUNKS - 1) / 2)  # 0 at the last window's centre
    gap = 1.0 + 0.02 * (1.0 - (t / STEADY_CHUNKS) ** 2)
    last = gap[-STEADY_CHUNKS:]
    assert steady_start({"gap": last}, STEADY_CHUNKS, REL_TOL / GAP_TIGHTER) is not None
    assert not is_steady(_history(gap), REL_TOL)
