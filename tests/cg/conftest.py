"""Small reproducible particle systems for coarse-graining tests (built with granmix.core.Frame).

The suite runs with --import-mode=importlib, so the builders are handed out by the ``systems``
fixture rather than imported.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from granmix.core.frame import Box, Contacts, Frame, Particles

FCC_BASIS = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]])


def fcc_positions(cells: tuple[int, int, int], a: float) -> np.ndarray:
    """Sites of an FCC lattice of cubic cell a [m], cells (nx, ny, nz), offset by a/4."""
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in cells], indexing="ij"), -1).reshape(-1, 3)
    pos = (idx[:, None, :] + FCC_BASIS[None]).reshape(-1, 3) * a
    return pos + a / 4.0


def make_particles(pos, radius, density=1000.0, vel=None, frozen=None) -> Particles:
    n = len(pos)
    radius = np.broadcast_to(np.asarray(radius, float), (n,))
    vel = np.zeros((n, 3)) if vel is None else vel
    frozen = np.zeros(n, bool) if frozen is None else frozen
    mass = density * 4.0 / 3.0 * np.pi * radius**3
    return Particles(np.arange(n), np.zeros(n, np.int32), radius, mass, pos, vel,
                     np.zeros((n, 3)), frozen)


def neighbour_pairs(pos, box: Box, cutoff: float):
    """All pairs i < j closer than cutoff, minimum image in the periodic directions."""
    d = pos[None, :, :] - pos[:, None, :]
    L = box.lengths
    for k in range(3):
        if box.periodic[k]:
            d[..., k] -= L[k] * np.round(d[..., k] / L[k])
    dist = np.linalg.norm(d, axis=-1)
    i, j = np.nonzero(np.triu(dist < cutoff, 1))
    return i, j, d[i, j]


def compressed_fcc_between_plates(force: float = 2.0, n_xz: int = 4, n_layers: int = 28,
                                  diameter: float = 0.005, overlap: float = 1e-3):
    """A statically compressed FCC crystal between two frozen FCC layers (plates).

    Layers normal to y, spacing a/2; every nearest-neighbour bond carries a repulsive force of
    magnitude ``force`` [N] (exact force balance: each particle's 12 bonds cancel, and the bonds
    to the plates carry the plates' load). Returns (frame, plate pressure [Pa]).
    """
    d_nn = diameter * (1.0 - overlap)  # centre distance: the bonds overlap
    a = d_nn * np.sqrt(2.0)
    pos = fcc_positions((n_xz, n_layers // 2, n_xz), a)
    height = n_layers * a / 2.0
    box = Box(lo=(0, -a, 0), hi=(n_xz * a, height + a, n_xz * a), periodic=(True, False, True))
    layer = np.round((pos[:, 1] - a / 4.0) / (a / 2.0)).astype(int)
    frozen = (layer == 0) | (layer == n_layers - 1)
    parts = make_particles(pos, diameter / 2.0, frozen=frozen)
    i, j, b = neighbour_pairs(pos, box, 1.01 * d_nn)
    keep = ~(frozen[i] & frozen[j])
    i, j, b = i[keep], j[keep], b[keep]
    n_hat = b / np.linalg.norm(b, axis=1)[:, None]
    f = -force * n_hat  # on i, pushed away from j
    contacts = Contacts(i, j, f, b, pos[i] + 0.5 * b)
    top = layer == n_layers - 1
    on_top = np.zeros(3)
    for s, other, sign in ((i, j, 1.0), (j, i, -1.0)):
        mask = top[s] & ~top[other]
        on_top += sign * f[mask].sum(axis=0)
    y_bottom = pos[layer == 0, 1].mean()
    y_top = pos[top, 1].mean()
    walls = {"bottom_y": y_bottom, "top_y": y_top, "top_force": on_top}
    frame = Frame(0.0, box, parts, contacts, walls)
    # the grains push the top plate up (+y): the confining pressure is +on_top[1] / area
    pressure = on_top[1] / (box.lengths[0] * box.lengths[2])
    return frame, pressure


def random_packing(n: int = 300, seed: int = 0, periodic_y: bool = False, xy_offset: float = 0.0,
                   shear_velocity: float = 0.0, diameter: float = 0.005, n_frozen: int = 40):
    """A disordered frame with random velocities, random contact forces and wall contacts.

    Not a physical state (forces are random): for tests of linearity, images and grids.
    ``n_frozen`` particles near y = lo are frozen unless the box is periodic in y.
    """
    rng = np.random.default_rng(seed)
    L = np.array([4.0, 6.0, 3.0]) * diameter * 2
    box = Box(lo=(0, 0, 0), hi=L, periodic=(True, periodic_y, True), xy_offset=xy_offset,
              shear_velocity=shear_velocity)
    pos = rng.uniform(0, 1, (n, 3)) * L
    frozen = np.zeros(n, bool)
    if not periodic_y and n_frozen:
        pos[:n_frozen, 1] = rng.uniform(0, 0.5 * diameter, n_frozen)
        frozen[:n_frozen] = True
    radius = diameter / 2 * rng.uniform(0.7, 1.3, n)
    vel = rng.normal(size=(n, 3)) + np.array([1.0, 0.2, -0.3])
    parts = make_particles(pos, radius, vel=vel, frozen=frozen)
    lengths_box = Box(lo=box.lo, hi=box.hi, periodic=(True, periodic_y, True))
    i, j, b = neighbour_pairs(pos, lengths_box, 1.2 * diameter)
    if periodic_y and xy_offset:
        # a pair across the y boundary: the image of j is shifted by the Lees-Edwards offset
        wrapped = np.round((pos[j, 1] - pos[i, 1]) / L[1])
        b = b.copy()
        b[:, 0] -= wrapped * xy_offset
    keep = ~(frozen[i] & frozen[j])
    i, j, b = i[keep], j[keep], b[keep]
    f = rng.normal(size=(len(i), 3))
    frac = rng.uniform(0.3, 0.7, len(i))
    point = pos[i] + frac[:, None] * b
    return Frame(0.0, box, parts, Contacts(i, j, f, b, point))


@pytest.fixture(scope="session")
def systems() -> SimpleNamespace:
    """The builders of this module."""
    return SimpleNamespace(fcc_positions=fcc_positions, make_particles=make_particles,
                           neighbour_pairs=neighbour_pairs, random_packing=random_packing,
                           compressed_fcc_between_plates=compressed_fcc_between_plates)
