"""granmix.continuum: steady 1-D continuum flows solved with a local mu(I)-phi(I) rheology.

:mod:`~granmix.continuum.rheology` says which laws (the paper's, a ``granmix fit`` output, a
calibration file); :mod:`~granmix.continuum.flows` solves a layer down a slope and plane shear
between plates (docs/continuum.md).
"""

from granmix.continuum.flows import (
    FlowProfile,
    NoSteadyFlow,
    bagnold_velocity,
    plane_shear,
    slope_flow,
)
from granmix.continuum.rheology import LocalRheology, from_calibration, from_fit, from_mixture

__all__ = [
    "FlowProfile",
    "LocalRheology",
    "NoSteadyFlow",
    "bagnold_velocity",
    "from_calibration",
    "from_fit",
    "from_mixture",
    "plane_shear",
    "slope_flow",
]
