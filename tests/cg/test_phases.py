"""Per-phase fields of a mixture add up to the mixture's fields (phi, momentum, stress)."""

import numpy as np
import pytest

from granmix.cg import CoarseGrainer, Grid3D, YGrid
from granmix.core.frame import Contacts, Frame, Particles


def _with_phases(frame, n_phases, seed):
    p = frame.particles
    phase = np.random.default_rng(seed).integers(0, n_phases, len(p))
    parts = Particles(p.id, phase, p.radius, p.mass, p.position, p.velocity, p.omega, p.frozen)
    return Frame(frame.time, frame.box, parts, frame.contacts, frame.walls)


@pytest.mark.parametrize("lees_edwards", [False, True], ids=["walls", "lees-edwards"])
def test_phase_shares_sum_to_the_mixture_fields(systems, lees_edwards):
    kw = {"periodic_y": True, "xy_offset": 0.013, "shear_velocity": 0.7} if lees_edwards else {}
    frames = [_with_phases(systems.random_packing(n=300, seed=s, **kw), 3, s) for s in (1, 2)]
    box = frames[0].box
    cg = CoarseGrainer(YGrid(box.lo[1], box.hi[1], 24), cutoff=0.008)
    for f in frames:
        cg.compute(f)
    assert cg.n_phases == 3
    ph = cg.phase_fields()
    scale = {"phi": np.max(cg.solid_fraction), "mom": np.max(np.abs(cg.momentum_density)),
             "kin": np.max(np.abs(cg.kinetic_stress)), "con": np.max(np.abs(cg.contact_stress))}
    # round-off: the same sources, partitioned (contact branches split at the contact point)
    np.testing.assert_allclose(ph["phase_phi"].sum(0), cg.solid_fraction,
                               atol=1e-12 * scale["phi"])
    np.testing.assert_allclose(ph["phase_rho"].sum(0), cg.density, rtol=1e-12)
    np.testing.assert_allclose(ph["phase_momentum"].sum(0), cg.momentum_density,
                               atol=1e-12 * scale["mom"])
    np.testing.assert_allclose(ph["phase_kinetic_stress"].sum(0), cg.kinetic_stress,
                               atol=1e-11 * scale["kin"])
    np.testing.assert_allclose(ph["phase_contact_stress"].sum(0), cg.contact_stress,
                               atol=1e-11 * scale["con"])
    np.testing.assert_allclose(ph["phase_stress"].sum(0), cg.stress,
                               atol=1e-11 * (scale["kin"] + scale["con"]))
    conc = ph["phase_concentration"].sum(0)
    np.testing.assert_allclose(conc[cg.solid_fraction > 0], 1.0, rtol=1e-12)
    ds = cg.to_dataset()
    assert ds["phase_velocity"].dims == ("phase", "y", "i")
    assert ds["phase_T"].attrs["units"] == "m2 s-2"


def test_phase_shares_sum_on_a_3d_grid(systems):
    frame = _with_phases(systems.random_packing(n=200, seed=5), 2, 5)
    grid = Grid3D.from_box(frame.box, (4, 6, 3))
    cg = CoarseGrainer(grid, cutoff=0.008).compute(frame)
    ph = cg.phase_fields()
    np.testing.assert_allclose(ph["phase_contact_stress"].sum(0), cg.contact_stress,
                               atol=1e-11 * np.max(np.abs(cg.contact_stress)))
    np.testing.assert_allclose(ph["phase_phi"].sum(0), cg.solid_fraction,
                               atol=1e-12 * np.max(cg.solid_fraction))


def test_one_phase_writes_mixture_fields_only(systems):
    frame = systems.random_packing(n=100, seed=3)
    cg = CoarseGrainer(YGrid(frame.box.lo[1], frame.box.hi[1], 10), cutoff=0.008)
    cg.compute(frame)
    assert cg.n_phases == 0 and "phase_phi" not in cg.to_dataset()


def test_contact_points_stored_next_to_another_image_give_the_same_fields(systems):
    # the engine computes a contact point next to its unwrapped x_i and then wraps the
    # positions it writes: a point can sit a box length away from the written x_i
    frame = _with_phases(systems.random_packing(n=300, seed=7), 2, 7)
    c = frame.contacts
    shifted_point = np.array(c.point)
    L = frame.box.lengths
    shifted_point[::3, 0] += L[0]
    shifted_point[1::3, 2] -= L[2]
    shifted = Frame(frame.time, frame.box, frame.particles,
                    Contacts(c.i, c.j, c.force, c.branch, shifted_point), frame.walls)
    grid = YGrid(frame.box.lo[1], frame.box.hi[1], 16)
    a = CoarseGrainer(grid, cutoff=0.008).compute(frame)
    b = CoarseGrainer(grid, cutoff=0.008).compute(shifted)
    scale = np.max(np.abs(a.contact_stress))
    np.testing.assert_allclose(b.contact_stress, a.contact_stress, atol=1e-12 * scale)
    np.testing.assert_allclose(b.phase_fields()["phase_contact_stress"],
                               a.phase_fields()["phase_contact_stress"], atol=1e-12 * scale)
    np.testing.assert_allclose(b.boundary_force_density, a.boundary_force_density, atol=1e-12)
