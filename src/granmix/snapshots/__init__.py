"""Snapshots: a run's frames in HDF5 (docs/protocol.md#sampling), exports for ParaView (VTK)
and OVITO (LAMMPS dump), and atomic file writes for every output of the project."""

from granmix.snapshots.atomic import (
    atomic_open,
    atomic_write_bytes,
    atomic_write_json,
    atomic_write_text,
    ensure_writable_dir,
)
from granmix.snapshots.errors import OutputPathError, SnapshotFormatError
from granmix.snapshots.export import export_lammps_dump, export_vtk_series
from granmix.snapshots.hdf5 import (
    FORMAT_NAME,
    SCHEMA_VERSION,
    SnapshotReader,
    SnapshotWriter,
    open_snapshots,
    repair_snapshots,
)
from granmix.snapshots.lammps_dump import (
    DumpBlock,
    frame_from_dump,
    read_lammps_dump,
    write_lammps_dump,
    write_lammps_local_dump,
)
from granmix.snapshots.metadata import GEOMETRIES, run_attrs, validate_run_attrs
from granmix.snapshots.vtk import (
    read_vtk_arrays,
    write_pvd,
    write_vtk_contacts,
    write_vtk_particles,
)

__all__ = [
    "FORMAT_NAME",
    "GEOMETRIES",
    "SCHEMA_VERSION",
    "DumpBlock",
    "OutputPathError",
    "SnapshotFormatError",
    "SnapshotReader",
    "SnapshotWriter",
    "atomic_open",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "ensure_writable_dir",
    "export_lammps_dump",
    "export_vtk_series",
    "frame_from_dump",
    "open_snapshots",
    "read_lammps_dump",
    "read_vtk_arrays",
    "repair_snapshots",
    "run_attrs",
    "validate_run_attrs",
    "write_lammps_dump",
    "write_lammps_local_dump",
    "write_pvd",
    "write_vtk_contacts",
    "write_vtk_particles",
]
