"""A segregating mixture seen through the per-phase fields: a small bidisperse bed sheared
down a slope (real DEM run, ~530 grains, 1 thread) ends with its small grains lower than its
large ones, and summary.json carries each phase's shares."""

import json

import numpy as np
import pytest
import xarray as xr

from granmix.config.run import RunConfig

# Small grains that are also denser (2 mm, 2500 kg/m^3, 30 % of the volume) among 4 mm ones of
# 1050 kg/m^3: size (kinetic sieving) and density both drive the small grains down, so that 40
# strain units at I = 0.5 show it. A soft contact (kappa 3000) and dt = t_c / 25 keep the run
# short (~20 s of CPU); overlaps stay below 10 % of a diameter.
SEGREGATING = {
    "mixture": {"phase": [
        {"diameter_mm": 2.0, "density": 2500.0, "friction": 0.53, "restitution": 0.6,
         "fraction": 0.3},
        {"diameter_mm": 4.0, "density": 1050.0, "friction": 0.53, "restitution": 0.6,
         "fraction": 0.7}]},
    "cell": {"length_x": 5.0, "length_z": 5.0, "bed_height": 10.0, "gravity": "slope",
             "slope_angle": 30.0, "g": 30.0},
    "state": {"pressure": 500.0, "inertial_number": 0.5},
    "protocol": {"compaction_time": 20.0, "steady_window_strain": 1.0, "steady_rel_tol": 0.3,
                 "max_transient_strain": 3.0},
    "sampling": {"interval_strain": 1.0, "window_strain": 40.0},
    "engine": {"threads": 1, "dt_factor": 25.0, "max_overlap_fraction": 0.1,
               "contact": {"kappa": 3000.0}},
}


def centre_heights(ds) -> np.ndarray:
    """Volume-weighted mean height of each phase between the plates [D43]:
    int h phi_p dh / int phi_p dh. The plates' layering (small grains in the plate gaps) is
    alike at both plates, so it cancels to first order; gravity does not."""
    y = ds["y"].values
    b, t, d = ds.attrs["bottom_y"], ds.attrs["top_y"], ds.attrs["D43"]
    inside = (y > b) & (y < t)
    h = (y[inside] - b) / d
    phi_p = ds["phase_phi"].values[:, inside]
    return (phi_p * h).sum(axis=1) / phi_p.sum(axis=1)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2])
def test_small_grains_sink_in_a_sheared_bidisperse_bed(tmp_path, seed):
    from granmix.campaign.run.experiment import run_experiment
    from granmix.rheology.measures import coarse_grain_run

    cfg = RunConfig.model_validate({**SEGREGATING, "seed": seed})
    run_experiment(cfg, tmp_path, threads=1, quiet=True)
    coarse_grain_run(tmp_path)
    with xr.open_dataset(tmp_path / "profiles.nc", engine="h5netcdf") as ds:
        small, large = centre_heights(ds)
    # measured (seeds 1, 2): the small grains' centre 1.03 and 1.21 D43 below the large ones'
    # in a bed of 11.8 D43; a run that did not separate (equal densities, vertical gravity,
    # shear near the top only) gave -0.03. Require 0.5 D43, half the smaller measured value.
    assert large - small > 0.5
    summary = json.loads((tmp_path / "summary.json").read_text())
    shares = summary["phases"]
    assert [s["phase"] for s in shares] == [0, 1]
    assert sum(s["concentration"] for s in shares) == pytest.approx(1.0, rel=1e-12)
    assert sum(s["pressure_share"] for s in shares) == pytest.approx(1.0, rel=1e-10)
