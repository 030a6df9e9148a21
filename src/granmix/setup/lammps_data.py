"""Read and write LAMMPS data files of atom style ``sphere`` (the format of ``write_data``).

Only what a granular state needs: the header counts and the (possibly triclinic) box, the
``Atoms`` section in style sphere (``atom-ID atom-type diameter density x y z [ix iy iz]``) and the
``Velocities`` section (``atom-ID vx vy vz wx wy wz``). ``Masses`` and coefficient sections are
skipped (sphere atoms carry their mass as diameter and density). Anything else (bonds, another
atom style, a short section, a duplicate ID) is an :class:`~granmix.core.errors.InputError` that
names the file, the line and the problem.

A LAMMPS triclinic box with tilt ``xy`` is, for a sheared granular state, the Lees-Edwards box of
granmix: the image of a particle across the upper y face is shifted by ``xy`` in x
(:meth:`LammpsData.box`); positions are wrapped into the orthogonal box by
:meth:`LammpsData.particles`.

Reference: LAMMPS manual, ``read_data`` (Atoms section formats, triclinic tilt factors).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from granmix.core import Box, Frame, InputError, Particles

_SPHERE_COLUMNS = "'atom-ID atom-type diameter density x y z [ix iy iz]' (7 or 10 numbers)"
_VELOCITY_COLUMNS = "'atom-ID vx vy vz wx wy wz' (7 numbers)"
# sections that carry one line per atom type, skipped (sphere atoms have per-atom mass)
_TYPE_SECTIONS = ("Masses", "Pair Coeffs")
# header keywords whose count must be zero for a plain granular state
_ZERO_HEADERS = (
    "bonds", "angles", "dihedrals", "impropers", "bond types", "angle types",
    "dihedral types", "improper types", "ellipsoids", "lines", "triangles", "bodies",
)


@dataclass(frozen=True)
class LammpsData:
    """A granular state as in a LAMMPS data file (atom style sphere), rows sorted by atom ID.

    Attributes
    ----------
    ids : int64 (N,)          atom IDs
    types : int32 (N,)        atom types (1-based, as in LAMMPS)
    diameter : (N,) [m]
    density : (N,) [kg/m^3]   intrinsic density (mass = density * pi d^3 / 6)
    position : (N, 3) [m]     as in the file: inside the tilted box for a triclinic one
    image : int64 (N, 3)      image flags (zero when the file has none)
    velocity : (N, 3) [m/s]
    omega : (N, 3) [rad/s]    angular velocity
    lo, hi : (3,) [m]         box bounds (xlo ylo zlo, xhi yhi zhi)
    tilt : (3,) [m]           triclinic tilt factors (xy, xz, yz); zero for an orthogonal box
    n_types : int             number of atom types declared in the header
    comment : str             the file's first line
    """

    ids: np.ndarray
    types: np.ndarray
    diameter: np.ndarray
    density: np.ndarray
    position: np.ndarray
    image: np.ndarray
    velocity: np.ndarray
    omega: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    tilt: np.ndarray = field(default_factory=lambda: np.zeros(3))
    n_types: int = 1
    comment: str = "granmix"

    def __len__(self) -> int:
        return len(self.ids)

    @property
    def lengths(self) -> np.ndarray:
        """Box edge lengths (Lx, Ly, Lz) [m]."""
        return self.hi - self.lo

    @property
    def radius(self) -> np.ndarray:
        """Radii [m]."""
        return 0.5 * self.diameter

    @property
    def mass(self) -> np.ndarray:
        """Masses rho pi d^3 / 6 [kg] (LAMMPS atom style sphere)."""
        return self.density * np.pi * self.diameter**3 / 6.0

    @property
    def volume_fraction(self) -> float:
        """Solid fraction sum(pi d^3 / 6) / V; a tilt does not change the box volume V."""
        return float(np.sum(np.pi * self.diameter**3 / 6.0) / np.prod(self.lengths))

    def box(self, shear_velocity: float = 0.0) -> Box:
        """The granmix box: periodic in x, y, z, Lees-Edwards offset = tilt xy.

        Parameters
        ----------
        shear_velocity : float
            Velocity jump across the y period, gammadot * Ly [m/s] (a data file does not store it).
        """
        if self.tilt[1] != 0.0 or self.tilt[2] != 0.0:
            raise InputError("lammps_data.tilt", tuple(self.tilt),
                             "only an xy tilt maps to a Lees-Edwards box (xz = yz = 0)")
        return Box(self.lo, self.hi, periodic=(True, True, True), xy_offset=float(self.tilt[0]),
                   shear_velocity=float(shear_velocity))

    def wrapped_position(self) -> np.ndarray:
        """Positions folded into the orthogonal box [lo, hi) (same particle, other image).

        Across y the fold shifts x by the tilt xy (the Lees-Edwards image rule); velocities are
        left as in the file, so a particle folded across y keeps its velocity: call this only on
        states whose atoms already lie inside the LAMMPS box (as ``write_data`` leaves them).
        """
        if self.tilt[1] != 0.0 or self.tilt[2] != 0.0:
            raise InputError("lammps_data.tilt", tuple(self.tilt), "xz = yz = 0")
        pos = self.position - self.lo
        length = self.lengths
        ny = np.floor(pos[:, 1] / length[1])
        pos[:, 1] -= ny * length[1]
        pos[:, 0] -= ny * self.tilt[0]
        pos[:, 0] -= np.floor(pos[:, 0] / length[0]) * length[0]
        pos[:, 2] -= np.floor(pos[:, 2] / length[2]) * length[2]
        # round-off can land exactly on hi after the subtraction
        pos = np.where(pos >= length, pos - length, pos)
        return pos + self.lo

    def particles(self) -> Particles:
        """As :class:`granmix.core.Particles`: phase = type - 1, none frozen, positions wrapped."""
        n = len(self)
        return Particles(
            id=self.ids, phase=self.types - 1, radius=self.radius, mass=self.mass,
            position=self.wrapped_position(), velocity=self.velocity, omega=self.omega,
            frozen=np.zeros(n, dtype=bool),
        )


def _fail(path, lineno: int, text: str, allowed: str):
    raise InputError(f"{os.fspath(path)} line {lineno}", text.strip(), allowed)


def _floats(path, lineno: int, text: str, words: list[str], allowed: str) -> list[float]:
    try:
        return [float(w) for w in words]
    except ValueError:
        _fail(path, lineno, text, allowed)


def read_lammps_data(path: str | os.PathLike) -> LammpsData:
    """Read a LAMMPS data file of atom style sphere.

    Parameters
    ----------
    path : path of the file.

    Returns
    -------
    LammpsData
        Rows sorted by atom ID; velocities and spins zero when there is no Velocities section.

    Raises
    ------
    InputError
        Field ``"<path> line <n>"``: a malformed line, an unknown section, a wrong atom style,
        a short section or a duplicate or unknown atom ID.
    """
    path = Path(path)
    try:
        raw = path.read_text().splitlines()
    except OSError as exc:
        raise InputError("lammps_data.path", os.fspath(path), f"a readable file ({exc})") from None
    comment = raw[0] if raw else ""
    lines = [(k + 1, ln.split("#", 1)[0].strip(), ln) for k, ln in enumerate(raw)]
    lines = [(k, s, ln) for k, s, ln in lines[1:] if s]
    header = {"atoms": None, "atom types": 1}
    lo, hi, tilt = np.zeros(3), np.ones(3), np.zeros(3)
    pos = 0
    # header: counts and box until the first section keyword (a line that starts with a letter)
    while pos < len(lines) and not lines[pos][1][0].isalpha():
        lineno, text, full = lines[pos]
        words = text.split()
        tail = " ".join(w for w in words if not _is_number(w))
        numbers = words[: len(words) - len(tail.split())]
        if tail in ("xlo xhi", "ylo yhi", "zlo zhi") and len(numbers) == 2:
            axis = "xyz".index(tail[0])
            lo[axis], hi[axis] = _floats(path, lineno, full, numbers, "'<lo> <hi> xlo xhi'")
        elif tail == "xy xz yz" and len(numbers) == 3:
            tilt[:] = _floats(path, lineno, full, numbers, "'<xy> <xz> <yz> xy xz yz'")
        elif tail in ("atoms", "atom types") and len(numbers) == 1 and numbers[0].isdigit():
            header[tail] = int(numbers[0])
        elif tail in _ZERO_HEADERS and len(numbers) == 1:
            if float(numbers[0]) != 0:
                _fail(path, lineno, full, f"0 {tail} (atom style sphere has none)")
        else:
            _fail(path, lineno, full, "a header line of atom style sphere: '<N> atoms', "
                  "'<N> atom types', '<lo> <hi> xlo xhi' (y, z), '<xy> <xz> <yz> xy xz yz'")
        pos += 1
    n_atoms = header["atoms"]
    if n_atoms is None:
        raise InputError(f"{os.fspath(path)} header", "no '<N> atoms' line", "'<N> atoms'")
    if np.any(hi <= lo):
        raise InputError(f"{os.fspath(path)} header", (tuple(lo), tuple(hi)), "hi > lo per axis")
    atoms = velocities = None
    while pos < len(lines):
        lineno, text, full = lines[pos]
        name = text
        if name == "Atoms":
            style = full.split("#", 1)[1].strip() if "#" in full else "sphere"
            if style != "sphere":
                _fail(path, lineno, full, "'Atoms # sphere' (atom style sphere)")
            atoms = _section(path, lines, pos, n_atoms, (7, 10), _SPHERE_COLUMNS)
            pos += 1 + n_atoms
        elif name == "Velocities":
            velocities = _section(path, lines, pos, n_atoms, (7,), _VELOCITY_COLUMNS)
            pos += 1 + n_atoms
        elif name in _TYPE_SECTIONS:
            _section(path, lines, pos, header["atom types"], None, "one line per atom type")
            pos += 1 + header["atom types"]
        else:
            _fail(path, lineno, full, "a section of atom style sphere: Atoms, Velocities, "
                  "Masses, Pair Coeffs")
    if atoms is None:
        raise InputError(f"{os.fspath(path)}", "no Atoms section", "an 'Atoms # sphere' section")
    return _assemble(path, atoms, velocities, lo, hi, tilt, header["atom types"], comment)


def _is_number(word: str) -> bool:
    try:
        float(word)
    except ValueError:
        return False
    return True


def _section(path, lines, pos, count, ncols, allowed):
    """Parse ``count`` lines after the section keyword at ``lines[pos]``; returns (lineno, row)."""
    body = lines[pos + 1: pos + 1 + count]
    if len(body) < count:
        lineno, _, full = lines[pos]
        _fail(path, lineno, full, f"{count} lines after the section keyword, found {len(body)}")
    rows = []
    for lineno, text, full in body:
        words = text.split()
        if words[0][0].isalpha():
            _fail(path, lineno, full, f"{count} data lines before the next section ({allowed})")
        if ncols is not None:
            if len(words) not in ncols:
                _fail(path, lineno, full, allowed)
            rows.append((lineno, full, _floats(path, lineno, full, words, allowed)))
    return rows


def _assemble(path, atoms, velocities, lo, hi, tilt, n_types, comment) -> LammpsData:
    n = len(atoms)
    table = np.array([r[2][:7] for r in atoms], dtype=np.float64).reshape(n, 7)
    image = np.zeros((n, 3), dtype=np.int64)
    for k, (lineno, full, row) in enumerate(atoms):
        if any(v != int(v) for v in row[:2]):
            _fail(path, lineno, full, "integer atom-ID and atom-type")
        if not 1 <= row[1] <= n_types:
            _fail(path, lineno, full, f"atom type in 1..{n_types}")
        if row[2] <= 0 or row[3] <= 0:
            _fail(path, lineno, full, "diameter > 0 and density > 0 (finite-size spheres)")
        if len(row) == 10:
            if any(v != int(v) for v in row[7:]):
                _fail(path, lineno, full, "integer image flags ix iy iz")
            image[k] = row[7:]
    ids = table[:, 0].astype(np.int64)
    order = np.argsort(ids, kind="stable")
    dup = np.flatnonzero(np.diff(ids[order]) == 0)
    if len(dup):
        lineno, full, _ = atoms[order[dup[0] + 1]]
        _fail(path, lineno, full, "unique atom IDs")
    vel = np.zeros((n, 6))
    if velocities is not None:
        row_of = {int(i): k for k, i in enumerate(ids)}
        seen = np.zeros(n, dtype=bool)
        for lineno, full, row in velocities:
            k = row_of.get(int(row[0])) if row[0] == int(row[0]) else None
            if k is None or seen[k]:
                _fail(path, lineno, full, "each atom ID of the Atoms section once")
            seen[k] = True
            vel[k] = row[1:]
    return LammpsData(
        ids=ids[order], types=table[order, 1].astype(np.int32), diameter=table[order, 2],
        density=table[order, 3], position=table[order, 4:7], image=image[order],
        velocity=vel[order, :3], omega=vel[order, 3:], lo=lo, hi=hi, tilt=tilt,
        n_types=int(n_types), comment=comment,
    )


def _f(x) -> str:
    """Shortest decimal that reads back as the same float64."""
    return repr(float(x))


def write_lammps_data(path: str | os.PathLike, data: LammpsData) -> None:
    """Write ``data`` as a LAMMPS data file (atom style sphere, image flags, Velocities).

    Floats are written with ``repr`` (shortest exact decimal), so reading the file back gives
    bit-identical arrays. ``read_data`` of LAMMPS reads the file as written.
    """
    out = [data.comment.replace("\n", " "), "", f"{len(data)} atoms", f"{data.n_types} atom types",
           ""]
    for axis, name in enumerate("xyz"):
        out.append(f"{_f(data.lo[axis])} {_f(data.hi[axis])} {name}lo {name}hi")
    if np.any(data.tilt != 0.0):
        out.append(f"{_f(data.tilt[0])} {_f(data.tilt[1])} {_f(data.tilt[2])} xy xz yz")
    out += ["", "Atoms # sphere", ""]
    for k in range(len(data)):
        reals = (data.diameter[k], data.density[k], *data.position[k])
        out.append(" ".join([str(int(data.ids[k])), str(int(data.types[k]))]
                            + [_f(x) for x in reals] + [str(int(i)) for i in data.image[k]]))
    out += ["", "Velocities", ""]
    for k in range(len(data)):
        reals = (*data.velocity[k], *data.omega[k])
        out.append(" ".join([str(int(data.ids[k]))] + [_f(x) for x in reals]))
    Path(path).write_text("\n".join(out) + "\n")


def replicate(data: LammpsData, counts: tuple[int, int, int], shear_rate: float) -> LammpsData:
    """Tile a Lees-Edwards state ``counts`` times along x, y, z (as LAMMPS ``replicate``).

    The copy stacked ``ky`` periods up in y is shifted by ``ky * xy`` in x (the sheared image) and
    moves ``ky * shear_rate * Ly`` faster in x, so the linear shear profile continues across the
    copies (LAMMPS ``replicate`` copies velocities unchanged, which leaves a saw-tooth profile).
    The mean x-velocity is then removed. The tilt grows as ``ny * xy``: the strain is unchanged.

    Parameters
    ----------
    counts : (nx, ny, nz) positive integers.
    shear_rate : gammadot [1/s] of the state.
    """
    nx, ny, nz = (int(c) for c in counts)
    if min(nx, ny, nz) < 1:
        raise InputError("replicate.counts", counts, "three integers >= 1")
    if data.tilt[1] != 0.0 or data.tilt[2] != 0.0:
        raise InputError("lammps_data.tilt", tuple(data.tilt), "xz = yz = 0")
    length = data.lengths
    n = len(data)
    shifts = [(i, j, k) for k in range(nz) for j in range(ny) for i in range(nx)]
    offsets = np.array([[i * length[0] + j * data.tilt[0], j * length[1], k * length[2]]
                        for i, j, k in shifts])
    dv = np.array([[j * shear_rate * length[1], 0.0, 0.0] for _, j, _ in shifts])
    position = (data.position[None, :, :] + offsets[:, None, :]).reshape(-1, 3)
    velocity = (data.velocity[None, :, :] + dv[:, None, :]).reshape(-1, 3)
    velocity[:, 0] -= velocity[:, 0].mean()
    copies = len(shifts)
    new_ids = (np.arange(copies)[:, None] * int(data.ids.max()) + data.ids[None, :]).reshape(-1)
    return replace(
        data,
        ids=new_ids, types=np.tile(data.types, copies), diameter=np.tile(data.diameter, copies),
        density=np.tile(data.density, copies), position=position,
        image=np.zeros((copies * n, 3), dtype=np.int64), velocity=velocity,
        omega=np.tile(data.omega, (copies, 1)),
        hi=data.lo + length * np.array([nx, ny, nz]),
        tilt=np.array([ny * data.tilt[0], 0.0, 0.0]),
        comment=f"{data.comment} | replicated {nx}x{ny}x{nz} by granmix",
    )


def from_frame(frame: Frame, comment: str = "granmix state") -> LammpsData:
    """A frame as :class:`LammpsData`: positions as in the frame (the orthogonal box; LAMMPS'
    ``read_data`` maps them into its tilted box), tilt xy = the Lees-Edwards offset, type =
    phase + 1, density from mass and radius. Frozen flags and contacts are not kept."""
    p, box = frame.particles, frame.box
    if abs(box.xy_offset) > 0.5 * box.lengths[0]:
        raise InputError("frame.box.xy_offset", box.xy_offset, "within [-Lx/2, Lx/2] (LAMMPS)")
    n = len(p)
    return LammpsData(
        ids=np.array(p.id), types=np.array(p.phase + 1, np.int32), diameter=2.0 * p.radius,
        density=p.mass / (4.0 / 3.0 * np.pi * p.radius**3), position=np.array(p.position),
        image=np.zeros((n, 3), np.int64), velocity=np.array(p.velocity),
        omega=np.array(p.omega), lo=np.array(box.lo), hi=np.array(box.hi),
        tilt=np.array([box.xy_offset, 0.0, 0.0]), n_types=int(p.phase.max()) + 1 if n else 1,
        comment=comment)
