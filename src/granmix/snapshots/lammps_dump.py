"""LAMMPS dump text files (readable by OVITO): particles, and contacts as a local dump.

Particle dump, one block per frame (as LAMMPS ``dump custom`` with ``dump_modify time yes``)::

    ITEM: TIME
    <t [s]>
    ITEM: TIMESTEP
    <step>
    ITEM: NUMBER OF ATOMS
    <N>
    ITEM: BOX BOUNDS pp ff pp                 (orthogonal wall cell)
    ITEM: BOX BOUNDS xy xz yz pp pp pp        (Lees-Edwards: tilted, xy = image offset)
    <lo> <hi> [tilt]   x3
    ITEM: ATOMS id type radius x y z vx vy vz omegax omegay omegaz mass frozen

``type`` is the phase index + 1 (LAMMPS types start at 1); ``mass`` and ``frozen`` (0/1) are
extra columns (OVITO imports unknown columns as user properties) so that a dump read back is a
complete Frame. Floats are written with 17 significant digits, so they read back exactly.

For a tilted box the bounds are LAMMPS's bounding box (``xlo_bound = xlo + min(0, xy)``, ...)
and the tilt is the Lees-Edwards offset wrapped into [-Lx/2, Lx/2), which describes the same
periodic lattice (LAMMPS keeps its tilt in that range too). Positions are written as stored.

Contact (local) dump: ``ITEM: NUMBER OF ENTRIES`` and
``ITEM: ENTRIES id1 id2 fx fy fz bx by bz px py pz`` with the particle ids of i and j (not row
indices), the force on i, the branch vector and the contact point. OVITO loads it as bonds when
id1/id2 are mapped to "Particle Identifiers.1/.2".
"""

from __future__ import annotations

import io
from dataclasses import dataclass, field

import numpy as np

from granmix.core.frame import Box, Contacts, Frame, Particles
from granmix.snapshots.atomic import atomic_open
from granmix.snapshots.errors import SnapshotFormatError

ATOM_COLUMNS = ("id", "type", "radius", "x", "y", "z", "vx", "vy", "vz",
                "omegax", "omegay", "omegaz", "mass", "frozen")
CONTACT_COLUMNS = ("id1", "id2", "fx", "fy", "fz", "bx", "by", "bz", "px", "py", "pz")
_FLOAT = "%.17g"


def _is_tilted(box) -> bool:
    return bool(box.periodic[1]) or float(box.xy_offset) != 0.0


def _wrapped_tilt(box) -> float:
    lx = float(box.hi[0] - box.lo[0])
    xy = float(box.xy_offset)
    return xy - lx * np.floor(xy / lx + 0.5)


def _box_header(box) -> str:
    flags = " ".join("pp" if p else "ff" for p in box.periodic)
    lo, hi = np.asarray(box.lo, float), np.asarray(box.hi, float)
    if not _is_tilted(box):
        rows = "".join(f"{_FLOAT % lo[k]} {_FLOAT % hi[k]}\n" for k in range(3))
        return f"ITEM: BOX BOUNDS {flags}\n{rows}"
    xy = _wrapped_tilt(box)
    xlo_b, xhi_b = lo[0] + min(0.0, xy), hi[0] + max(0.0, xy)
    rows = (f"{_FLOAT % xlo_b} {_FLOAT % xhi_b} {_FLOAT % xy}\n"
            f"{_FLOAT % lo[1]} {_FLOAT % hi[1]} 0\n"
            f"{_FLOAT % lo[2]} {_FLOAT % hi[2]} 0\n")
    return f"ITEM: BOX BOUNDS xy xz yz {flags}\n{rows}"


def _block_start(frame, timestep: int, count_item: str, count: int, table_item: str,
                 columns) -> io.StringIO:
    """The header lines every dump block shares: time, timestep, count, box, column names."""
    buf = io.StringIO()
    buf.write(f"ITEM: TIME\n{_FLOAT % frame.time}\nITEM: TIMESTEP\n{int(timestep)}\n"
              f"ITEM: {count_item}\n{count}\n")
    buf.write(_box_header(frame.box))
    buf.write(f"ITEM: {table_item} " + " ".join(columns) + "\n")
    return buf


def format_atoms(frame, timestep: int) -> str:
    """One frame's particles as a LAMMPS ``dump custom`` block (text)."""
    p = frame.particles
    n = len(p.id)
    buf = _block_start(frame, timestep, "NUMBER OF ATOMS", n, "ATOMS", ATOM_COLUMNS)
    if n:
        table = np.column_stack([p.id, np.asarray(p.phase) + 1, p.radius, p.position, p.velocity,
                                 p.omega, p.mass, np.asarray(p.frozen, dtype=np.int64)])
        fmt = ["%d", "%d"] + [_FLOAT] * 11 + ["%d"]
        # ids and types go through float64 in the table: exact up to 2**53
        np.savetxt(buf, table, fmt=fmt)
    return buf.getvalue()


def format_contacts(frame, timestep: int) -> str:
    """One frame's contacts as a LAMMPS local dump block (text)."""
    c = frame.contacts
    m = len(c.i)
    buf = _block_start(frame, timestep, "NUMBER OF ENTRIES", m, "ENTRIES", CONTACT_COLUMNS)
    if m:
        ids = np.asarray(frame.particles.id)
        table = np.column_stack([ids[c.i], ids[c.j], c.force, c.branch, c.point])
        np.savetxt(buf, table, fmt=["%d", "%d"] + [_FLOAT] * 9)
    return buf.getvalue()


def _write(path, frames, timesteps, formatter):
    frames = list(frames)
    steps = list(range(len(frames))) if timesteps is None else [int(s) for s in timesteps]
    if len(steps) != len(frames):
        raise ValueError(f"{len(frames)} frames but {len(steps)} timesteps")
    with atomic_open(path, "w") as fh:
        for frame, step in zip(frames, steps, strict=True):
            fh.write(formatter(frame, step))
    return path


def write_lammps_dump(path, frames, timesteps=None):
    """Write frames' particles to a LAMMPS dump text file (atomically; overwrites ``path``).

    Parameters
    ----------
    path : str or Path
    frames : iterable of Frame (a single Frame is accepted too)
    timesteps : sequence of int, optional
        LAMMPS step numbers; default 0, 1, 2, ... (the time is written as ``ITEM: TIME``).
    """
    if isinstance(frames, Frame):
        frames = [frames]
    return _write(path, frames, timesteps, format_atoms)


def write_lammps_local_dump(path, frames, timesteps=None):
    """Write frames' contacts to a LAMMPS local dump text file (atomically)."""
    if isinstance(frames, Frame):
        frames = [frames]
    return _write(path, frames, timesteps, format_contacts)


@dataclass
class DumpBlock:
    """One block of a dump file as read back.

    ``bounds`` (3, 2) are the box bounds as written (bounding box for a tilted box), ``tilt``
    (xy, xz, yz), ``boundary`` the three flags (``"pp"``, ``"ff"``...), ``columns`` name -> array.
    """

    timestep: int
    time: float | None
    bounds: np.ndarray
    tilt: np.ndarray
    boundary: tuple[str, str, str]
    columns: dict[str, np.ndarray] = field(default_factory=dict)

    def box(self) -> Box:
        """The orthogonal box with the Lees-Edwards offset (undoes the bounding-box shift)."""
        lo, hi = self.bounds[:, 0].copy(), self.bounds[:, 1].copy()
        xy = float(self.tilt[0])
        lo[0] -= min(0.0, xy)
        hi[0] -= max(0.0, xy)
        return Box(lo=lo, hi=hi, periodic=tuple(b == "pp" for b in self.boundary), xy_offset=xy)


def read_lammps_dump(path) -> list[DumpBlock]:
    """Parse a LAMMPS dump text file (particle ``ITEM: ATOMS`` or local ``ITEM: ENTRIES``).

    Handles LAMMPS's own dumps too (orthogonal or triclinic, with or without ``ITEM: TIME``).
    Raises :class:`SnapshotFormatError` naming the file and line on malformed input.
    """
    with open(path, encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    blocks, k, time = [], 0, None

    def need(cond, what):
        if not cond:
            raise SnapshotFormatError(path, f"line {k + 1}: {what}")

    try:
        while k < len(lines):
            line = lines[k].strip()
            if not line:
                k += 1
                continue
            need(line.startswith("ITEM:"), f"expected an ITEM line, got {line[:40]!r}")
            item = line[5:].strip()
            if item == "TIME":
                time, k = float(lines[k + 1]), k + 2
                continue
            need(item == "TIMESTEP", f"expected ITEM: TIMESTEP, got {line!r}")
            step = int(lines[k + 1])
            need(lines[k + 2].startswith("ITEM: NUMBER OF"), "expected ITEM: NUMBER OF ...")
            n = int(lines[k + 3])
            words = lines[k + 4].split()
            need(words[:3] == ["ITEM:", "BOX", "BOUNDS"], "expected ITEM: BOX BOUNDS")
            tilted = words[3:6] == ["xy", "xz", "yz"]
            boundary = tuple(words[6:9] if tilted else words[3:6])
            rows = [list(map(float, lines[k + 5 + d].split())) for d in range(3)]
            bounds = np.array([r[:2] for r in rows])
            tilt = np.array([r[2] for r in rows]) if tilted else np.zeros(3)
            header = lines[k + 8].split()
            need(header[:2] in (["ITEM:", "ATOMS"], ["ITEM:", "ENTRIES"]),
                 "expected ITEM: ATOMS or ITEM: ENTRIES")
            names = header[2:]
            body = lines[k + 9:k + 9 + n]
            need(len(body) == n, f"block of step {step} announces {n} rows, file has {len(body)}")
            table = np.array([r.split() for r in body], dtype=np.float64).reshape(n, len(names))
            columns = {name: table[:, c] for c, name in enumerate(names)}
            blocks.append(DumpBlock(step, time, bounds, tilt, boundary, columns))
            time, k = None, k + 9 + n
    except (IndexError, ValueError) as exc:
        raise SnapshotFormatError(path, f"malformed LAMMPS dump near line {k + 1} ({exc})") \
            from None
    return blocks


def frame_from_dump(block: DumpBlock, contacts: DumpBlock | None = None, *,
                    density: float | None = None) -> Frame:
    """Build a Frame from a particle block (and optionally the matching local contact block).

    Needs the columns id, type, radius, x, y, z; velocities and omegas default to zero, frozen to
    False; ``mass`` comes from its column or from ``density`` [kg/m^3] (4/3 pi r^3 rho).
    """
    col = block.columns
    for name in ("id", "type", "radius", "x", "y", "z"):
        if name not in col:
            raise KeyError(f"dump block of step {block.timestep} has no column {name!r}")
    n = len(col["id"])

    def vec(names):
        if all(c in col for c in names):
            return np.column_stack([col[c] for c in names])
        return np.zeros((n, 3))

    radius = col["radius"]
    if "mass" in col:
        mass = col["mass"]
    elif density is not None:
        mass = density * (4.0 / 3.0) * np.pi * radius**3
    else:
        raise KeyError("dump has no mass column: pass density")
    ids = col["id"].astype(np.int64)
    particles = Particles(id=ids, phase=col["type"].astype(np.int32) - 1, radius=radius,
                          mass=mass, position=vec(("x", "y", "z")),
                          velocity=vec(("vx", "vy", "vz")),
                          omega=vec(("omegax", "omegay", "omegaz")),
                          frozen=col["frozen"].astype(bool) if "frozen" in col
                          else np.zeros(n, bool))
    contact_set = Contacts.empty()
    if contacts is not None and len(contacts.columns.get("id1", ())):
        c = contacts.columns
        row = {int(v): r for r, v in enumerate(ids)}
        i = np.array([row[int(v)] for v in c["id1"]], dtype=np.int64)
        j = np.array([row[int(v)] for v in c["id2"]], dtype=np.int64)
        stack = [np.column_stack([c[a + s] for s in "xyz"]) for a in "fbp"]
        contact_set = Contacts(i=i, j=j, force=stack[0], branch=stack[1], point=stack[2])
    return Frame(time=block.time or 0.0, box=block.box(), particles=particles,
                 contacts=contact_set)
