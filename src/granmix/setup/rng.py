"""Seeds: every random choice of setup comes from one integer through numpy's SeedSequence."""

from __future__ import annotations

import numpy as np

from granmix.core.errors import InputError


def as_generator(seed) -> np.random.Generator:
    """A Generator from an int >= 0, a SeedSequence or a Generator (passed through)."""
    if isinstance(seed, np.random.Generator):
        return seed
    if isinstance(seed, np.random.SeedSequence):
        return np.random.default_rng(seed)
    return np.random.default_rng(check_seed(seed))


def check_seed(seed) -> int:
    """Return ``seed`` as an int if it is an integer >= 0, else raise InputError."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise InputError("seed", seed, "an integer >= 0 (runs are reproducible from it)")
    return int(seed)


def child_generators(seed: int, n: int) -> list[np.random.Generator]:
    """``n`` independent generators spawned from ``seed`` (one per random part of a cell)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(check_seed(seed)).spawn(n)]
