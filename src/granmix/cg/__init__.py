"""granmix.cg: coarse graining (docs/coarse-graining.md) as grid x kernel x fields.

The compute object :class:`CoarseGrainer` accumulates frames on a :class:`YGrid` (x-z averaged
planar profiles, via the Lucy kernel's exact marginal) or a :class:`Grid3D`.
"""

from granmix.cg.coarse_grainer import CoarseGrainer
from granmix.cg.grids import Grid3D, YGrid
from granmix.cg.kernels import kernel_std, lucy_line, lucy_marginal, lucy_marginal_line, lucy_psi
from granmix.cg.pipeline import profile_frames, write_netcdf

__all__ = [
    "CoarseGrainer",
    "Grid3D",
    "YGrid",
    "kernel_std",
    "lucy_line",
    "lucy_marginal",
    "lucy_marginal_line",
    "lucy_psi",
    "profile_frames",
    "write_netcdf",
]
