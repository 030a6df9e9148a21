"""The numba engine's cells, each a protocol driver (docs/cells.md): the plane-shear cell
(:mod:`.plane`) and the Lees-Edwards box (:mod:`.lees_edwards`); :mod:`.base` holds what they
share (the engine Simulation of a run config, the geometry-free driver methods)."""

from granmix.campaign.cells.base import NumbaCell, SnapshotSink, contact_law, new_simulation
from granmix.campaign.cells.lees_edwards import BulkCell, build_bulk_cell
from granmix.campaign.cells.plane import Cell, build_cell


def build_cell_of(cfg, *, threads: int | None = None):
    """The cell ``cfg.cell.kind`` names, built and not yet compacted."""
    if cfg.cell.kind == "lees_edwards":
        return build_bulk_cell(cfg, threads=threads)
    return build_cell(cfg, threads=threads)


__all__ = ["BulkCell", "Cell", "NumbaCell", "SnapshotSink", "build_bulk_cell", "build_cell",
           "build_cell_of", "contact_law", "new_simulation"]
