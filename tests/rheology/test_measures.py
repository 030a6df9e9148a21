"""Measures (docs/measures.md) on hand-made tensors and on synthetic sheared runs."""

import json

import numpy as np
import pytest
import xarray as xr

from granmix.core.errors import InputError
from granmix.core.frame import Box, Contacts, Frame, Particles
from granmix.rheology.formulas import friction_2d, friction_3d, pressure, shear_stress_ratio
from granmix.rheology.measures import (
    MEASURE_KEYS,
    coarse_grain_frames,
    coarse_grain_run,
    infer_mode,
    snapshot_bulk,
    velocity_profile_shape,
)

D = 0.005
RHO_S = 1050.0
FCC_BASIS = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]])


def _rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def test_stress_measures_by_hand():
    p, a, b, tau = 100.0, 12.0, -5.0, 30.0
    sigma = np.array([[p + a, tau, 0.0], [tau, p + b, 0.0], [0.0, 0.0, p - a - b]])
    assert pressure(sigma) == pytest.approx(p)
    assert friction_2d(sigma) == pytest.approx(np.hypot((a - b) / 2, tau) / p)
    dev = np.array([a, b, -a - b])
    assert friction_3d(sigma) == pytest.approx(np.sqrt(0.5 * (dev @ dev + 2 * tau**2)) / p)
    assert shear_stress_ratio(sigma) == pytest.approx(tau / p)
    # a non-symmetric stress uses its symmetric part
    skew = sigma.copy()
    skew[0, 1] += 4.0
    skew[1, 0] -= 4.0
    assert friction_2d(skew) == pytest.approx(friction_2d(sigma))
    # tensile or empty states give NaN, not a division by zero
    assert np.isnan(friction_2d(np.zeros((3, 3))))


def test_mu_3d_is_frame_invariant_and_mu_2d_invariant_about_z():
    sigma = np.array([[120.0, 25.0, 7.0], [25.0, 95.0, -3.0], [7.0, -3.0, 101.0]])
    rot = _rotation(1)
    assert friction_3d(rot @ sigma @ rot.T) == pytest.approx(friction_3d(sigma), rel=1e-12)
    t = 0.7
    rz = np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])
    assert friction_2d(rz @ sigma @ rz.T) == pytest.approx(friction_2d(sigma), rel=1e-12)


def sheared_fcc_run(n_frames=16, gammadot=2.0, noise=0.05, sigma_c=None, seed=0,
                    n_xz=4, n_layers=28):
    """Frames of an FCC crystal between frozen plates with a prescribed contact stress.

    Every bond carries f_ij = -A b_ij with A symmetric: each particle's forces cancel (lattice
    symmetry) and the bulk contact stress is exactly sigma^c = 2 sqrt(2) A / d_nn. Velocities:
    v_x = gammadot (y - y_mid) plus Gaussian noise of sd ``noise`` in every component.
    """
    sigma_c = np.array([[2000.0, 600.0, 0], [600.0, 2000.0, 0], [0, 0, 2000.0]]) \
        if sigma_c is None else sigma_c
    d_nn = D * (1 - 1e-3)
    a = d_nn * np.sqrt(2)
    idx = np.stack(np.meshgrid(np.arange(n_xz), np.arange(n_layers // 2), np.arange(n_xz),
                               indexing="ij"), -1).reshape(-1, 3)
    pos = ((idx[:, None, :] + FCC_BASIS[None]).reshape(-1, 3) + 0.25) * a
    n = len(pos)
    box = Box((0, -a, 0), (n_xz * a, n_layers * a / 2 + a, n_xz * a))
    layer = np.round((pos[:, 1] - a / 4) / (a / 2)).astype(int)
    frozen = (layer == 0) | (layer == n_layers - 1)
    d = pos[None] - pos[:, None]
    for k in (0, 2):
        d[..., k] -= box.lengths[k] * np.round(d[..., k] / box.lengths[k])
    i, j = np.nonzero(np.triu(np.linalg.norm(d, axis=-1) < 1.01 * d_nn, 1))
    keep = ~(frozen[i] & frozen[j])
    i, j = i[keep], j[keep]
    b = d[i, j]
    force = -(b @ (sigma_c * d_nn / (2 * np.sqrt(2))).T)
    contacts = Contacts(i, j, force, b, pos[i] + 0.5 * b)
    radius = np.full(n, D / 2)
    mass = RHO_S * np.pi / 6 * D**3 * np.ones(n)
    walls = {"bottom_y": pos[layer == 0, 1].mean(), "top_y": pos[layer == n_layers - 1, 1].mean()}
    y_mid = 0.5 * (walls["bottom_y"] + walls["top_y"])
    rng = np.random.default_rng(seed)
    frames = []
    for t in range(n_frames):
        vel = rng.normal(0.0, noise, (n, 3))
        vel[:, 0] += gammadot * (pos[:, 1] - y_mid)
        vel[frozen] = 0.0
        parts = Particles(np.arange(n), np.zeros(n, np.int32), radius, mass, pos, vel,
                          np.zeros((n, 3)), frozen)
        frames.append(Frame(0.1 * t, box, parts, contacts, walls))
    attrs = {"D43": D, "rho_s": RHO_S, "geometry": "plane_shear", "gravity": np.zeros(3)}
    return frames, attrs, sigma_c


def test_one_snapshot_bulk_is_the_series_cg_block_averages():
    """snapshot_bulk (what sampling to a target watches) is, frame by frame, the bulk series
    whose block average gives cg's errors: the same grid, kernel and analysed region."""
    from granmix.rheology.statistics import block_average

    frames, attrs, _ = sheared_fcc_run(gammadot=2.0, noise=0.05, n_frames=16)
    _, summary = coarse_grain_frames(frames, attrs)
    series = [snapshot_bulk(f, attrs) for f in frames]
    for key in ("mu", "phi", "P", "I", "Theta"):
        one = coarse_grain_frames(frames[:1], attrs)[1][key]["value"]
        assert series[0][key] == pytest.approx(one, rel=1e-12), key
        errors = block_average(np.array([s[key] for s in series]))
        assert errors.stderr == pytest.approx(summary[key]["stderr"], rel=1e-9), key


def test_simple_shear_bulk_values_match_the_prescribed_state():
    gammadot, noise = 2.0, 0.05
    frames, attrs, sigma_c = sheared_fcc_run(gammadot=gammadot, noise=noise)
    ds, summary = coarse_grain_frames(frames, attrs)
    assert summary["mode"] == "simple_shear"
    phi = np.pi / (3 * np.sqrt(2)) / (1 - 1e-3) ** 3  # FCC of compressed bonds
    rho = RHO_S * phi
    # kinetic stress: rho * noise^2 on the diagonal (+ rho gammadot^2 c^2 / 12 in xx from the
    # mean-flow variance inside the kernel, 5e-5 Pa here: negligible)
    sigma = sigma_c + rho * noise**2 * np.eye(3)
    p = np.trace(sigma) / 3
    # tolerances: CG of an exact lattice is flat to ~1e-4 (stress, phi); quantities from the
    # noisy velocities (gammadot, I: ~1.5 % sampling error; T, Theta: ~1 %) must lie within
    # 3 of their own block-averaged standard errors (plus 0.5 % for CG smoothing)
    assert summary["P"]["value"] == pytest.approx(p, rel=0.01)
    assert summary["mu"]["value"] == pytest.approx(sigma[0, 1] / p, rel=0.01)
    assert summary["tau_over_P"]["value"] == pytest.approx(sigma[0, 1] / p, rel=0.01)
    assert summary["mu_3d"]["value"] == pytest.approx(sigma[0, 1] / p, rel=0.01)
    assert summary["phi"]["value"] == pytest.approx(phi, rel=0.005)
    expected = {"gammadot": gammadot, "T": noise**2, "I": gammadot * D / np.sqrt(p / RHO_S),
                "Theta": RHO_S * noise**2 / p}
    for key, value in expected.items():
        entry = summary[key]
        assert 0 < entry["stderr"] < 0.05 * value, key
        assert abs(entry["value"] - value) < 3 * entry["stderr"] + 0.005 * value, key
    # errors: the static contact stress does not fluctuate, the velocities do
    assert summary["P"]["stderr"] < 1e-3 * p
    assert 0 < summary["T"]["stderr"] < 0.05 * noise**2
    # the profile of phi is the same as the CG field and the bulk mask excludes the walls
    y = ds["y"].values
    analysed = ds["analysed"].values.astype(bool)
    assert y[analysed].min() >= frames[0].walls["bottom_y"] + 3 * D
    assert y[analysed].max() <= frames[0].walls["top_y"] - 3 * D
    assert ds["mu"].attrs["units"] == "1" and ds["P"].attrs["units"] == "Pa"
    # the analysed grains of the fcc lattice have the crystal's bond order (granmix.cg.order)
    assert summary["q6_bar"]["value"] == pytest.approx(0.5745, abs=1e-3)
    # ... and its imposed linear profile is one line (the velocity noise leaves R^2 ~ 1)
    assert summary["velocity_profile"]["r2"] > 0.99
    assert summary["velocity_profile"]["rate_ratio_upper_lower"] == pytest.approx(1.0, abs=0.1)


def test_velocity_profile_shape_of_lines_kinks_and_bands():
    y = np.linspace(0.0, 0.1, 40)
    line = velocity_profile_shape(y, 3.0 * y - 0.2)
    assert line["r2"] == pytest.approx(1.0) and line["rate_ratio_upper_lower"] == \
        pytest.approx(1.0)
    # a kink at mid-height: slope 1 below, 3 above (the halves' lines are exact)
    kinked = velocity_profile_shape(y, np.where(y < 0.05, y, 0.05 + 3.0 * (y - 0.05)))
    assert kinked["rate_ratio_upper_lower"] == pytest.approx(3.0, rel=1e-9)
    # a band at the top plate of width 1/20 of the gap: far from one line
    band = velocity_profile_shape(y, np.exp((y - 0.1) / 0.005))
    assert band["r2"] < 0.7 and band["rate_ratio_upper_lower"] > 100
    nan = velocity_profile_shape(y[:3], y[:3])
    assert np.isnan(nan["r2"]) and np.isnan(nan["rate_ratio_upper_lower"])


def test_bulk_stderr_follows_the_spread_of_independent_runs():
    # five independent runs: the block-averaged stderr of T predicts the scatter between them
    values, errors = [], []
    for seed in range(5):
        frames, attrs, _ = sheared_fcc_run(n_frames=16, seed=seed, n_layers=20)
        _, summary = coarse_grain_frames(frames, attrs)
        values.append(summary["T"]["value"])
        errors.append(summary["T"]["stderr"])
    # sd of 5 values has ~35 % relative uncertainty: accept a factor 2.5 either way
    ratio = np.std(values, ddof=1) / np.mean(errors)
    assert 0.4 < ratio < 2.5


def test_gravity_and_slope_runs_give_local_values_per_bin():
    frames, attrs, _ = sheared_fcc_run(n_frames=4, noise=0.0)
    attrs_g = dict(attrs, gravity=np.array([0.0, -9.81, 0.0]))
    attrs_s = dict(attrs, gravity=9.81 * np.array([np.sin(1.0), -np.cos(1.0), 0.0]))
    assert infer_mode(attrs_g) == "gravity" and infer_mode(attrs_s) == "slope"
    _, gravity = coarse_grain_frames(frames, attrs_g)
    _, slope = coarse_grain_frames(frames, attrs_s)
    yg, ys = np.array(gravity["local"]["y"]), np.array(slope["local"]["y"])
    mid = 0.5 * (frames[0].walls["bottom_y"] + frames[0].walls["top_y"])
    assert ys.max() <= mid < yg.max()
    assert len(gravity["local"]["mu"]["value"]) == len(yg)
    # the local shear rate of the linear profile is gammadot in every analysed bin (the layers
    # of the lattice leave a ripple in the CG velocity gradient, measured < 0.5 %)
    np.testing.assert_allclose(gravity["local"]["gammadot"]["value"], 2.0, rtol=0.01)


def test_lees_edwards_uses_the_whole_height_and_needs_no_walls():
    frames, attrs, _ = sheared_fcc_run(n_frames=3)
    le = [Frame(f.time, Box(f.box.lo, f.box.hi, (True, True, True)), f.particles, f.contacts)
          for f in frames]
    ds, summary = coarse_grain_frames(le, dict(attrs, geometry="lees_edwards"))
    assert summary["mode"] == "lees_edwards" and ds["analysed"].values.all()
    with pytest.raises(InputError, match="walls"):
        coarse_grain_frames(le, attrs)  # plane shear without wall positions


def test_bad_options_raise_input_errors():
    frames, attrs, _ = sheared_fcc_run(n_frames=2)
    with pytest.raises(InputError, match="geometry"):
        coarse_grain_frames(frames, attrs, geometry="vortex")
    with pytest.raises(InputError, match="wall_exclusion"):
        coarse_grain_frames(frames, attrs, wall_exclusion=20.0)
    with pytest.raises(InputError, match="D43"):
        coarse_grain_frames(frames, {"rho_s": RHO_S})
    with pytest.raises(InputError, match="frames"):
        coarse_grain_frames([], attrs)


def test_run_folder_round_trip(tmp_path):
    from granmix.snapshots import SnapshotWriter

    frames, attrs, _ = sheared_fcc_run(n_frames=6, n_layers=20)
    config = {"analysis": {"cutoff": 2.5, "wall_exclusion": 3.0, "n_bins": 40}}
    with SnapshotWriter(tmp_path / "snapshots.h5", dict(attrs, config=config)) as w:
        for f in frames:
            w.write(f)
    ds, summary = coarse_grain_run(tmp_path)
    assert summary["cutoff_D43"] == 2.5 and summary["n_bins"] == 40  # the run's config
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    for key in MEASURE_KEYS:
        assert set(on_disk[key]) >= {"value", "stderr"}
        assert on_disk[key]["value"] == pytest.approx(summary[key]["value"])
    with xr.open_dataset(tmp_path / "profiles.nc", engine="h5netcdf") as back:
        assert back.attrs["kernel"] == "lucy"
        assert back.attrs["kernel_cutoff"] == pytest.approx(2.5 * D)
        assert back["stress"].attrs["units"] == "Pa"
        np.testing.assert_allclose(back["stress"].values, ds["stress"].values)
        assert back["rho_frames"].shape == (6, 40)
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
