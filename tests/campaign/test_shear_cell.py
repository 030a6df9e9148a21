"""The shear-cell experiment end to end: the annotated example through the CLI, then physics
checks on its output (servo, velocity profile, slip), and the gravity setting."""

import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from granmix.config.run import RunConfig
from granmix.snapshots import open_snapshots

CLI = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
       "sys.exit(main(sys.argv[1:]))"]


def granmix(*args, check=True):
    r = subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=2400)  # a bound
    if check:
        assert r.returncode == 0, r.stderr[-3000:]
    return r


@pytest.fixture(scope="module")
def example_run(tmp_path_factory):
    """`granmix run --example simple-shear > c.toml && granmix run c.toml --out r`, then cg."""
    root = tmp_path_factory.mktemp("example")
    cfg = root / "c.toml"
    cfg.write_text(granmix("run", "--example", "simple-shear").stdout)
    out = root / "r"
    granmix("run", str(cfg), "--out", str(out), "--quiet")
    granmix("cg", str(out))
    return cfg, out


def test_run_writes_outputs_and_metadata(example_run):
    cfg, out = example_run
    info = json.loads((out / "run.json").read_text())
    for key in ("config", "versions", "seed", "wall_time", "steady_time", "pressure_error",
                "particle_steps_per_second"):
        assert key in info
    assert info["complete"] and info["steady"]
    # The config echo is the resolved config: it validates again to the same object.
    assert RunConfig.model_validate(info["config"]).resolved() == info["config"]
    with open_snapshots(out / "snapshots.h5") as snaps:
        assert len(snaps) == info["n_snapshots"] >= 10
        frame = snaps[0]
        assert len(frame.contacts) > 0 and {"top_y", "bottom_y", "top_force"} <= set(frame.walls)


def test_servo_holds_the_plate_stress_within_one_percent(example_run):
    _, out = example_run
    info = json.loads((out / "run.json").read_text())
    # Mean plate normal stress over the sampling window against P: within 1 %.
    assert info["pressure_error"] < 0.01
    assert info["plate_normal_stress"] == pytest.approx(info["pressure"], rel=0.01)


def _bulk_profile(out):
    ds = xr.open_dataset(out / "profiles.nc")
    info = json.loads((out / "run.json").read_text())
    mask = ds["analysed"].values.astype(bool)
    y = ds["y"].values[mask]
    vx = ds["velocity"].values[mask, 0]
    return ds, info, y, vx


def test_bulk_velocity_profile_is_linear_without_gravity(example_run):
    """R^2 of a straight line through the bulk CG velocity profile. The wall cell's profile is
    slightly steeper under the servo-driven top plate, and the run is chaotic: measured on the
    example with seeds 1-5, R^2 = 0.977, 0.984, 0.989, 0.997, 0.989; a localised or plug flow
    gives well under 0.9. Hence 0.97."""
    _, out = example_run
    ds, info, y, vx = _bulk_profile(out)
    coef = np.polyfit(y, vx, 1)
    resid = vx - np.polyval(coef, y)
    r2 = 1.0 - resid.var() / vx.var()
    assert r2 > 0.97
    # Velocity increases towards the moving top plate.
    assert coef[0] > 0


def test_no_slip_at_the_plates(example_run):
    """Slip: the CG velocity of the flowing grains one D43 from each plate's face layer against
    the plate's own velocity. Measured on the example: 5 % of V at the bottom, 10 % at the top;
    the tolerance is 20 % of V (a monolayer of equal grains at 75 % coverage is rough but not
    perfectly gripping; two layers change little)."""
    _, out = example_run
    ds = xr.open_dataset(out / "profiles.nc")
    info = json.loads((out / "run.json").read_text())
    V, D = info["top_speed"], info["D43"]
    y = ds["y"].values
    vx = ds["velocity"].values[:, 0]
    v_bottom = np.interp(ds.attrs["bottom_y"] + D, y, vx)
    v_top = np.interp(ds.attrs["top_y"] - D, y, vx)
    assert abs(v_bottom) / V < 0.2
    assert abs(v_top - V) / V < 0.2


def test_existing_output_is_not_overwritten_without_force(example_run):
    cfg, out = example_run
    r = granmix("run", str(cfg), "--out", str(out), "--quiet", check=False)
    assert r.returncode == 2 and "--force" in r.stderr and "Traceback" not in r.stderr


GRAVITY = """
seed = 5
[cell]
length_x = 5.0
length_z = 5.0
bed_height = 10.0
gravity = "vertical"
g = 60.0
[state]
pressure = 2000.0
inertial_number = 0.1
[protocol]
compaction_time = 20.0
steady_window_strain = 1.0
steady_rel_tol = 0.1
max_transient_strain = 3.0
[sampling]
interval_strain = 0.1
window_strain = 1.5
"""


def test_gravity_along_minus_y_makes_the_profile_non_linear(tmp_path):
    """With g along -y the pressure grows with depth (here by ~90 %: rho phi g H ~ 1.8 kPa on
    P = 2 kPa), so the shear concentrates under the moving plate. Documented measure: the mean
    shear rate of the upper half of the analysed bed over that of the lower half; a linear
    profile gives 1 (the gravity-free example: 1.0 to 1.5 from its noise), we require > 2."""
    cfg = tmp_path / "g.toml"
    cfg.write_text(GRAVITY)
    out = tmp_path / "g"
    granmix("run", str(cfg), "--out", str(out), "--quiet")
    granmix("cg", str(out))
    ds = xr.open_dataset(out / "profiles.nc")
    assert ds.attrs["mode"] != "simple_shear"
    mask = ds["analysed"].values.astype(bool)
    y = ds["y"].values[mask]
    vx = ds["velocity"].values[mask, 0]
    mid = 0.5 * (y[0] + y[-1])
    lower, upper = y <= mid, y >= mid
    rate_lower = np.polyfit(y[lower], vx[lower], 1)[0]
    rate_upper = np.polyfit(y[upper], vx[upper], 1)[0]
    assert rate_upper > 2.0 * max(rate_lower, 1e-9)


LEES_EDWARDS = """
seed = 2
[cell]
kind = "lees_edwards"
length_x = 6.0
length_z = 6.0
bed_height = 6.0
[state]
inertial_number = 0.1
[protocol]
compaction_time = 30.0
max_transient_strain = 4.0
[sampling]
interval_strain = 0.05
window_strain = 2.0
"""


def test_lees_edwards_bulk_cell_sets_I_and_holds_P(tmp_path):
    """The wall-free cell imposes gammadot directly: the measured bulk I equals the target
    within 10 % (measured 0.101-0.103 for 0.1) and the box servo holds sigma_yy within 1 %;
    the CG sigma_yy of the bulk is P within 3 % (measured, seeds 2-3: 0.990-1.004 P). The
    mean stress P = tr(sigma)/3 lies below sigma_yy by the normal-stress differences
    (sigma_zz = 0.83-0.90 P here) and fluctuates in this ~200-grain box: measured 1833-1940 Pa,
    hence (0.85, 1.02) P."""
    cfg = tmp_path / "le.toml"
    cfg.write_text(LEES_EDWARDS)
    out = tmp_path / "le"
    granmix("run", str(cfg), "--out", str(out), "--quiet")
    granmix("cg", str(out))
    info = json.loads((out / "run.json").read_text())
    summary = json.loads((out / "summary.json").read_text())
    assert info["geometry"] == "lees_edwards" and info["n_wall_particles"] == 0
    assert info["pressure_error"] < 0.01
    assert summary["I"]["value"] == pytest.approx(0.1, rel=0.1)
    ds = xr.open_dataset(out / "profiles.nc")
    bulk = ds["analysed"].values.astype(bool)
    assert ds["stress"].values[bulk][:, 1, 1].mean() == pytest.approx(2000.0, rel=0.03)
    assert 0.85 * 2000.0 < summary["P"]["value"] < 1.02 * 2000.0
