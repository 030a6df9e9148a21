"""Bond-orientational order (granmix.cg.order): published lattice values, the periodic and
Lees-Edwards images against a brute-force search, and rotation invariance."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from granmix.cg.order import NEIGHBOUR_FACTOR, averaged_q6, bonds
from granmix.core.frame import Box, Frame, Particles


def _frame(position, lengths, periodic=(True, True, True), offset=0.0, radius=0.5,
           frozen=None):
    n = len(position)
    box = Box(lo=np.zeros(3), hi=np.asarray(lengths, float), periodic=np.asarray(periodic),
              xy_offset=offset)
    particles = Particles(id=np.arange(n), phase=np.zeros(n, np.int32),
                          radius=np.broadcast_to(radius, (n,)).astype(float),
                          mass=np.ones(n), position=np.asarray(position, float),
                          velocity=np.zeros((n, 3)), omega=np.zeros((n, 3)),
                          frozen=np.zeros(n, bool) if frozen is None else frozen)
    return Frame(time=0.0, box=box, particles=particles)


def _lattice(basis, cell, n):
    cells = np.array(list(itertools.product(range(n), repeat=3)), float)
    pos = (cells[:, None, :] + np.asarray(basis)[None, :, :]).reshape(-1, 3) * cell
    return pos, np.asarray(cell) * n


# q6 of the perfect lattices, nearest shell (Steinhardt et al. 1983; Mickel et al. 2013):
# fcc 0.57452, hcp 0.48476, simple cubic 0.35355. Unit nearest-neighbour distance, d = 1.
FCC = ([[0, 0, 0], [.5, .5, 0], [.5, 0, .5], [0, .5, .5]], [np.sqrt(2)] * 3, 0.57452)
HCP = ([[0, 0, 0], [.5, .5, 0], [.5, 1 / 6, .5], [0, 2 / 3, .5]],
       [1.0, np.sqrt(3), np.sqrt(8 / 3)], 0.48476)
SIMPLE_CUBIC = ([[0, 0, 0]], [1.0] * 3, 0.35355)


@pytest.mark.parametrize("basis,cell,expected", [FCC, HCP, SIMPLE_CUBIC],
                         ids=["fcc", "hcp", "sc"])
def test_perfect_lattices_give_the_published_q6(basis, cell, expected):
    pos, lengths = _lattice(basis, cell, 4)
    q = averaged_q6(_frame(pos, lengths))
    assert np.allclose(q, expected, atol=5e-5)


def _brute_bonds(frame):
    """Every pair within f (R_i + R_j) over the 27 neighbouring images, by hand."""
    box, p = frame.box, frame.particles
    L = box.hi - box.lo
    found = set()
    for i in range(len(p.radius)):
        for j in range(len(p.radius)):
            for nx, ny, nz in itertools.product((-1, 0, 1), repeat=3):
                if (not box.periodic[0] and nx) or (not box.periodic[1] and ny) or \
                        (not box.periodic[2] and nz):
                    continue
                shift = np.array([nx * L[0] + ny * box.xy_offset, ny * L[1], nz * L[2]])
                d = p.position[j] + shift - p.position[i]
                if i != j and d @ d < (NEIGHBOUR_FACTOR * (p.radius[i] + p.radius[j])) ** 2:
                    found.add((min(i, j), max(i, j), *np.round(np.sign(i - j or 1) * -d, 9)))
    return found


@pytest.mark.parametrize("periodic,offset", [((True, True, True), 0.0),
                                             ((True, True, True), 1.37),
                                             ((True, True, True), -2.9),
                                             ((True, False, True), 0.0)],
                         ids=["periodic", "lees-edwards", "lees-edwards-negative", "walls"])
def test_bonds_match_a_brute_force_search_through_the_images(periodic, offset):
    rng = np.random.default_rng(7)
    lengths = np.array([5.0, 4.0, 4.5])
    pos = rng.random((70, 3)) * lengths
    radius = rng.uniform(0.35, 0.6, 70)
    frame = _frame(pos, lengths, periodic, offset, radius)
    i, j, d = bonds(frame)
    ours = set()
    for a, b, v in zip(i, j, d, strict=True):  # stored as (smaller, larger, x_larger - x_smaller)
        ours.add((min(a, b), max(a, b), *np.round(v if a < b else -v, 9)))
    assert len(i) == len(ours)  # no bond twice
    assert ours == _brute_bonds(frame)


def test_q6_is_invariant_under_rotation():
    rng = np.random.default_rng(3)
    pos = rng.random((300, 3)) * 6.0
    lattice, _ = _lattice(*FCC[:2], 3)
    rotated = Rotation.random(random_state=rng).apply(lattice)
    for points in (pos, lattice):
        frame = _frame(points, [100.0] * 3, (False, False, False))
        turned = _frame(Rotation.from_euler("xyz", [0.3, -1.1, 2.0]).apply(points) + 50.0,
                        [100.0] * 3, (False, False, False))
        assert np.allclose(averaged_q6(frame), averaged_q6(turned), atol=1e-10, equal_nan=True)
    # an fcc crystal's interior keeps q6 = 0.5745 in any orientation
    q = averaged_q6(_frame(rotated + 50.0, [100.0] * 3, (False, False, False)))
    centre = np.linalg.norm(rotated - rotated.mean(0), axis=1) < 0.5
    assert np.allclose(q[centre], FCC[2], atol=5e-5)


def test_a_grain_without_neighbours_has_no_order():
    q = averaged_q6(_frame([[1.0, 1.0, 1.0], [5.0, 5.0, 5.0]], [10.0] * 3))
    assert np.isnan(q).all()
