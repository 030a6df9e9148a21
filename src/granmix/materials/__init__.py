"""Materials: phases, mixtures by volume fraction, their statistics and pair tables."""

from granmix.materials.mixture import Mixture
from granmix.materials.pairs import (
    PairTables,
    damping_ratio,
    effective_mass,
    pair_friction,
    pair_tables,
)
from granmix.materials.phase import Phase

__all__ = [
    "Mixture",
    "PairTables",
    "Phase",
    "damping_ratio",
    "effective_mass",
    "pair_friction",
    "pair_tables",
]
