"""The LAMMPS backend against the numba engine on the same monodisperse Lees-Edwards state point.

Real runs (138 grains, I = 0.1, P = 2 kPa, 3 strain units sampled per run, 2 seeds per engine):
bulk mu and phi agree within 3 combined standard errors; the box holds P; a 2-rank MPI run
writes the numba engine's snapshot schema and run.json keys; the contact forces read back from
LAMMPS' pair/local sum to the forces LAMMPS applied.
"""

import numpy as np
import pytest

from granmix.campaign.backends.lammps.compare import pooled, snapshot_schema, summary
from granmix.campaign.backends.lammps.env import lammps_status

OK, WHY = lammps_status()
pytestmark = pytest.mark.skipif(not OK, reason=f"the lammps extra is absent: {WHY}")

from granmix.campaign.run.experiment import run_experiment  # noqa: E402
from granmix.config.run import RunConfig  # noqa: E402
from granmix.snapshots import open_snapshots  # noqa: E402

P = 2000.0
SEEDS = (4, 5)


def _config(seed: int, window: float = 3.0) -> RunConfig:
    return RunConfig.model_validate({
        "seed": seed,
        "cell": {"kind": "lees_edwards", "length_x": 5.0, "length_z": 5.0, "bed_height": 5.0},
        "state": {"pressure": P, "inertial_number": 0.1},
        "protocol": {"compaction_time": 10.0, "ramp_strain": 0.1, "steady_window_strain": 0.5,
                     "steady_rel_tol": 0.2, "max_transient_strain": 1.0},
        "sampling": {"interval_strain": 0.1, "window_strain": window},
        # What LAMMPS honours (fix nve/sphere, rotated springs); the numba engine runs the same.
        "engine": {"integrator": "velocity_verlet", "contact": {"history": "projected"}},
    })


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """{engine: [(run.json, summary.json, folder) per seed]}."""
    from granmix.campaign.backends.lammps import run_lammps_experiment

    root = tmp_path_factory.mktemp("engines")
    result = {"numba": [], "lammps": []}
    for seed in SEEDS:
        out = root / f"numba_{seed}"
        info = run_experiment(_config(seed), out, threads=1, quiet=True)
        result["numba"].append((info, summary(out), out))
        out = root / f"lammps_{seed}"
        info = run_lammps_experiment(_config(seed), out)
        result["lammps"].append((info, summary(out), out))
    return result


@pytest.mark.parametrize("key", ["mu", "phi"])
def test_bulk_mu_and_phi_agree_between_engines(runs, key):
    a, sa = pooled([s for _, s, _ in runs["numba"]], key)
    b, sb = pooled([s for _, s, _ in runs["lammps"]], key)
    # 3 combined standard errors: a two-sided 0.3 % false alarm for independent runs. The
    # engines run the same integrator and spring rule and differ only by the contact point
    # (script.py), an O(delta_n/d) effect far below these errors. A wrong damping or friction
    # translation moves phi by > 0.01 and mu by > 0.05 at I = 0.1.
    assert abs(a - b) < 3.0 * np.hypot(sa, sb), (key, a, sa, b, sb)
    assert sa < 0.05 * abs(a) and sb < 0.05 * abs(b)  # the comparison is not vacuous


def test_lammps_box_holds_the_pressure(runs):
    for info, _, out in runs["lammps"]:
        # The servo's own measure, the mean over the sampling window: within 2 %.
        assert abs(info["box_normal_stress"] / P - 1.0) < 0.02, info["box_normal_stress"]
        # Independently, sigma_yy from the snapshots (kinetic + contact, compression positive):
        values = []
        with open_snapshots(out / "snapshots.h5") as snaps:
            for f in snaps:
                p, c = f.particles, f.contacts
                kinetic = np.sum(p.mass * p.velocity[:, 1] ** 2)
                contact = -np.sum(c.force[:, 1] * c.branch[:, 1])
                values.append((kinetic + contact) / f.box.volume)
        values = np.array(values)
        sem = values.std(ddof=1) / np.sqrt(len(values))
        # 3 standard errors of the snapshot mean, + 2 % for the end-of-step force (dumps.py).
        assert abs(values.mean() - P) < 3.0 * sem + 0.02 * P, (values.mean(), sem)


def test_two_mpi_ranks_write_the_native_schema(runs, tmp_path):
    from granmix.campaign.backends.lammps import run_lammps_experiment

    out = tmp_path / "mpi2"
    info = run_lammps_experiment(_config(SEEDS[0], window=0.3), out, mpi=2)
    assert info["engine"]["mpi_ranks"] == 2
    native_info, _, native_out = runs["numba"][0]
    assert set(native_info) == set(info)
    assert snapshot_schema(out / "snapshots.h5") == snapshot_schema(native_out / "snapshots.h5")
    with open_snapshots(out / "snapshots.h5") as snaps:
        assert len(snaps) == info["n_snapshots"]
        for f in snaps:
            p, c = f.particles, f.contacts
            assert np.array_equal(p.id, np.arange(len(p)))
            # Each contact once (no pair from both ranks), and touching.
            pairs = {tuple(sorted(x)) for x in zip(c.i.tolist(), c.j.tolist(), strict=True)}
            assert len(pairs) == len(c) > 0.5 * len(p)  # Z > 1 in this dense flow
            # The IDs LAMMPS paired are neighbours under the Lees-Edwards image (branch from
            # the folded positions): touching within one step's motion (|v| dt < 1e-3 d).
            dist = np.linalg.norm(c.branch, axis=1)
            assert np.all(dist < (p.radius[c.i] + p.radius[c.j]) * (1 + 1e-3))
    result = summary(out)  # granmix's coarse graining reads it unchanged
    assert np.isfinite(result["mu"]["value"])


def test_pair_local_forces_sum_to_the_forces_lammps_applied(tmp_path):
    """Sign and completeness of the contact forces read back (normal + tangential on i)."""
    from granmix.campaign.backends.lammps.dumps import read_snapshot
    from granmix.campaign.backends.lammps.env import preload_mpi
    from granmix.campaign.backends.lammps.run import _job
    from granmix.campaign.cells.lees_edwards import build_bulk_cell

    preload_mpi()
    import lammps

    cfg = _config(3)
    cell = build_bulk_cell(cfg, threads=1)
    (tmp_path / "job").mkdir()
    job = _job(cfg, cell, tmp_path / "job")
    lmp = lammps.lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    try:
        lmp.commands_list(job["commands"])
        # Squeeze the loose box into a dense sheared packing, then read forces and contacts.
        lmp.command("fix squeeze all deform 1 y scale 0.5 xy erate 20.0 remap v flip yes")
        lmp.command("run 4000")
        lmp.command(f"write_dump all custom {tmp_path}/f.txt id fx fy fz modify sort id "
                    "format float %.17g")
        lmp.command(f"write_dump all custom {tmp_path}/atoms.txt id type radius mass x y z vx vy "
                    "vz omegax omegay omegaz modify sort id format float %.17g")
        lmp.command(f"write_dump all local {tmp_path}/pairs.txt c_granmix_pp[1] c_granmix_pp[2]"
                    " c_granmix_pl[*] modify format float %.17g")
        lo, hi, xy, *_ = lmp.extract_box()
    finally:
        lmp.close()
    frame = read_snapshot(tmp_path / "atoms.txt", tmp_path / "pairs.txt",
                          {"time": 0.0, "lo": lo, "hi": hi, "xy": xy, "shear_velocity": 0.0})
    c = frame.contacts
    assert len(c) > len(frame.particles)  # a dense packing
    net = np.zeros((len(frame.particles), 3))
    np.add.at(net, c.i, c.force)
    np.subtract.at(net, c.j, c.force)
    applied = np.loadtxt(tmp_path / "f.txt", skiprows=9)[:, 1:4]
    # The dashpot is re-evaluated with end-of-step velocities (dumps.py): a few % of the force
    # scale; a wrong tangential sign would give errors of the order of the tangential force.
    scale = np.abs(applied).max()
    assert np.abs(net - applied).max() < 0.05 * scale
