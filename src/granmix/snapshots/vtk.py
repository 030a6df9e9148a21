"""VTK XML PolyData (``.vtp``) files for ParaView, written with numpy only.

- :func:`write_vtk_particles`: particles as points (one vertex cell each) with point data
  ``radius`` [m], ``velocity`` [m/s], ``omega`` [rad/s], ``mass`` [kg], ``phase``, ``frozen``
  (0/1) and ``id``. In ParaView: representation "Point Gaussian" with "Scale by array: radius"
  (Gaussian radius = 1, "Use scale array"), or a Glyph filter with spheres scaled by ``radius``
  (scale factor 2: glyph spheres have unit diameter).
- :func:`write_vtk_contacts`: force chains, one line per contact from i's centre to i's centre
  + branch, with cell data ``force`` [N] (on i), ``normal_force`` (|f . n|) [N] and ``point``.
- :func:`write_pvd`: a ``.pvd`` collection so that ParaView reads a series as time steps.

Arrays are stored in the "appended raw" encoding (little-endian, each block preceded by its
byte count as UInt64), exact and compact. The reason not to use pyevtk: it is not among the
project's dependencies and this is 100 lines of numpy; :func:`read_vtk_arrays` reads them back.
"""

from __future__ import annotations

import re
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from granmix.snapshots.atomic import atomic_open, atomic_write_text
from granmix.snapshots.errors import SnapshotFormatError

_VTK_TYPES = {np.dtype("<f8"): "Float64", np.dtype("<f4"): "Float32",
              np.dtype("<i8"): "Int64", np.dtype("<i4"): "Int32", np.dtype("<u1"): "UInt8"}
_NUMPY_TYPES = {v: k for k, v in _VTK_TYPES.items()}


def _le(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    if a.dtype == np.bool_:
        a = a.astype(np.uint8)
    return a.astype(a.dtype.newbyteorder("<"), copy=False)


class _Appended:
    """Collects the DataArray tags and the raw appended block."""

    def __init__(self):
        self.blobs: list[bytes] = []
        self.offset = 0

    def array(self, name: str, a: np.ndarray) -> str:
        a = _le(a)
        ncomp = 1 if a.ndim == 1 else a.shape[1]
        data = a.tobytes()
        tag = (f'<DataArray type="{_VTK_TYPES[a.dtype]}" Name={quoteattr(name)} '
               f'NumberOfComponents="{ncomp}" format="appended" offset="{self.offset}"/>\n')
        blob = np.uint64(len(data)).astype("<u8").tobytes() + data
        self.blobs.append(blob)
        self.offset += len(blob)
        return tag


def _polydata(path, n_points, points, point_arrays, n_verts, n_lines, cells, cell_arrays):
    ap = _Appended()
    parts = [f'<Piece NumberOfPoints="{n_points}" NumberOfVerts="{n_verts}" '
             f'NumberOfLines="{n_lines}" NumberOfStrips="0" NumberOfPolys="0">\n',
             "<Points>\n", ap.array("Points", points), "</Points>\n"]
    for section, arrays in (("PointData", point_arrays), ("CellData", cell_arrays)):
        parts.append(f"<{section}>\n")
        parts += [ap.array(k, v) for k, v in arrays.items()]
        parts.append(f"</{section}>\n")
    for kind, (conn, offs) in cells.items():
        parts += [f"<{kind}>\n", ap.array("connectivity", conn), ap.array("offsets", offs),
                  f"</{kind}>\n"]
    parts.append("</Piece>\n")
    head = ('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="1.0" '
            'byte_order="LittleEndian" header_type="UInt64">\n<PolyData>\n'
            + "".join(parts) + '</PolyData>\n<AppendedData encoding="raw">\n_')
    with atomic_open(path, "wb") as fh:
        fh.write(head.encode())
        for blob in ap.blobs:
            fh.write(blob)
        fh.write(b"\n</AppendedData>\n</VTKFile>\n")
    return Path(path)


def write_vtk_particles(path, frame):
    """Write a frame's particles as a ``.vtp`` point cloud (atomically). Returns the path."""
    p = frame.particles
    n = len(p.id)
    arrays = {"radius": p.radius, "velocity": p.velocity, "omega": p.omega, "mass": p.mass,
              "phase": np.asarray(p.phase, np.int32), "frozen": np.asarray(p.frozen, np.uint8),
              "id": np.asarray(p.id, np.int64)}
    verts = (np.arange(n, dtype=np.int64), np.arange(1, n + 1, dtype=np.int64))
    return _polydata(path, n, np.asarray(p.position, np.float64), arrays, n, 0,
                     {"Verts": verts}, {})


def write_vtk_contacts(path, frame):
    """Write a frame's contacts as line cells (force chains) to a ``.vtp`` file (atomically)."""
    c = frame.contacts
    m = len(c.i)
    start = np.asarray(frame.particles.position, np.float64)[c.i]
    points = np.empty((2 * m, 3))
    points[0::2] = start
    points[1::2] = start + c.branch
    dist = np.linalg.norm(c.branch, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = np.where(dist > 0, np.abs(np.einsum("ij,ij->i", c.force, c.branch)) / dist, 0.0)
    lines = (np.arange(2 * m, dtype=np.int64), np.arange(2, 2 * m + 1, 2, dtype=np.int64))
    cell_arrays = {"force": np.asarray(c.force, np.float64), "normal_force": normal,
                   "point": np.asarray(c.point, np.float64)}
    return _polydata(path, 2 * m, points, {}, 0, m, {"Lines": lines}, cell_arrays)


def write_pvd(path, entries):
    """Write a ParaView collection: ``entries`` is a sequence of (time [s], file path).

    File names are stored relative to the ``.pvd``'s folder when possible.
    """
    base = Path(path).resolve().parent
    rows = []
    for t, f in entries:
        f = Path(f).resolve()
        rel = f.relative_to(base) if f.is_relative_to(base) else f
        rows.append(f'<DataSet timestep="{float(t)!r}" part="0" file={quoteattr(str(rel))}/>')
    text = ('<?xml version="1.0"?>\n<VTKFile type="Collection" version="1.0">\n<Collection>\n'
            + "\n".join(rows) + "\n</Collection>\n</VTKFile>\n")
    return atomic_write_text(path, text)


_TAG = re.compile(rb'<DataArray type="(\w+)" Name="([^"]*)" NumberOfComponents="(\d+)" '
                  rb'format="appended" offset="(\d+)"/>')


def read_vtk_arrays(path) -> dict[str, np.ndarray]:
    """Read back the arrays of a ``.vtp`` written here: name -> array (``Points`` included;
    a name used twice, such as ``connectivity``, gets a ``Verts.``/``Lines.`` prefix)."""
    raw = Path(path).read_bytes()
    start = raw.find(b'<AppendedData encoding="raw">')
    if start < 0:
        raise SnapshotFormatError(path, "is not a granmix .vtp file (no raw AppendedData)")
    data_start = raw.index(b"_", start) + 1
    out = {}
    section = ""
    for line in raw[:start].splitlines():
        s = line.strip()
        if s in (b"<Verts>", b"<Lines>"):
            section = s[1:-1].decode() + "."
        m = _TAG.match(s)
        if not m:
            continue
        vtype, name, ncomp, offset = (m.group(1).decode(), m.group(2).decode(),
                                      int(m.group(3)), int(m.group(4)))
        pos = data_start + offset
        nbytes = int(np.frombuffer(raw, "<u8", 1, pos)[0])
        a = np.frombuffer(raw, _NUMPY_TYPES[vtype], nbytes // _NUMPY_TYPES[vtype].itemsize,
                          pos + 8)
        key = section + name if name in ("connectivity", "offsets") else name
        out[key] = a.reshape(-1, ncomp) if ncomp > 1 else a.copy()
    return out
