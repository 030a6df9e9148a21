"""Coarse-grained fields against exact results: lattice, translation, ideal gas, static stress."""

import numpy as np
import pytest

from granmix.cg import CoarseGrainer, Grid3D, YGrid
from granmix.core.frame import Box, Frame

D = 0.005
FCC_PHI = np.pi / (3 * np.sqrt(2))  # 0.74048, touching spheres


def test_fcc_solid_fraction_in_the_interior(systems):
    a = D * np.sqrt(2)  # touching neighbours
    n_y = 10
    frame = Frame(0.0, Box((0, 0, 0), (4 * a, n_y * a, 4 * a)),
                  systems.make_particles(systems.fcc_positions((4, n_y, 4), a), D / 2))
    cg = CoarseGrainer(YGrid(0, n_y * a, 60), cutoff=2 * D).compute(frame)
    y = cg.grid.points
    interior = (y > 2 * D + a) & (y < n_y * a - 2 * D - a)  # kernel reaches no free surface
    assert interior.sum() > 10
    # issue: 0.7405 within 0.5 %; the kernel sum over the layers is smooth to ~1e-4
    np.testing.assert_allclose(cg.solid_fraction[interior], FCC_PHI, rtol=5e-3)
    rho_s = 1000.0
    np.testing.assert_allclose(cg.density[interior], rho_s * FCC_PHI, rtol=5e-3)


@pytest.mark.parametrize("grid_kind", ["y", "3d"])
def test_uniform_translation_gives_that_velocity_and_no_kinetic_stress(systems, grid_kind):
    base = systems.random_packing(n=200, seed=1, n_frozen=0)
    v0 = np.array([0.7, -0.1, 0.25])
    p = base.particles
    moved = systems.make_particles(p.position, p.radius, vel=np.tile(v0, (len(p), 1)))
    frame = Frame(0.0, base.box, moved, base.contacts)
    grid = (YGrid(0.0, base.box.hi[1], 24) if grid_kind == "y"
            else Grid3D.from_box(base.box, (8, 12, 6)))
    cg = CoarseGrainer(grid, cutoff=2 * D).compute(frame)
    occupied = cg.density > 1e-3 * cg.density.max()
    np.testing.assert_allclose(cg.velocity[occupied], np.broadcast_to(v0, (occupied.sum(), 3)),
                               rtol=1e-12)
    scale = cg.density[occupied].max() * np.dot(v0, v0)  # the scale of sum m v v psi
    assert np.abs(cg.kinetic_stress[occupied]).max() < 1e-12 * scale


def test_ideal_gas_kinetic_stress_is_rho_times_velocity_covariance(systems):
    rng = np.random.default_rng(7)
    L = 8 * D
    n = 40000
    box = Box((0, 0, 0), (L, L, L), periodic=(True, True, True))
    cov = np.array([[2.0, 0.6, 0.0], [0.6, 1.0, -0.3], [0.0, -0.3, 0.5]])
    mean_v = np.array([3.0, 0.0, -1.0])
    vel = rng.multivariate_normal(mean_v, cov, size=n)
    parts = systems.make_particles(rng.uniform(0, L, (n, 3)), 1e-4, vel=vel)
    cg = CoarseGrainer(YGrid(0, L, 16), cutoff=2 * D).compute(Frame(0.0, box, parts))
    rho = cg.density.mean()
    sigma_k = cg.kinetic_stress.mean(axis=0)
    # sampling noise of a covariance estimate ~ sqrt(2 / n) ~ 0.7 %; subtracting each bin's own
    # CG velocity removes a fraction ~ 1 / n_eff of the variance, with n_eff ~ n * 2 c / L / 2
    # ~ 1e4 particles per bin (0.01 %): 3 % of the largest component covers both with margin
    np.testing.assert_allclose(sigma_k, rho * cov, atol=0.03 * rho * cov.max())
    np.testing.assert_allclose(cg.velocity.mean(axis=0), mean_v, atol=0.03)


def test_static_compressed_packing_bulk_stress_matches_plate_pressure(systems):
    frame, plate_pressure = systems.compressed_fcc_between_plates()
    cg = CoarseGrainer(YGrid(frame.box.lo[1], frame.box.hi[1], 80), cutoff=2 * D).compute(frame)
    y = cg.grid.points
    bulk = (y > frame.walls["bottom_y"] + 3 * D) & (y < frame.walls["top_y"] - 3 * D)
    assert bulk.sum() > 10
    sigma = cg.stress[bulk]
    pressure = np.trace(sigma, axis1=1, axis2=2) / 3
    # issue: within 2 %; an exact lattice sum leaves ~1e-4 ripple
    np.testing.assert_allclose(sigma[:, 1, 1], plate_pressure, rtol=0.02)
    np.testing.assert_allclose(pressure, plate_pressure, rtol=0.02)
    # the boundary interaction force of each plate carries the plate load (momentum balance)
    t_y = cg.boundary_force_density[:, 1]
    lower = y < 0.5 * (frame.walls["bottom_y"] + frame.walls["top_y"])
    assert t_y[lower].sum() * cg.grid.spacing == pytest.approx(plate_pressure, rel=1e-3)
    assert t_y[~lower].sum() * cg.grid.spacing == pytest.approx(-plate_pressure, rel=1e-3)


def test_total_mass_and_volume_are_conserved_on_the_3d_grid(systems):
    frame = systems.random_packing(n=150, seed=2, periodic_y=True, xy_offset=0.3 * D)
    grid = Grid3D.from_box(frame.box, (16, 24, 12))
    cg = CoarseGrainer(grid, cutoff=2 * D).compute(frame)
    cell = np.prod(grid.spacing)
    p = frame.particles
    # midpoint rule on a C2 kernel with c / h ~ 8: quadrature error ~ 1e-5
    assert cg.density.sum() * cell == pytest.approx(p.mass.sum(), rel=1e-4)
    assert cg.solid_fraction.sum() * cell == pytest.approx(p.volume.sum(), rel=1e-4)
    # without a velocity jump across y (shear_velocity = 0) every image carries v: the total
    # momentum is the particles' momentum
    np.testing.assert_allclose(cg.momentum_density.reshape(-1, 3).sum(0) * cell,
                               (p.mass[:, None] * p.velocity).sum(0), rtol=1e-4)


def test_contact_stress_averaged_over_a_periodic_box_is_the_virial(systems):
    # integral of sigma^c over one period = sum f (x) (x_i - x_j) exactly (each line integral of
    # the kernel integrates to 1), Lees-Edwards images and branches across the faces included
    frame = systems.random_packing(n=200, seed=9, periodic_y=True, xy_offset=0.31 * D,
                                   shear_velocity=0.4)
    c = frame.contacts
    virial = -(c.force[:, :, None] * c.branch[:, None, :]).sum(0) / frame.box.volume
    cg = CoarseGrainer(YGrid(0.0, frame.box.hi[1], 60), cutoff=2 * D).compute(frame)
    # midpoint rule over a whole period of a smooth periodic profile: error ~1e-9 (measured)
    np.testing.assert_allclose(cg.contact_stress.mean(axis=0), virial, rtol=0,
                               atol=1e-6 * np.abs(virial).max())
