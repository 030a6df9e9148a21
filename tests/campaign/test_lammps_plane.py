"""The LAMMPS backend on the plane-shear cell (frozen bottom plate, rigid servo-driven top plate).

Real runs: 222 grains of 5 mm between two plates of 48 grains each (Lx = Lz = 5 D43, 8 D43 of
bed), P = 2 kPa, I = 0.1, 4 strain units sampled (40 snapshots). The file has the numba
engine's schema and run.json keys (also on 2 MPI ranks, with gravity on a slope), the bottom
plate stays put, the top plate moves as one body at the imposed x velocity, the servo holds the
plate's mean normal stress at P, and the contact forces read back sum to the forces LAMMPS
applied (pair granular's tangential force included).
"""

import numpy as np
import pytest

from granmix.campaign.backends.lammps.compare import pooled, snapshot_schema, summary
from granmix.campaign.backends.lammps.env import lammps_status

OK, WHY = lammps_status()
pytestmark = pytest.mark.skipif(not OK, reason=f"the lammps extra is absent: {WHY}")

from granmix.campaign.cells.plane import APPROACH_SPEED_FACTOR, SHEAR_DAMPING_FRACTION  # noqa: E402
from granmix.campaign.run.experiment import run_experiment  # noqa: E402
from granmix.config.run import RunConfig  # noqa: E402
from granmix.snapshots import open_snapshots  # noqa: E402

P = 2000.0


def _config(seed: int = 3, window: float = 4.0, gravity: str = "none", size: float = 5.0,
            bed: float = 8.0) -> RunConfig:
    return RunConfig.model_validate({
        "seed": seed,
        "cell": {"kind": "plane_shear", "length_x": size, "length_z": size, "bed_height": bed,
                 "gravity": gravity},
        "state": {"pressure": P, "inertial_number": 0.1},
        "protocol": {"compaction_time": 5.0, "ramp_strain": 0.1, "steady_window_strain": 0.5,
                     "steady_rel_tol": 0.2, "max_transient_strain": 1.0},
        "sampling": {"interval_strain": 0.1, "window_strain": window},
        # What LAMMPS honours (fix nve/sphere, rotated springs); the numba engine runs the same.
        "engine": {"integrator": "velocity_verlet", "contact": {"history": "projected"}},
    })


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """{engine: (run.json, folder)} for the same config."""
    from granmix.campaign.backends.lammps import run_lammps_experiment

    root = tmp_path_factory.mktemp("plane")
    cfg = _config()
    native = run_experiment(cfg, root / "numba", threads=1, quiet=True)
    lammps = run_lammps_experiment(cfg, root / "lammps")
    return {"numba": (native, root / "numba"), "lammps": (lammps, root / "lammps")}


def test_same_schema_and_run_json_keys(runs):
    native, native_out = runs["numba"]
    info, out = runs["lammps"]
    assert set(native) == set(info)
    assert info["geometry"] == "plane_shear" and info["engine"]["backend"] == "lammps"
    assert info["n_wall_particles"] == native["n_wall_particles"] > 0
    assert snapshot_schema(out / "snapshots.h5") == snapshot_schema(native_out / "snapshots.h5")
    with open_snapshots(out / "snapshots.h5") as snaps, \
            open_snapshots(native_out / "snapshots.h5") as ref:
        assert len(snaps) == info["n_snapshots"]
        assert dict(snaps.attrs).keys() == dict(ref.attrs).keys()
        f, g = snaps[0], ref[0]
        assert set(f.walls) == set(g.walls)
        assert np.array_equal(f.particles.frozen, g.particles.frozen)  # same ids, same plates
        assert f.box.periodic == g.box.periodic == (True, False, True)
    assert np.isfinite(summary(out)["mu"]["value"])  # granmix cg reads it unchanged


def _plates(out):
    """Per snapshot: time, plate grains' positions (bottom, top), top velocity, top_y."""
    rows = []
    with open_snapshots(out / "snapshots.h5") as snaps:
        for f in snaps:
            p = f.particles
            bottom = p.frozen & (p.position[:, 1] < 0.5 * (f.walls["bottom_y"] + f.walls["top_y"]))
            top = p.frozen & ~bottom
            rows.append({"t": f.time, "lx": f.box.lengths[0], "bottom": p.position[bottom],
                         "top": p.position[top], "top_v": p.velocity[top],
                         "bottom_v": p.velocity[bottom], "wall_v": f.walls["top_velocity"],
                         "top_y": f.walls["top_y"], "bottom_y": f.walls["bottom_y"]})
    return rows


def test_bottom_plate_is_frozen_and_top_plate_moves_at_v(runs):
    info, out = runs["lammps"]
    V = info["top_speed"]
    rows = _plates(out)
    first = rows[0]
    for r in rows[1:]:
        assert np.array_equal(r["bottom"], first["bottom"])  # not one bit moved
        assert not np.any(r["bottom_v"])
        assert r["bottom_y"] == first["bottom_y"]
        # The top plate: one rigid body, x velocity V, no z motion.
        np.testing.assert_allclose(r["top_v"][:, 0], V, rtol=1e-12)
        np.testing.assert_allclose(r["top_v"][:, 2], 0.0, atol=1e-12 * V)
        assert np.ptp(r["top_v"][:, 1]) < 1e-12 * V
        assert r["wall_v"][0] == pytest.approx(V, rel=1e-12)
        shift = r["top"] - first["top"]
        dx = (V * (r["t"] - first["t"])) % r["lx"]
        wrapped = (shift[:, 0] - dx + 0.5 * r["lx"]) % r["lx"] - 0.5 * r["lx"]
        assert np.abs(wrapped).max() < 1e-9 * r["lx"]  # x: V t (folded into the box)
        assert np.ptp(shift[:, 1]) < 1e-12 and np.abs(shift[:, 2]).max() < 1e-12  # rigid


def test_servo_holds_the_mean_plate_stress_at_p(runs):
    info, out = runs["lammps"]
    stress = np.array([c["normal_stress"] for c in info["chunk_stresses"]])
    assert len(stress) >= 30
    assert info["plate_normal_stress"] == pytest.approx(stress.mean())
    # The servo law M dv/dt = F - P A - c v averaged over the window: <F>/(P A) - 1 =
    # c <v_y>/(P A) + M dv/(T P A), with c = P A / (10 v_c) in shear: the gap's drift over the
    # window is the only bias (the inertial term is ~1e-5 here). Around it the chunk means
    # (0.1 strain each, longer than the plate-force correlation time) scatter: 3 standard errors.
    rows = _plates(out)
    v_c = APPROACH_SPEED_FACTOR * np.sqrt(P / info["rho_s"])
    drift = (rows[-1]["top_y"] - rows[0]["top_y"]) / (rows[-1]["t"] - rows[0]["t"])
    bias = SHEAR_DAMPING_FRACTION * drift / v_c
    sem = stress.std(ddof=1) / np.sqrt(len(stress))
    assert abs(stress.mean() / P - 1.0 - bias) < 3.0 * sem / P, (stress.mean(), sem, bias)
    assert sem < 0.1 * P  # not vacuous


def test_two_mpi_ranks_on_a_slope_write_the_native_schema(runs, tmp_path):
    from granmix.campaign.backends.lammps import run_lammps_experiment

    info = run_lammps_experiment(_config(window=0.3, gravity="slope"), tmp_path / "mpi2", mpi=2)
    assert info["engine"]["mpi_ranks"] == 2
    native, native_out = runs["numba"]
    assert set(native) == set(info)
    assert snapshot_schema(tmp_path / "mpi2" / "snapshots.h5") == \
        snapshot_schema(native_out / "snapshots.h5")
    with open_snapshots(tmp_path / "mpi2" / "snapshots.h5") as snaps:
        assert snaps.attrs["gravity"][0] > 0  # tilted towards +x
        for f in snaps:
            c = f.contacts
            pairs = {tuple(sorted(x)) for x in zip(c.i.tolist(), c.j.tolist(), strict=True)}
            assert len(pairs) == len(c) > 0.1 * len(f.particles)  # each contact once
            assert not np.any(f.particles.frozen[c.i] & f.particles.frozen[c.j])


def test_contact_forces_read_back_sum_to_the_applied_forces(tmp_path):
    """pair granular's pair/local (normal + tangential on i) against LAMMPS' own f, plates
    included, in the compacted cell (Z about 3)."""
    from granmix.campaign.backends.lammps.env import preload_mpi
    from granmix.campaign.backends.lammps.run import _plane_job, _plane_reader
    from granmix.campaign.cells.plane import build_cell

    preload_mpi()
    import lammps

    cfg = _config()
    cell = build_cell(cfg, threads=1)
    (tmp_path / "job").mkdir()
    job = _plane_job(cfg, cell, tmp_path / "job")
    lmp = lammps.lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    try:
        lmp.commands_list(job["commands"])
        lmp.command("run 80000")  # the plate comes down at v_c and compacts the bed
        lmp.command(f"write_dump all custom {tmp_path}/f.txt id fx fy fz modify sort id "
                    "format float %.17g")
        lmp.command(f"write_dump all custom {tmp_path}/atoms.txt id type radius mass x y z vx vy "
                    "vz omegax omegay omegaz modify sort id format float %.17g")
        lmp.command(f"write_dump all local {tmp_path}/pairs.txt c_granmix_pp[1] c_granmix_pp[2]"
                    " c_granmix_pl[*] modify format float %.17g")
    finally:
        lmp.close()
    meta = {"time": 0.0, "top_force": [0.0] * 3, "bottom_force": [0.0] * 3}
    frame = _plane_reader(cell)(tmp_path / "atoms.txt", tmp_path / "pairs.txt", meta)
    c, p = frame.contacts, frame.particles
    assert len(c) > len(p) // 2  # the bed has come down onto the bottom plate
    net = np.zeros((len(p), 3))
    np.add.at(net, c.i, c.force)
    np.subtract.at(net, c.j, c.force)
    applied = np.loadtxt(tmp_path / "f.txt", skiprows=9)[:, 1:4]
    free = ~p.frozen  # the plates' f is zeroed (freeze) or loaded (addforce, viscous)
    scale = np.abs(applied[free]).max()
    # End-of-step dashpot (dumps.py): a few % of the force scale.
    assert np.abs(net[free] - applied[free]).max() < 0.05 * scale


@pytest.fixture(scope="module")
def agreement(tmp_path_factory):
    """Monodisperse, I = 0.1, Lx = Lz = 6 D43, 12 D43 of bed, 2 seeds x 6 strain units:
    {engine: [summary per seed]}."""
    from granmix.campaign.backends.lammps import run_lammps_experiment

    root = tmp_path_factory.mktemp("agree")
    result = {"numba": [], "lammps": []}
    for seed in (4, 5):
        cfg = _config(seed, window=6.0, size=6.0, bed=12.0)
        run_experiment(cfg, root / f"n{seed}", threads=1, quiet=True)
        result["numba"].append(summary(root / f"n{seed}"))
        run_lammps_experiment(cfg, root / f"l{seed}")
        result["lammps"].append(summary(root / f"l{seed}"))
    return result


@pytest.mark.slow
@pytest.mark.parametrize("key", ["mu", "phi"])
def test_bulk_mu_and_phi_agree_between_engines_in_the_wall_cell(key, agreement):
    a, sa = pooled(agreement["numba"], key)
    b, sb = pooled(agreement["lammps"], key)
    # As the Lees-Edwards test (test_lammps_backend.py): 3 combined standard errors.
    assert abs(a - b) < 3.0 * np.hypot(sa, sb), (key, a, sa, b, sb)
    assert sa < 0.05 * abs(a) and sb < 0.05 * abs(b)


CLI_CONFIG = """
seed = 3
[cell]
kind = "plane_shear"
length_x = 5.0
length_z = 5.0
bed_height = 8.0
gravity = "vertical"
[state]
pressure = 2000.0
inertial_number = 0.1
[protocol]
compaction_time = 5.0
ramp_strain = 0.1
steady_window_strain = 0.5
steady_rel_tol = 0.2
max_transient_strain = 1.0
[sampling]
interval_strain = 0.1
window_strain = 0.3
[engine]
backend = "lammps"
integrator = "velocity_verlet"
[engine.contact]
history = "projected"
"""


def test_granmix_run_mpi_2_then_cg(tmp_path):
    """``granmix run c.toml --mpi 2`` then ``granmix cg`` on a plane-shear config."""
    import json
    import subprocess
    import sys

    from granmix.config.run import load_run_config

    (tmp_path / "c.toml").write_text(CLI_CONFIG)
    assert load_run_config(tmp_path / "c.toml").cell.kind == "plane_shear"
    cli = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
           "sys.exit(main(sys.argv[1:]))"]
    out = tmp_path / "r"
    for args in (["run", str(tmp_path / "c.toml"), "--out", str(out), "--mpi", "2", "--quiet"],
                 ["cg", str(out)]):
        r = subprocess.run([*cli, *args], capture_output=True, text=True, timeout=900)
        assert r.returncode == 0, r.stderr[-3000:]
    info = json.loads((out / "run.json").read_text())
    assert info["engine"]["mpi_ranks"] == 2 and info["geometry"] == "plane_shear"
    assert (out / "summary.json").exists()
