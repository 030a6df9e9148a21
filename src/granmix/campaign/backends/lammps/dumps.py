"""LAMMPS ``write_dump`` text files of one snapshot -> a granmix :class:`~granmix.core.Frame`.

Particles (``dump custom``: id type radius mass x y z vx vy vz omegax omegay omegaz) are folded
from LAMMPS' tilted box into granmix's orthogonal Lees-Edwards box (x modulo Lx; they already
lie within [ylo, yhi)), velocities kept (LAMMPS stores the lab velocity, streaming included, as
granmix does). Contacts (``dump local`` of ``property/local patom1 patom2`` and ``pair/local
dist dx dy dz fx fy fz p1 p2 p3 cutoff radius``): the pairs with r < R_i + R_j; force on i =
central (fx, fy, fz) + tangential (p1, p2, p3); branch x_j - x_i, the Lees-Edwards minimum
image of the folded positions in the snapshot's box (LAMMPS' own dx dy dz of a pair across y lag
the box by one step of fix deform: its ghosts were placed before the step's box change); contact
point on the radical plane (docs/contact-law.md), x_i + a_i n with
a_i = r/2 + (R_i^2 - R_j^2) / (2 r), next to i's folded position.

The force LAMMPS reports here is the pair's ``single()`` evaluated at the end of the step, with the
full-step velocities: its dashpot part differs from the force used in the step (half-step
velocities of velocity Verlet) by O(dt) (about 1 % of the contact force in dense flow).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from granmix.core.frame import Box, Contacts, Frame, Particles

ID_OFFSET = 1  # LAMMPS atom ID = granmix particle id + 1 (LAMMPS IDs start at 1)


def _table(path: Path, n_cols: int) -> np.ndarray:
    """The rows after the ``ITEM: ATOMS`` / ``ITEM: ENTRIES`` header (9 lines)."""
    data = np.loadtxt(path, skiprows=9, ndmin=2)
    return data.reshape(-1, n_cols) if data.size else np.zeros((0, n_cols))


def read_snapshot(atoms_file: Path, pairs_file: Path, meta: dict) -> Frame:
    """One frame from its two dump files; ``meta`` has time [s], lo, hi (3,) [m], xy [m] and
    shear_velocity [m/s] (from the driver)."""
    a = _table(atoms_file, 13)
    lo, hi = np.array(meta["lo"]), np.array(meta["hi"])
    length = hi - lo
    pos = a[:, 4:7] - lo
    ny = np.floor(pos[:, 1] / length[1])  # 0 for atoms inside the box; kept for safety
    pos[:, 1] -= ny * length[1]
    pos[:, 0] -= ny * meta["xy"]
    for axis in (0, 2):
        pos[:, axis] -= np.floor(pos[:, axis] / length[axis]) * length[axis]
    pos = np.where(pos >= length, pos - length, pos) + lo
    ids = a[:, 0].astype(np.int64) - ID_OFFSET
    radius = a[:, 2]
    particles = Particles(id=ids, phase=a[:, 1].astype(np.int32) - 1, radius=radius,
                          mass=a[:, 3], position=pos, velocity=a[:, 7:10], omega=a[:, 10:13],
                          frozen=np.zeros(len(ids), dtype=bool))
    box = Box(lo, hi, periodic=(True, True, True), xy_offset=float(meta["xy"]),
              shear_velocity=float(meta["shear_velocity"]))
    contacts = _contacts(pairs_file, ids, radius, pos, length, float(meta["xy"]))
    return Frame(meta["time"], box, particles, contacts, {})


def minimum_image(d: np.ndarray, length: np.ndarray, xy: float) -> np.ndarray:
    """Lees-Edwards minimum image of separations d (M, 3) [m] in a box of edge lengths
    ``length`` whose image across y is shifted by ``xy`` in x."""
    d = np.array(d, dtype=np.float64)
    ny = np.round(d[:, 1] / length[1])
    d[:, 1] -= ny * length[1]
    d[:, 0] -= ny * xy
    for axis in (0, 2):
        d[:, axis] -= np.round(d[:, axis] / length[axis]) * length[axis]
    return d


def _contacts(pairs_file: Path, ids: np.ndarray, radius: np.ndarray, pos: np.ndarray,
              length: np.ndarray, xy: float) -> Contacts:
    p = _table(pairs_file, 12)
    row = np.full(int(ids.max()) + 1, -1, dtype=np.int64)
    row[ids] = np.arange(len(ids))
    i = row[p[:, 0].astype(np.int64) - ID_OFFSET]
    j = row[p[:, 1].astype(np.int64) - ID_OFFSET]
    branch = minimum_image(pos[j] - pos[i], length, xy)
    dist = np.linalg.norm(branch, axis=1)
    touching = p[:, 2] < radius[i] + radius[j]  # as LAMMPS saw the pair when it computed it
    i, j, p, dist, branch = i[touching], j[touching], p[touching], dist[touching], branch[touching]
    force = p[:, 6:9] + p[:, 9:12]
    a_i = 0.5 * dist + (radius[i] ** 2 - radius[j] ** 2) / (2.0 * dist)
    point = pos[i] + (a_i / dist)[:, None] * branch
    return Contacts(i, j, force, branch, point)


def read_plane_snapshot(atoms_file: Path, pairs_file: Path, meta: dict, box: Box,
                        frozen_ids: np.ndarray, faces: dict) -> Frame:
    """One plane-shear frame: positions folded into ``box`` (granmix's cell box) in x and z
    only (y is bounded), ``frozen`` set for the plate grains (``frozen_ids``, granmix ids), the
    walls as the numba engine writes them (``<plate>_y`` = mean height of the plate's
    flow-facing layer, ``faces[plate]`` its granmix ids; ``<plate>_force``: contact force on
    the plate at the snapshot's step [N]; ``<plate>_velocity`` [m/s]). ``meta`` from the
    driver: time, top_force, bottom_force, top_velocity."""
    a = _table(atoms_file, 13)
    lo, length = np.asarray(box.lo), np.asarray(box.hi) - np.asarray(box.lo)
    pos = a[:, 4:7] - lo
    for axis in (0, 2):
        pos[:, axis] -= np.floor(pos[:, axis] / length[axis]) * length[axis]
        pos[:, axis] = np.where(pos[:, axis] >= length[axis], pos[:, axis] - length[axis],
                                pos[:, axis])
    pos += lo
    ids = a[:, 0].astype(np.int64) - ID_OFFSET
    radius = a[:, 2]
    frozen = np.isin(ids, frozen_ids)
    particles = Particles(id=ids, phase=a[:, 1].astype(np.int32) - 1, radius=radius,
                          mass=a[:, 3], position=pos, velocity=a[:, 7:10], omega=a[:, 10:13],
                          frozen=frozen)
    contacts = _contacts(pairs_file, ids, radius, pos, length, 0.0)
    walls = {}
    for plate in ("bottom", "top"):
        walls[f"{plate}_y"] = float(pos[np.isin(ids, faces[plate]), 1].mean())
        walls[f"{plate}_force"] = np.array(meta[f"{plate}_force"], dtype=np.float64)
        walls[f"{plate}_velocity"] = np.array(meta.get(f"{plate}_velocity", np.zeros(3)),
                                              dtype=np.float64)
    return Frame(meta["time"], box, particles, contacts, walls)
