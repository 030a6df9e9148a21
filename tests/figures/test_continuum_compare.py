"""DEM against continuum: the run's cell is mapped onto the continuum flow (pressure, plate
speed, gap between the plates' layers, gravity and its tilt), and the flow rates compared."""

import numpy as np
import pytest
import xarray as xr

from granmix.continuum import from_mixture, plane_shear
from granmix.figures.continuum import compare, dem_flow_rate, plot_dem_vs_continuum
from granmix.materials import Mixture

LAW = from_mixture(Mixture.monodisperse())
RUN = {"pressure": 500.0, "top_speed": 0.6, "label": "x",
       "config": {"cell": {"gravity": "slope", "slope_angle": 60.0, "g": 9.81}}}


def _profile_dataset(velocity_of_h, bottom=0.004, gap=0.06, n=60):
    y = np.linspace(bottom - 0.01, bottom + gap + 0.01, n)
    v = np.zeros((n, 3))
    v[:, 0] = velocity_of_h(np.clip(y - bottom, 0.0, gap))
    ds = xr.Dataset({"velocity": (("y", "i"), v), "phi": ("y", np.full(n, 0.58)),
                     "analysed": ("y", np.ones(n, np.int8))}, coords={"y": y})
    ds.attrs.update({"bottom_y": bottom, "top_y": bottom + gap, "D43": 0.005})
    return ds


def test_a_dem_profile_equal_to_the_continuum_one_gives_no_difference():
    gap = 0.06
    exact = plane_shear(LAW, pressure=500.0, top_speed=0.6, height=gap, g=9.81, angle_deg=60.0,
                        n_points=801)
    ds = _profile_dataset(lambda h: np.interp(h, exact.y, exact.velocity), gap=gap, n=400)
    cmp = compare(ds, RUN, LAW)
    assert cmp["Q_continuum"] == pytest.approx(exact.flow_rate, rel=1e-9)
    assert abs(cmp["relative"]) < 1e-3  # only the bins' trapezoid rule differs
    # the wrong tilt (gravity across the bed) is a different flow: the mapping matters
    vertical = {**RUN, "config": {"cell": {"gravity": "vertical", "g": 9.81}}}
    assert abs(compare(ds, vertical, LAW)["relative"]) > 0.01
    fig = plot_dem_vs_continuum(ds, cmp, title="t")
    assert "flow rate" in fig._suptitle.get_text()


def test_dem_flow_rate_of_a_linear_profile():
    ds = _profile_dataset(lambda h: 0.6 * h / 0.06)
    assert dem_flow_rate(ds, 0.6) == pytest.approx(0.5 * 0.6 * 0.06, rel=1e-12)
