"""Whole-run exports: a snapshot file to a ParaView series or to LAMMPS dumps for OVITO."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from granmix.snapshots.atomic import atomic_open, ensure_writable_dir
from granmix.snapshots.hdf5 import SnapshotReader, open_snapshots
from granmix.snapshots.lammps_dump import format_atoms, format_contacts
from granmix.snapshots.vtk import write_pvd, write_vtk_contacts, write_vtk_particles


def _reader(source):
    return (source, False) if isinstance(source, SnapshotReader) else (open_snapshots(source),
                                                                       True)


def export_vtk_series(source, folder, *, stem: str = "particles", contacts: bool = True,
                      every: int = 1):
    """Write ``<stem>_NNNNNN.vtp`` per snapshot (and ``<stem>_contacts_NNNNNN.vtp``) plus
    ``<stem>.pvd`` (and ``<stem>_contacts.pvd``) in ``folder``; returns the .pvd paths.

    ``source`` is a snapshot file path or an open :class:`SnapshotReader`. Files are numbered
    by snapshot index; times in the .pvd are the snapshots' times [s]. ``every``: only every
    k-th snapshot (the first included).
    """
    reader, own = _reader(source)
    folder = ensure_writable_dir(folder)
    try:
        particles, forces = [], []
        for k, (index, frame) in enumerate(zip(reader.indices, reader, strict=True)):
            if k % every:
                continue
            name = f"{stem}_{int(index):06d}.vtp"
            particles.append((frame.time, write_vtk_particles(folder / name, frame)))
            if contacts:
                cname = f"{stem}_contacts_{int(index):06d}.vtp"
                forces.append((frame.time, write_vtk_contacts(folder / cname, frame)))
        out = [write_pvd(folder / f"{stem}.pvd", particles)]
        if contacts:
            out.append(write_pvd(folder / f"{stem}_contacts.pvd", forces))
        return out
    finally:
        if own:
            reader.close()


def export_lammps_dump(source, path, *, contacts_path=None, dt: float | None = None,
                       every: int = 1):
    """Write the snapshots (every ``every``-th, the first included) to one LAMMPS dump (and
    the contacts to a local dump), atomically.

    Timesteps are the snapshot indices, or ``round(time / dt)`` when the step ``dt`` [s] is
    given (OVITO shows them; the exact times are in ``ITEM: TIME``).
    """
    reader, own = _reader(source)
    try:
        steps = (reader.indices if dt is None
                 else np.rint(reader.times / float(dt)).astype(np.int64))
        with atomic_open(path, "w") as fh:
            for k, (step, frame) in enumerate(zip(steps, reader, strict=True)):
                if k % every == 0:
                    fh.write(format_atoms(frame, int(step)))
        if contacts_path is not None:
            with atomic_open(contacts_path, "w") as fh:
                for k, (step, frame) in enumerate(zip(steps, reader, strict=True)):
                    if k % every == 0:
                        fh.write(format_contacts(frame, int(step)))
        return Path(path)
    finally:
        if own:
            reader.close()
