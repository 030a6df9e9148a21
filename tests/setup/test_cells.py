"""The plane-shear cell and the Lees-Edwards box: geometry, groups, no overlaps, validation."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from granmix.core import InputError
from granmix.materials import Mixture, Phase
from granmix.setup import (
    GROUP_BED,
    GROUP_BOTTOM_PLATE,
    GROUP_TOP_PLATE,
    LeesEdwardsCell,
    PlaneShearCell,
)

MONO = Mixture.monodisperse()
BI = Mixture((Phase(2e-3), Phase(5e-3, density=2500.0)), (0.5, 0.5))


@pytest.fixture(scope="module")
def default_cell():
    return PlaneShearCell(MONO, seed=1).build()


def test_defaults_follow_the_spec(default_cell, checks):
    s, D = default_cell, MONO.D43
    cell = PlaneShearCell(MONO)
    assert (cell.Lx, cell.Lz, cell.bed_height) == pytest.approx((10 * D, 10 * D, 20 * D))
    assert s.geometry == "plane_shear" and s.box.periodic == (True, False, True)
    np.testing.assert_allclose(s.box.lengths[[0, 2]], [10 * D, 10 * D])
    assert checks.min_gap(s.position, s.radius, s.box.lengths, s.box.periodic) >= 0.0
    # N is set by the compacted bed: phi_c Lx Lz H of grain volume, within one grain
    bed = s.members(GROUP_BED)
    v_bed = np.sum((4 / 3) * np.pi * s.radius[bed] ** 3)
    assert abs(v_bed - 0.58 * 10 * D * 10 * D * 20 * D) <= np.pi * D**3 / 6
    assert s.info["n_bed"] == len(bed)


def test_groups_plates_and_bed_are_stacked(default_cell):
    s = default_cell
    bottom, bed, top = (s.members(g) for g in (GROUP_BOTTOM_PLATE, GROUP_BED, GROUP_TOP_PLATE))
    assert len(bottom) and len(bed) and len(top)
    np.testing.assert_array_equal(s.frozen, s.group != GROUP_BED)
    np.testing.assert_array_equal(s.id, np.arange(len(s)))
    y = s.position[:, 1]
    assert np.all(y[bottom] == s.walls["bottom_y"]) and np.all(y[top] == s.walls["top_y"])
    # every bed grain lies between the plates' surfaces
    assert np.all(y[bed] - s.radius[bed] >= s.walls["bottom_y"] + s.radius[bottom].max())
    assert np.all(y[bed] + s.radius[bed] <= s.walls["top_y"] - s.radius[top].max())
    assert np.all((s.position >= s.box.lo) & (s.position <= s.box.hi))
    # the loose bed is at the loose solid fraction (within the one-d_max wall allowance)
    phi = s.info["phi_inserted"]
    assert 0.27 < phi <= 0.30
    assert s.info["top_plate_mass"] == pytest.approx(s.mass[top].sum())
    assert 0.79 < s.info["bottom_coverage"] < 0.81


def test_mixture_cell_with_two_layer_plates(checks):
    D = BI.D43
    s = PlaneShearCell(BI, Lx=6 * D, Lz=6 * D, bed_height=6 * D, plate_layers=2,
                       plate_sizes="d_max", seed=3).build()
    assert checks.min_gap(s.position, s.radius, s.box.lengths, s.box.periodic) >= 0.0
    assert np.all(s.position[:, 1] - s.radius >= 0.0)  # second layer stays above y = 0
    top = s.members(GROUP_TOP_PLATE)
    assert np.all(s.position[top, 1] >= s.walls["top_y"])  # top's second layer above it
    assert np.all(s.phase[s.frozen] == 1)  # d_max plates are of the 5 mm phase
    bed = s.members(GROUP_BED)
    v = s.radius[bed] ** 3
    eps = np.bincount(s.phase[bed], weights=v) / v.sum()
    np.testing.assert_allclose(eps, [0.5, 0.5], atol=(2.5e-3) ** 3 / v.sum())
    assert s.info["bottom_projected_coverage"] > 0.9
    frame = s.to_frame()
    assert len(frame.particles) == len(s) and np.all(frame.particles.velocity == 0)
    assert frame.walls["top_y"] == s.walls["top_y"]


def test_one_layer_plates_leak_small_grains_and_say_so():
    """A single d_max layer at coverage 0.8 has holes of ~0.6-0.8 d_max (measured); 2 mm grains
    pass through 5 mm plates, so build() warns; the nested second layer closes them."""
    D = BI.D43
    kw = {"Lx": 5 * D, "Lz": 5 * D, "bed_height": 4 * D, "plate_sizes": "d_max", "seed": 1}
    with pytest.warns(RuntimeWarning, match="fall through; use plate_layers=2"):
        s = PlaneShearCell(BI, **kw).build()
    assert s.info["bottom_max_hole_diameter"] > BI.d_min
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = PlaneShearCell(BI, plate_layers=2, **kw).build()
    assert s.info["bottom_max_hole_diameter"] < BI.d_min


def test_reproducible_from_seed():
    D = MONO.D43
    kw = {"Lx": 5 * D, "Lz": 5 * D, "bed_height": 5 * D}
    a, b = PlaneShearCell(MONO, seed=8, **kw).build(), PlaneShearCell(MONO, seed=8, **kw).build()
    c = PlaneShearCell(MONO, seed=9, **kw).build()
    np.testing.assert_array_equal(a.position, b.position)
    assert not np.array_equal(a.position[a.frozen], c.position[c.frozen])


def test_lees_edwards_box(checks):
    D = BI.D43
    s = LeesEdwardsCell(BI, Lx=5 * D, Ly=5 * D, Lz=5 * D, seed=2).build()
    assert s.geometry == "lees_edwards" and s.box.periodic == (True, True, True)
    assert s.walls == {} and not s.frozen.any() and np.all(s.group == GROUP_BED)
    assert checks.min_gap(s.position, s.radius, s.box.lengths, (True, True, True)) >= 0.0
    # compacted to phi_c the box would be Ly high; inserted it is taller by phi_c / phi_loose
    assert s.box.lengths[1] == pytest.approx(5 * D * 0.58 / 0.30, rel=0.02)
    assert s.info["phi_inserted"] == pytest.approx(0.30, rel=1e-9)


@pytest.mark.parametrize("kwargs, field", [
    ({"bed_height": 3.9 * 5e-3}, "cell.bed_height"), ({"Lx": 0.015}, "cell.Lx"),
    ({"Lz": float("inf")}, "cell.Lz"), ({"phi_loose": 0.5}, "phi_loose"),
    ({"phi_compacted": 0.75}, "phi_compacted"), ({"phi_compacted": 0.2}, "phi_compacted"),
    ({"plate_layers": 3}, "plate_layers"), ({"plate_coverage": 0.9}, "plate_coverage"),
    ({"plate_sizes": "big"}, "plate_sizes"), ({"seed": -1}, "seed"), ({"seed": 1.5}, "seed"),
])
def test_invalid_cells_are_refused_with_the_field(kwargs, field):
    with pytest.raises(InputError, match=field):
        PlaneShearCell(MONO, **kwargs)


def test_thin_lees_edwards_box_and_bad_mixture():
    with pytest.raises(InputError, match="cell.Ly.*4 D43"):
        LeesEdwardsCell(MONO, Ly=0.01)
    with pytest.raises(InputError, match="cell.mixture"):
        PlaneShearCell("5 mm glass")


def test_setup_does_not_import_the_engine():
    code = "import sys, granmix.setup; print('granmix.engine' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "False"
