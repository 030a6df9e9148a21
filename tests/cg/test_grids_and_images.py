"""The y-profile is the x-z average of the 3D fields; periodic and Lees-Edwards images."""

import numpy as np
import pytest

from granmix.cg import CoarseGrainer, Grid3D, YGrid
from granmix.core.frame import Box, Contacts, Frame, Particles

D = 0.005
LINEAR_FIELDS = ("rho", "phi", "momentum", "contact_stress", "boundary_force")


def _fields(frame, grid):
    cg = CoarseGrainer(grid, cutoff=2 * D, keep_frames=True).compute(frame)
    return {name: cg.frame_series(name)[0] for name in LINEAR_FIELDS + ("kinetic_stress",)}


@pytest.mark.parametrize("periodic_y", [False, True])
def test_y_profile_equals_xz_average_of_3d_fields(systems, periodic_y):
    frame = systems.random_packing(n=150, seed=5, periodic_y=periodic_y,
                                   xy_offset=0.37 * D if periodic_y else 0.0,
                                   shear_velocity=0.6 if periodic_y else 0.0)
    ny = 12
    prof = _fields(frame, YGrid(0.0, frame.box.hi[1], ny))
    full = _fields(frame, Grid3D.from_box(frame.box, (32, ny, 24)))
    for name in LINEAR_FIELDS:
        avg = full[name].mean(axis=(0, 2))
        scale = np.abs(prof[name]).max()
        # the x-z mean of a periodic C2 field on a grid of spacing c / 8: error < 1e-4 of the
        # field's scale (measured 1e-6 .. 3e-5); an error in images or marginal is O(1)
        np.testing.assert_allclose(avg, prof[name], atol=1e-4 * scale, err_msg=name)


def _shift_x(frame, dx):
    p = frame.particles
    pos = p.position.copy()
    pos[:, 0] = (pos[:, 0] + dx - frame.box.lo[0]) % frame.box.lengths[0] + frame.box.lo[0]
    moved = pos - p.position
    c = frame.contacts
    contacts = Contacts(c.i, c.j, c.force, c.branch, c.point + moved[c.i])
    return Frame(frame.time, frame.box, Particles(p.id, p.phase, p.radius, p.mass, pos,
                                                  p.velocity, p.omega, p.frozen), contacts)


def _shift_y_lees_edwards(frame, dy):
    """Move everything up by dy; particles that leave through the top re-enter as LE images."""
    box = frame.box
    p = frame.particles
    pos = p.position.copy()
    vel = p.velocity.copy()
    pos[:, 1] += dy
    out = pos[:, 1] >= box.hi[1]
    pos[out, 1] -= box.lengths[1]
    pos[out, 0] -= box.xy_offset
    vel[out, 0] -= box.shear_velocity
    moved = pos - p.position
    c = frame.contacts
    contacts = Contacts(c.i, c.j, c.force, c.branch, c.point + moved[c.i])
    return Frame(frame.time, box, Particles(p.id, p.phase, p.radius, p.mass, pos, vel,
                                            p.omega, p.frozen), contacts)


@pytest.mark.parametrize("dx_cells", [3, 11])
def test_fields_do_not_change_under_periodic_shifts_in_x(systems, dx_cells):
    frame = systems.random_packing(n=150, seed=6)
    grid3 = Grid3D.from_box(frame.box, (16, 12, 8))
    dx = dx_cells * grid3.spacing[0]
    shifted = _shift_x(frame, dx)
    assert np.any(shifted.particles.position[:, 0] < frame.particles.position[:, 0])  # wrapped
    grid_y = YGrid(0.0, frame.box.hi[1], 12)
    a, b = _fields(frame, grid_y), _fields(shifted, grid_y)
    c3, d3 = _fields(frame, grid3), _fields(shifted, grid3)
    for name in a:
        np.testing.assert_allclose(b[name], a[name], rtol=1e-10, atol=1e-10 * np.abs(a[name]).max())
        np.testing.assert_allclose(d3[name], np.roll(c3[name], dx_cells, axis=0), rtol=1e-9,
                                   atol=1e-10 * np.abs(c3[name]).max(), err_msg=name)


def test_lees_edwards_fields_do_not_change_under_a_shift_across_y(systems):
    frame = systems.random_packing(n=200, seed=8, periodic_y=True, xy_offset=0.41 * D,
                                   shear_velocity=0.8)
    ny, k = 16, 5
    grid_y = YGrid(frame.box.lo[1], frame.box.hi[1], ny)
    shifted = _shift_y_lees_edwards(frame, k * grid_y.spacing)
    a, b = _fields(frame, grid_y), _fields(shifted, grid_y)
    expected = {name: np.roll(a[name], k, axis=0) for name in a}
    # the wrapped rows now hold the grains that were on top, moving slower by the velocity jump
    # U: the momentum is not periodic, j(y - Ly) = j(y) - U rho(y); the kinetic stress is
    # Galilean invariant and the image velocities make it so across the boundary
    expected["momentum"][:k, 0] -= frame.box.shear_velocity * expected["rho"][:k]
    for name in a:
        np.testing.assert_allclose(b[name], expected[name], rtol=1e-9,
                                   atol=1e-10 * np.abs(a[name]).max(), err_msg=name)
    # on a 3D grid, rows that did not wrap are plain shifts; the wrapped rows sit at x - offset
    grid3 = Grid3D.from_box(frame.box, (8, ny, 6))
    c3, d3 = _fields(frame, grid3), _fields(shifted, grid3)
    for name in c3:
        np.testing.assert_allclose(d3[name][:, k:], c3[name][:, :-k], rtol=1e-9,
                                   atol=1e-10 * np.abs(c3[name]).max(), err_msg=name)


def test_a_packing_across_the_lees_edwards_boundary_sees_its_images():
    # two particles straddling y = Ly: without images the profile near the faces would be lopsided
    L = 6 * D
    box = Box((0, 0, 0), (L, L, L), periodic=(True, True, True), xy_offset=0.0)
    pos = np.array([[1.0, 0.2, 1.0], [2.0, L / D - 0.2, 2.0]]) * D
    parts = Particles(np.arange(2), np.zeros(2, np.int32), np.full(2, D / 2), np.ones(2), pos,
                      np.zeros((2, 3)), np.zeros((2, 3)), np.zeros(2, bool))
    cg = CoarseGrainer(YGrid(0, L, 30), cutoff=2 * D).compute(Frame(0.0, box, parts))
    rho = cg.density
    np.testing.assert_allclose(rho, rho[::-1], rtol=0, atol=1e-12 * rho.max())  # about L / 2
    assert rho.sum() * cg.grid.spacing * L * L == pytest.approx(2.0, rel=1e-3)
