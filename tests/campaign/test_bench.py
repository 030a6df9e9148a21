"""The shear-LE benchmark's problem, states, contact count and runner (behaviour, not speed)."""

from __future__ import annotations

import io
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from granmix.campaign.bench import (
    ShearLE,
    array_bytes,
    compressed,
    contact_number,
    load_state,
    make_simulation,
    random_state,
    results_table,
    run_bench,
)
from granmix.core import InputError
from granmix.setup.lammps_data import (
    LammpsData,
    from_frame,
    read_lammps_data,
    write_lammps_data,
)

REPO = Path(__file__).resolve().parents[2]


def test_problem_parameters_return_the_restitution_and_rate_asked():
    p = ShearLE()
    # a linear spring-dashpot of these k_n, eta_n and m* returns e after one contact time:
    # v_out / v_in = exp(-eta_n / (2 m*) t_c) (damped half-oscillation)
    assert math.exp(-p.eta_n / (2 * p.effective_mass) * p.contact_time) == pytest.approx(
        p.restitution, rel=1e-12)
    assert p.dt == pytest.approx(p.contact_time / 50, rel=1e-15)
    # I recovered from gammadot: I = gammadot d / sqrt(P / rho)
    assert p.shear_rate * p.diameter / math.sqrt(p.pressure / p.density) == pytest.approx(
        p.inertial_number, rel=1e-15)
    assert p.steps_per_strain * p.dt * p.shear_rate == pytest.approx(1.0, rel=1e-15)
    assert p.k_t == pytest.approx(2.0 / 7.0 * p.k_n) and p.eta_t == pytest.approx(p.eta_n / 2)


def _cubic_lattice(per_side: int, spacing: float, offset: float, tilted: bool):
    g = (np.arange(per_side) + 0.5) * spacing
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    length = per_side * spacing
    if tilted:  # the same grains as LAMMPS stores them: inside the tilted box (x + Lx images)
        left = pos[:, 0] < (offset % length) * pos[:, 1] / length
        pos[left, 0] += length
    return pos, np.full(3, length)


@pytest.mark.parametrize("tilted", [False, True])
def test_contact_number_of_a_sheared_cubic_lattice(tilted):
    # touching simple-cubic lattice (spacing 0.99 d): Z = 6 when the Lees-Edwards offset is a
    # whole number of spacings; half a spacing breaks the one bond per column that crosses the
    # sheared y boundary, Z = 6 - 2 / n_layers
    n, d, a = 6, 1.0, 0.99
    r = np.full(n**3, d / 2)
    for offset, expected in ((2 * a, 6.0), (0.5 * a, 6.0 - 2.0 / n)):
        pos, length = _cubic_lattice(n, a, offset, tilted)
        z = contact_number(pos, r, np.zeros(3), length, offset)
        assert z == pytest.approx(expected, abs=1e-12)


def test_random_state_has_no_overlap_and_the_shear_profile():
    p = ShearLE()
    s = random_state(300, p, seed=3)
    assert len(s) == 300 and s.volume_fraction == pytest.approx(p.phi, rel=1e-12)
    # no grain overlaps another by more than the requested 1e-3 d (periodic distances)
    from scipy.spatial import cKDTree

    d = p.diameter
    pairs = cKDTree(s.position, boxsize=s.lengths).query_pairs(d, output_type="ndarray")
    delta = s.position[pairs[:, 0]] - s.position[pairs[:, 1]]
    delta -= np.round(delta / s.lengths) * s.lengths
    assert np.linalg.norm(delta, axis=1).min() > (1 - 1e-3) * d
    np.testing.assert_allclose(np.polyfit(s.position[:, 1], s.velocity[:, 0], 1)[0],
                               p.shear_rate, rtol=1e-12)


def test_random_state_of_two_sizes_relaxes_each_pair_to_its_own_contact_distance():
    p = ShearLE()
    d = np.repeat([2e-3, 5e-3], [240, 16])
    s = random_state(len(d), p, seed=7, diameter=d)
    assert s.volume_fraction == pytest.approx(p.phi, rel=1e-12)
    np.testing.assert_array_equal(s.types, np.repeat([1, 2], [240, 16]))
    assert s.n_types == 2
    # every pair is apart by at least (r_i + r_j) - 1e-3 d_min, small-large pairs included
    from scipy.spatial import cKDTree

    pairs = cKDTree(s.position, boxsize=s.lengths).query_pairs(d.max(), output_type="ndarray")
    delta = s.position[pairs[:, 0]] - s.position[pairs[:, 1]]
    delta -= np.round(delta / s.lengths) * s.lengths
    gap = np.linalg.norm(delta, axis=1) - 0.5 * (d[pairs[:, 0]] + d[pairs[:, 1]])
    assert gap.min() > -1e-3 * d.min()
    with pytest.raises(InputError, match="bench.diameter"):
        random_state(3, p, diameter=[1e-3, 2e-3])


def test_compression_reaches_phi_and_keeps_the_strain():
    s = random_state(200, seed=4)
    s = LammpsData(**{**s.__dict__, "tilt": np.array([0.3 * s.lengths[0], 0.0, 0.0])})
    c = compressed(s, 0.6)
    assert c.volume_fraction == pytest.approx(0.6, rel=1e-12)
    assert c.tilt[0] / c.lengths[1] == pytest.approx(s.tilt[0] / s.lengths[1], rel=1e-12)
    with pytest.raises(InputError):
        compressed(s, 0.8)


def test_load_state_rejects_other_sizes_and_missing_files(tmp_path):
    with pytest.raises(InputError, match="4000 or 32000"):
        load_state(123)
    with pytest.raises(InputError, match="GRANMIX_SHARED"):
        load_state(4000, path=tmp_path / "absent.data")


def test_array_bytes_counts_views_once():
    a = np.zeros(1000)

    class Holder:
        pass

    h = Holder()
    h.a, h.view, h.more = a, a[10:20], {"b": np.ones(10, np.int32), "c": [a]}
    assert array_bytes(h) == a.nbytes + 40


@pytest.fixture(scope="module")
def tiny_state():
    return random_state(250, seed=5)


def test_engine_state_round_trips_through_a_data_file(tmp_path, tiny_state):
    sim = make_simulation(tiny_state)
    sim.run(50)
    data = from_frame(sim.frame())
    assert abs(data.tilt[0]) <= 0.5 * data.lengths[0]  # LAMMPS' limit on the tilt
    path = tmp_path / "s.data"
    write_lammps_data(path, data)
    back = make_simulation(read_lammps_data(path))
    f0, f1 = sim.frame(), back.frame()
    np.testing.assert_array_equal(f0.particles.position, f1.particles.position)
    np.testing.assert_array_equal(f0.particles.velocity, f1.particles.velocity)
    assert back.boundary.xy_offset == pytest.approx(sim.boundary.xy_offset, abs=1e-15)
    # two independent counts of Z (engine's list, KDTree) agree
    assert back.mean_contact_number() == pytest.approx(
        contact_number(back.x, back.radius, back.boundary.lo, back.boundary.hi,
                       back.boundary.xy_offset), abs=1e-12)


def test_run_bench_reports_rates_z_and_memory(tmp_path, tiny_state):
    from rich.console import Console

    write_lammps_data(tmp_path / "shear-le-500.data", tiny_state)  # a cached 'case 500'
    out = run_bench(("500",), (1,), steps=20, repeats=2, warmup=5, cache_dir=tmp_path)
    (res,) = out["results"]
    assert res["n"] == 250 and res["threads"] == 1 and len(res["wall_s"]) == 2
    assert res["rate"] == pytest.approx(250 * 20 / min(res["wall_s"]))
    assert res["Z"] == pytest.approx(res["Z_engine"], abs=1e-12)
    assert 0 < res["bytes_per_particle"] < 1e5
    # the kernel split came back (it returns {} if the engine's internals changed), and the
    # force kernel alone costs more than the integrator alone (a few hundred pairs vs 250 rows)
    assert res["forces_s_per_step"] > res["integrate_s_per_step"] > 0
    assert 0 < res["forces_fraction"] <= 1
    assert out["machine"]["cores"] >= 1 and out["problem"]["k_n"] == ShearLE().k_n
    text = io.StringIO()
    Console(file=text, width=200).print(results_table(out["results"]))
    assert "granmix" in text.getvalue()
    with pytest.raises(InputError):
        run_bench(("500",), (0,), cache_dir=tmp_path)


def _lammps_env():
    sys.path.insert(0, str(REPO / "benchmarks"))
    try:
        import _lammps_env
    except ImportError as exc:  # benchmarks/ not in this checkout
        pytest.skip(f"benchmarks/_lammps_env.py not importable: {exc}")
    ok, why = _lammps_env.lammps_status()
    if not ok:
        pytest.skip(why)


def test_lammps_and_granmix_read_the_same_contacts():
    """The tilted LAMMPS box and granmix's Lees-Edwards box are the same geometry: at step 0
    LAMMPS' compute contact/atom, granmix's list and the KDTree count give the same Z."""
    _lammps_env()
    from _lammps_shear import base_commands, run_job

    path = REPO / "benchmarks" / "data" / "shear-le-500.data"
    p = ShearLE()
    res = run_job(base_commands(p, path, skin=0.1 * p.diameter), [{"label": "0", "steps": 0}])
    data = read_lammps_data(path)
    sim = make_simulation(data)
    z = contact_number(data.position, data.radius, data.lo, data.hi, data.tilt[0])
    assert z > 1.0  # a sheared dense state: many contacts, also across the sheared boundary
    assert res["runs"][0]["Z"] == pytest.approx(z, abs=1e-12)
    assert sim.mean_contact_number() == pytest.approx(z, abs=1e-12)


def test_core_to_core_latency_bounce_completes_or_says_why():
    """Two threads alternate 2 x rounds writes of one cache line: the probe returns a latency
    only if every hand-over happened (a lost write would stall one side until MAX_SPINS and
    give None); one thread cannot bounce and says so with None. The caller's thread count is
    left as it was."""
    import os

    import numba

    from granmix.campaign.bench.latency import one_way_latency_ns

    numba.set_num_threads(1)
    try:
        ns = one_way_latency_ns(rounds=2000, repeats=2)
        assert numba.get_num_threads() == 1
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    if numba.config.NUMBA_NUM_THREADS < 2 or (os.cpu_count() or 1) < 2:
        assert ns is None or ns > 0
    else:
        # a hand-over between two cores takes tens to hundreds of ns (30-240 measured on a
        # cloud VM); 1 ms would mean the two threads took turns on one core
        assert ns is not None and 1.0 < ns < 1e6
