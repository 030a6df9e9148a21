"""One Frame <-> one HDF5 group: the on-disk layout of a snapshot (docs/protocol.md#sampling).

Layout of a snapshot group (e.g. ``/snapshots/000012``)::

    attrs: time [s], index, complete (set last; a group without it is an unfinished write)
    box/        attrs lo (3,) [m], hi (3,) [m], periodic (3,) bool, xy_offset [m],
                shear_velocity [m/s]
    particles/  id int64 (N,), phase int32 (N,), radius (N,) [m], mass (N,) [kg],
                position (N,3) [m], velocity (N,3) [m/s], omega (N,3) [rad/s], frozen bool (N,)
    contacts/   i, j int64 (M,) (rows of particles), force (M,3) [N] on i by j,
                branch (M,3) [m] x_j - x_i (images resolved), point (M,3) [m] contact point
    walls/      one float64 dataset per key of ``Frame.walls`` (any shape)

Arrays are stored with their exact dtype and shape, so a round trip is bit-identical. Non-empty
arrays are chunked and compressed (lossless: shuffle + gzip or lzf); empty and 0-d arrays are
stored contiguous (HDF5 cannot chunk them).
"""

from __future__ import annotations

import numpy as np

from granmix.core.errors import InputError
from granmix.core.frame import Box, Contacts, Frame, Particles

PARTICLE_FIELDS = ("id", "phase", "radius", "mass", "position", "velocity", "omega", "frozen")
CONTACT_FIELDS = ("i", "j", "force", "branch", "point")
COMPRESSIONS = ("gzip", "lzf", None)
GZIP_LEVEL = 1  # measured: levels 1, 4, 6 give sizes within 1 % on float data; 1 is fastest

COMPLETE_ATTR = "complete"


def _put(group, name: str, array: np.ndarray, compression: str | None) -> None:
    array = np.asarray(array)
    if array.ndim == 0 or array.size == 0 or compression is None:
        group.create_dataset(name, data=array)
        return
    opts = {"compression_opts": GZIP_LEVEL} if compression == "gzip" else {}
    group.create_dataset(name, data=array, chunks=True, shuffle=True, compression=compression,
                         **opts)


def write_frame(group, frame: Frame, *, compression: str | None = "gzip") -> None:
    """Write ``frame`` into the empty HDF5 group ``group`` (without the ``complete`` flag).

    ``frame`` may be any object with the attributes of :class:`granmix.core.Frame`.
    """
    group.attrs["time"] = np.float64(frame.time)
    box = group.create_group("box")
    box.attrs["lo"] = np.asarray(frame.box.lo, dtype=np.float64)
    box.attrs["hi"] = np.asarray(frame.box.hi, dtype=np.float64)
    box.attrs["periodic"] = np.asarray(frame.box.periodic, dtype=np.bool_)
    box.attrs["xy_offset"] = np.float64(frame.box.xy_offset)
    box.attrs["shear_velocity"] = np.float64(frame.box.shear_velocity)
    particles = group.create_group("particles")
    for name in PARTICLE_FIELDS:
        _put(particles, name, getattr(frame.particles, name), compression)
    contacts = group.create_group("contacts")
    for name in CONTACT_FIELDS:
        _put(contacts, name, getattr(frame.contacts, name), compression)
    walls = group.create_group("walls")
    for key, value in frame.walls.items():
        if not key or "/" in key or key == ".":
            raise InputError("frame.walls", key, "names without '/' (HDF5 paths)")
        _put(walls, key, np.asarray(value, dtype=np.float64), compression)


def read_frame(group) -> Frame:
    """Rebuild the :class:`~granmix.core.Frame` stored in ``group`` by :func:`write_frame`.

    Raises ``KeyError`` / ``ValueError`` when the group lacks a field or holds inconsistent
    arrays; the file-level reader turns these into a :class:`SnapshotFormatError`.
    """
    b = group["box"].attrs
    box = Box(lo=b["lo"][()], hi=b["hi"][()],
              periodic=tuple(bool(p) for p in b["periodic"][()]),
              xy_offset=float(b["xy_offset"]), shear_velocity=float(b["shear_velocity"]))
    p = group["particles"]
    particles = Particles(**{name: p[name][()] for name in PARTICLE_FIELDS})
    c = group["contacts"]
    contacts = Contacts(**{name: c[name][()] for name in CONTACT_FIELDS})
    walls = {key: ds[()] for key, ds in group["walls"].items()}
    return Frame(time=float(group.attrs["time"]), box=box, particles=particles,
                 contacts=contacts, walls=walls)
