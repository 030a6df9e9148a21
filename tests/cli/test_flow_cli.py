"""``granmix flow``: writes a profiles file with units, takes laws from a fit.json, refuses
bad input in one line with exit code 2."""

import json

import numpy as np
import pytest
import xarray as xr

from granmix.cli.app import main
from granmix.rheology.model import MONODISPERSE


def test_flow_slope_writes_profiles_with_units(tmp_path, capsys):
    out = tmp_path / "slope.nc"
    assert main(["flow", "slope", "--angle", "30", "--height", "20", "--points", "401",
                 "-o", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    with xr.open_dataset(out, engine="h5netcdf") as ds:
        assert ds["velocity"].attrs["units"] == "m s-1"
        assert ds["P"].attrs["units"] == "Pa"
        q = float(np.trapezoid(ds["velocity"][:, 0], ds["y"]))
        assert ds.attrs["flow_rate"] == pytest.approx(q, rel=1e-12)
    assert summary["flow_rate"] == pytest.approx(q, rel=1e-12)
    assert summary["height"] == pytest.approx(20 * 5e-3)


def test_flow_takes_the_laws_of_a_fit_json(tmp_path, capsys):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    fit = {k: {"value": v * 1.1 if k == "mu1" else v, "ci95": [None, None]}
           for k, v in MONODISPERSE.as_dict().items()}
    (sweep / "fit.json").write_text(json.dumps(fit))
    (sweep / "sweep.json").write_text(json.dumps({"mixture": {"phase": [
        {"diameter_mm": 3.0, "density": 2500.0, "friction": 0.53, "restitution": 0.6,
         "fraction": 1.0}]}}))
    assert main(["flow", "plane", "--speed", "0.2", "--height", "20",
                 "--fit", str(sweep / "fit.json"), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["law_mu1"] == pytest.approx(1.1 * MONODISPERSE.mu1)
    assert s["D43"] == pytest.approx(3e-3) and s["rho_s"] == pytest.approx(2500.0)


@pytest.mark.parametrize("args, field", [
    (["slope", "--angle", "20", "--height", "20"], "--angle"),
    (["slope", "--angle", "30", "--height", "-2"], "--height"),
    (["plane", "--speed", "0", "--height", "20"], "--speed"),
    (["slope", "--angle", "30", "--height", "20", "--fit", "missing.json"], "--fit"),
    (["slope", "--angle", "30", "--height", "20", "--phi", "0.9"], "--phi"),
])
def test_flow_refuses_bad_input_in_one_line(args, field, capsys, tmp_path):
    out = tmp_path / "x.nc"
    assert main(["flow", *args, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {field}")
    assert not out.exists()
