"""The fields of one frame on one grid (docs/coarse-graining.md#fields): scatter, then combine.

``frame_fields`` returns the per-frame densities from which every time-averaged field follows:
rho, phi, momentum, kinetic_stress (sum m v v psi - j j / rho, fluctuations about this frame's
CG velocity), contact_stress and boundary_force.
"""

from __future__ import annotations

import numpy as np

from granmix.cg.grids import Grid3D, YGrid
from granmix.cg.sources import Sources, contact_sources, particle_sources
from granmix.cg.sums import scatter_3d, scatter_y

VEC = ("i",)
TEN = ("i", "j")
FIELD_META = {
    "rho": {"tail": (), "units": "kg m-3", "long_name": "mass density"},
    "phi": {"tail": (), "units": "1", "long_name": "solid fraction"},
    "momentum": {"tail": VEC, "units": "kg m-2 s-1", "long_name": "momentum density"},
    "velocity": {"tail": VEC, "units": "m s-1", "long_name": "velocity <j>/<rho>"},
    "kinetic_stress": {"tail": TEN, "units": "Pa",
                       "long_name": "kinetic stress sum m v v psi - rho V V"},
    "contact_stress": {"tail": TEN, "units": "Pa",
                       "long_name": "contact stress, compression positive"},
    "stress": {"tail": TEN, "units": "Pa", "long_name": "total stress, compression positive"},
    "boundary_force": {"tail": VEC, "units": "N m-3",
                       "long_name": "boundary interaction force density"},
    "T": {"tail": (), "units": "m2 s-2", "long_name": "granular temperature tr(sigma^k)/(3 rho)"},
}
FRAME_FIELDS = ("rho", "phi", "momentum", "kinetic_stress", "contact_stress", "boundary_force")


def scatter_sources(sources: Sources, grid, cutoff: float, box) -> np.ndarray:
    """Scatter sources on the grid: (n_points..., q) densities (per m on a YGrid, per m^3 in 3D)."""
    q = sources.w0.shape[1]
    period_y = float(box.lengths[1]) if box.periodic[1] else 0.0
    if isinstance(grid, YGrid):
        out = np.zeros((grid.n_bins, q))
        if len(sources.start):
            scatter_y(np.ascontiguousarray(sources.start[:, 1]),
                      np.ascontiguousarray(sources.seg[:, 1]), sources.w0, sources.w1,
                      sources.w2, float(grid.points[0]), float(grid.spacing), cutoff, period_y,
                      out)
        # x-z average over the periodic cross-section: the marginal integrates the kernel over the
        # whole x-z plane, and the sum over periodic images of one period is that integral
        return out / (float(box.lengths[0]) * float(box.lengths[2]))
    out = np.zeros((*grid.shape, q))
    if len(sources.start):
        xy_offset = float(box.xy_offset) if box.periodic[1] else 0.0
        scatter_3d(sources.start, sources.seg, sources.w0, sources.w1, sources.w2,
                   np.array(grid.lo), np.array(grid.spacing), bool(box.periodic[0]),
                   bool(box.periodic[2]), cutoff, period_y, xy_offset, out)
    return out


def frame_fields(frame, grid: YGrid | Grid3D, cutoff: float) -> dict[str, np.ndarray]:
    """Per-frame CG densities of ``frame`` on ``grid`` with a Lucy kernel of cutoff c [m].

    Returns
    -------
    dict
        rho [kg/m^3], phi [1], momentum (..., 3) [kg/(m^2 s)], kinetic_stress (..., 3, 3) [Pa],
        contact_stress (..., 3, 3) [Pa], boundary_force (..., 3) [N/m^3].
    """
    box = frame.box
    if isinstance(grid, Grid3D):
        grid.check_spans(box)
    part = scatter_sources(particle_sources(frame), grid, cutoff, box)
    stress_src, boundary_src = contact_sources(frame)
    contact = scatter_sources(stress_src, grid, cutoff, box)
    boundary = scatter_sources(boundary_src, grid, cutoff, box)
    lead = part.shape[:-1]
    rho = part[..., 0]
    momentum = part[..., 2:5]
    mvv = part[..., 5:14].reshape(*lead, 3, 3)
    with np.errstate(invalid="ignore", divide="ignore"):
        inv_rho = np.where(rho > 0, 1.0 / rho, 0.0)
    kinetic = mvv - momentum[..., :, None] * momentum[..., None, :] * inv_rho[..., None, None]
    return {
        "rho": rho.copy(),
        "phi": part[..., 1].copy(),
        "momentum": momentum.copy(),
        "kinetic_stress": kinetic,
        "contact_stress": contact.reshape(*lead, 3, 3),
        "boundary_force": boundary,
    }


def new_accumulators(fields: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Zeroed arrays shaped like one frame's fields, in ``FRAME_FIELDS`` order."""
    return {name: np.zeros_like(fields[name]) for name in FRAME_FIELDS}
