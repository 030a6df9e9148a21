"""Initial states: loose packings, rough plates, the plane-shear cell and the Lees-Edwards box.

Setup sits below the engine (it must not import granmix.engine): it hands the engine plain
arrays in an :class:`InitialState`.
"""

from granmix.setup.cells import LeesEdwardsCell, PlaneShearCell
from granmix.setup.packing import (
    MAX_INSERTION_SOLID_FRACTION,
    InsertionError,
    Packing,
    random_loose_packing,
)
from granmix.setup.plates import RoughPlate, rough_plate
from granmix.setup.sizes import counts_for_number, counts_for_volume
from granmix.setup.state import (
    GROUP_BED,
    GROUP_BOTTOM_PLATE,
    GROUP_NAMES,
    GROUP_TOP_PLATE,
    InitialState,
)

__all__ = [
    "GROUP_BED",
    "GROUP_BOTTOM_PLATE",
    "GROUP_NAMES",
    "GROUP_TOP_PLATE",
    "MAX_INSERTION_SOLID_FRACTION",
    "InitialState",
    "InsertionError",
    "LeesEdwardsCell",
    "Packing",
    "PlaneShearCell",
    "RoughPlate",
    "counts_for_number",
    "counts_for_volume",
    "random_loose_packing",
    "rough_plate",
]
