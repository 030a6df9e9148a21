"""The compute object: accumulation, read-only results, errors, the Dataset it returns."""

import numpy as np
import pytest

from granmix.cg import CoarseGrainer, Grid3D, YGrid
from granmix.core.errors import InputError

D = 0.005


def test_results_raise_before_compute():
    cg = CoarseGrainer(YGrid(0, 0.03, 10), cutoff=2 * D)
    for name in ("density", "stress", "velocity", "granular_temperature"):
        with pytest.raises(AttributeError, match="compute"):
            getattr(cg, name)


def test_frames_accumulate_into_their_mean_and_reset_discards_them(systems):
    f1 = systems.random_packing(n=120, seed=1)
    f2 = systems.random_packing(n=120, seed=2)
    grid = YGrid(0, f1.box.hi[1], 12)
    one = CoarseGrainer(grid, cutoff=2 * D).compute(f1)
    two = CoarseGrainer(grid, cutoff=2 * D).compute(f2)
    both = CoarseGrainer(grid, cutoff=2 * D).compute(f1).compute(f2)
    assert both.n_frames == 2
    for name in ("density", "kinetic_stress", "contact_stress", "boundary_force_density"):
        np.testing.assert_allclose(getattr(both, name),
                                   0.5 * (getattr(one, name) + getattr(two, name)), rtol=1e-12)
    # the mean velocity is mass weighted, not the mean of the frames' velocities
    np.testing.assert_allclose(both.velocity, both.momentum_density / both.density[:, None])
    both.compute(f1, reset=True)
    np.testing.assert_array_equal(both.density, one.density)
    assert both.n_frames == 1
    with pytest.raises(ValueError):
        both.density[0] = 1.0  # results are read-only


def test_temperature_is_trace_of_kinetic_stress_over_three_rho(systems):
    cg = CoarseGrainer(YGrid(0, 0.06, 12), cutoff=2 * D).compute(systems.random_packing(seed=3))
    ok = cg.density > 0
    np.testing.assert_allclose(cg.granular_temperature[ok],
                               np.trace(cg.kinetic_stress[ok], axis1=1, axis2=2)
                               / (3 * cg.density[ok]))


def test_dataset_states_kernel_cutoff_std_and_units(systems):
    frame = systems.random_packing(n=100, seed=4)
    cg = CoarseGrainer(YGrid(0, frame.box.hi[1], 8), cutoff=2 * D).compute(frame).compute(frame)
    ds = cg.to_dataset(include_frames=True)
    assert ds.attrs["kernel"] == "lucy"
    assert ds.attrs["kernel_cutoff"] == pytest.approx(2 * D)
    assert ds.attrs["kernel_std_per_axis"] == pytest.approx(2 * D / np.sqrt(12))
    assert "width" not in " ".join(ds.attrs)
    for name, var in ds.data_vars.items():
        assert var.attrs["units"] and var.attrs["long_name"], name
    assert ds["stress"].dims == ("y", "i", "j")
    assert ds["rho_frames"].shape == (2, 8)
    np.testing.assert_allclose(ds["stress"].sel(i="x", j="y"), cg.stress[:, 0, 1])
    ds3 = CoarseGrainer(Grid3D.from_box(frame.box, (4, 5, 3)), cutoff=2 * D).compute(
        frame).to_dataset()
    assert ds3["rho"].dims == ("x", "y", "z")


def test_bad_parameters_raise_input_errors(systems):
    with pytest.raises(InputError, match="cutoff"):
        CoarseGrainer(YGrid(0, 1, 4), cutoff=-1.0)
    with pytest.raises(InputError, match="kernel"):
        CoarseGrainer(YGrid(0, 1, 4), kernel="gauss", cutoff=1.0)
    with pytest.raises(InputError, match="n_bins"):
        YGrid(0, 1, 0)
    frame = systems.random_packing(n=50, seed=5)
    bad = Grid3D((0, 0, 0), (0.5 * frame.box.hi[0], frame.box.hi[1], frame.box.hi[2]), (4, 4, 4))
    with pytest.raises(InputError, match="grid.x"):
        CoarseGrainer(bad, cutoff=2 * D).compute(frame)
