"""Sweep configs: points, names carrying a config hash, validation of every point up front."""

import json

import numpy as np
import pytest

from granmix.config.mixture import ConfigFileError
from granmix.config.sweep import SweepConfig


def test_log_range_and_names():
    s = SweepConfig.from_dict({"sweep": {"log_range": {"start": 0.01, "stop": 0.5, "num": 5}},
                               "state": {"pressure": 2000.0}})
    jobs = s.run_configs()
    got = [c.state.inertial_number for _, c in jobs]
    np.testing.assert_allclose(got, np.geomspace(0.01, 0.5, 5))
    names = [n for n, _ in jobs]
    assert len(set(names)) == 5 and names[0].startswith("I0.01_")


def _names(values, **base):
    return [n for n, _ in SweepConfig.from_dict({"sweep": {"inertial_numbers": values},
                                                  "state": {}, **base}).run_configs()]


def test_a_job_is_named_by_its_point_and_config_not_its_position():
    three = _names([0.1, 0.2, 0.3])
    # reordered, one inserted in front: the old points keep their names (their folders)
    assert _names([0.3, 0.05, 0.1, 0.2]) == [three[2], _names([0.05])[0], three[0], three[1]]
    # the checkpoint cadence is not part of what a job computes: same names
    assert _names([0.1, 0.2, 0.3], checkpoint={"every_steps": 777}) == three
    # the physics is: new names
    assert set(_names([0.1, 0.2, 0.3], seed=99)).isdisjoint(three)


def test_a_state_point_given_twice_is_refused_by_name():
    with pytest.raises(ConfigFileError) as info:
        SweepConfig.from_dict({"sweep": {"inertial_numbers": [0.1, 0.2, 0.1]}})
    assert str(info.value).count("\n") == 0
    assert "sweep.inertial_numbers: 0.1 appears twice" in str(info.value)


def test_a_sweep_config_without_its_sweep_table_says_so():
    with pytest.raises(ConfigFileError) as info:
        SweepConfig.from_dict({"state": {"inertial_number": 0.1}}, "c.toml")
    assert str(info.value).startswith("c.toml: sweep: missing [sweep] table")


def test_names_change_when_the_physics_changes():
    a = SweepConfig.from_dict({"sweep": {"inertial_numbers": [0.1]}, "state": {}})
    b = SweepConfig.from_dict({"sweep": {"inertial_numbers": [0.1]},
                               "state": {"pressure": 1000.0}})
    assert a.run_configs()[0][0] != b.run_configs()[0][0]
    assert a.run_configs()[0][0] == a.run_configs()[0][0]


def test_speeds_override_a_drive_in_the_base_state():
    s = SweepConfig.from_dict({"sweep": {"top_speeds": [0.1, 1.0]},
                               "state": {"inertial_number": 0.3}})
    assert [c.state.top_speed for _, c in s.run_configs()] == [0.1, 1.0]
    assert all(c.state.inertial_number is None for _, c in s.run_configs())


def test_window_strains_set_each_points_window_and_only_its_job_name_changes():
    base = {"sweep": {"inertial_numbers": [0.01, 0.5]}, "sampling": {"window_strain": 3.0}}
    plain = SweepConfig.from_dict(base).run_configs()
    longer = SweepConfig.from_dict(
        {**base, "sweep": {**base["sweep"], "window_strains": [3.0, 12.0]}}).run_configs()
    assert [c.sampling.window_strain for _, c in longer] == [3.0, 12.0]
    assert longer[0][0] == plain[0][0] and longer[1][0] != plain[1][0]


def test_replicas_run_each_point_from_further_seeds_and_keep_the_first_realisations_name():
    base = {"sweep": {"inertial_numbers": [0.01, 0.5]}, "seed": 4}
    plain = SweepConfig.from_dict(base).run_configs()
    twice = SweepConfig.from_dict({**base, "sweep": {**base["sweep"], "replicas": [1, 3]}})
    jobs = twice.run_configs()
    assert [(c.state.inertial_number, c.seed) for _, c in jobs] == [
        (0.01, 4), (0.5, 4), (0.5, 5), (0.5, 6)]
    assert [n for n, _ in jobs[:2]] == [n for n, _ in plain]  # committed jobs keep their names
    assert [n.split("_")[1] for n, _ in jobs[2:]] == ["s5", "s6"] and len({n for n, _ in jobs}) == 4
    everywhere = SweepConfig.from_dict({**base, "sweep": {**base["sweep"], "replicas": 2}})
    assert [c.seed for _, c in everywhere.run_configs()] == [4, 5, 4, 5]


@pytest.mark.parametrize("data, needle", [
    ({"sweep": {"top_speeds": [-1.0]}}, "sweep."),
    ({"sweep": {"inertial_numbers": [0.1, 0.2], "replicas": [2]}},
     "sweep.replicas: 1 values for 2 state points"),
    ({"sweep": {"inertial_numbers": [0.1], "replicas": 0}}, "sweep.replicas: "),
    ({"sweep": {"inertial_numbers": [0.1], "replicas": [1.5]}}, "sweep.replicas: "),
    ({"sweep": {"inertial_numbers": [0.1, 0.2], "replicas": 2, "chain": True}},
     "sweep.replicas: must be 1 in a chained sweep"),
    ({"sweep": {"inertial_numbers": [0.1, 0.2], "chain": True, "chains": 3}},
     "sweep.chains: 3 chains for 2 state points: give at most 2"),
    ({"sweep": {"inertial_numbers": [0.1, 0.2], "chains": 2}},
     "sweep.chains: 2 without chain = true"),
    ({"sweep": {"inertial_numbers": [0.1, 0.2], "chain": True, "chains": 0}}, "sweep.chains: "),
    ({"sweep": {"inertial_numbers": [0.1, 0.2], "window_strains": [1.0]}},
     "sweep.window_strains: 1 values for 2 state points"),
    ({"sweep": {"inertial_numbers": [0.1], "window_strains": [0.0]}}, "window_strains"),
    ({"sweep": {"inertial_numbers": [0.1], "window_strains": [1.0]},
      "sampling": {"window_time": 1.0}}, "window_strain or window_time"),
    ({"sweep": {"inertial_numbers": [0.1], "top_speeds": [1.0]}}, "exactly one"),
    ({"sweep": {"inertial_numbers": [0.1]}, "cell": {"bed_height": 1.0}}, "cell.bed_height"),
])
def test_bad_sweeps_are_refused_before_running(data, needle):
    with pytest.raises(ConfigFileError) as info:
        SweepConfig.from_dict(data)
    assert needle in str(info.value)


def test_a_chained_sweep_runs_from_the_highest_point_down_and_names_its_starts():
    base = {"sweep": {"inertial_numbers": [0.01, 0.1, 0.03], "chain": True}, "state": {}}
    chained = SweepConfig.from_dict(base)
    names = [n for n, _ in chained.run_configs()]  # still in the sweep's order
    assert [n.split("_")[0] for n in names] == ["I0.01", "I0.1", "I0.03"]
    assert chained.chain_starts() == {names[1]: None, names[2]: names[1], names[0]: names[2]}
    # a chained job computes something else than an independent one: its own folder
    assert set(names).isdisjoint(_names([0.01, 0.1, 0.03]))
    # a new first point changes every start below it, so every job down the chain
    longer = SweepConfig.from_dict({**base, "sweep": {"inertial_numbers": [0.01, 0.1, 0.03, 0.3],
                                                      "chain": True}})
    assert set(n for n, _ in longer.run_configs()).isdisjoint(names)
    assert SweepConfig.from_dict({**base, "sweep": {"inertial_numbers": [0.1]}}) \
        .chain_starts() == {}


def test_chains_deal_the_points_in_turn_from_the_highest_down():
    points = [0.01, 0.5, 0.1, 0.03, 0.2]

    def names(chains):
        s = SweepConfig.from_dict({"sweep": {"inertial_numbers": points, "chain": True,
                                             "chains": chains}, "state": {}})
        return s, dict(zip(points, (n for n, _ in s.run_configs()), strict=True))

    two, n = names(2)
    assert two.chain_starts() == {n[0.5]: None, n[0.1]: n[0.5], n[0.01]: n[0.1],
                                  n[0.2]: None, n[0.03]: n[0.2]}
    one, n1 = names(1)
    # the same head computes the same job; below it a point's start differs, so its folder
    assert n[0.5] == n1[0.5] and n[0.1] != n1[0.1]
    assert list(one.chain_starts().values()).count(None) == 1


def test_a_chain_that_steps_far_down_gets_a_note_naming_its_widest_step():
    """8 points from 3e-3 to 0.5 in two chains step by 4.3x (measured: fine); 6 points in two
    chains by 7.7x, and the lowest such step is named, 0.0232 -> 0.003 (measured there: an
    over-compacted start that sampled 30 strain where an independent run needed 4)."""
    def spec(num, chains, chain=True, key="log_range"):
        sweep = {"log_range": {"start": 0.003, "stop": 0.5, "num": num}, "chain": chain,
                 "chains": chains}
        if key == "top_speeds":
            sweep = {"top_speeds": [2.0, 0.1, 1.0], "chain": True}
        return SweepConfig.from_dict({"sweep": sweep, "state": {}}).sweep

    eight = spec(8, 2)
    high, low = eight.widest_chain_step()
    assert high / low == pytest.approx((0.5 / 0.003) ** (2 / 7)) and high / low < 5
    assert eight.chain_step_note() is None and spec(6, 1).chain_step_note() is None
    note = spec(6, 2).chain_step_note()
    assert note.startswith("chain steps of up to 7.7x between neighbours (I 0.02322 -> 0.003)")
    assert "docs/protocol.md#chained-sweeps" in note and note.count("\n") == 0
    assert spec(6, 1, chain=False).widest_chain_step() is None
    assert spec(6, 1, chain=False).chain_step_note() is None
    assert spec(3, 1, key="top_speeds").chain_step_note().startswith(
        "chain steps of up to 10.0x between neighbours (V 1 -> 0.1)")


@pytest.mark.parametrize("data, problem", [
    ({"sweep": {"inertial_numbers": [0.1], "chain": True}}, "needs at least 2 state points"),
    ({"sweep": {"inertial_numbers": [0.1, 0.2], "chain": True},
      "engine": {"backend": "lammps", "integrator": "velocity_verlet",
                 "contact": {"history": "projected"}}}, "for the numba engine only"),
])
def test_a_chain_it_cannot_run_is_refused_in_one_line_naming_the_field(data, problem):
    with pytest.raises(ConfigFileError) as info:
        SweepConfig.from_dict(data, "s.toml")
    assert str(info.value).count("\n") == 0
    assert str(info.value).startswith("s.toml: sweep.chain: ") and problem in str(info.value)


def test_committed_jobs_keep_their_names_under_this_version():
    """A committed job's folder name is the hash of its config as resolved by this version:
    an option added later leaves existing jobs complete (config.run.LATER_OPTIONS)."""
    from pathlib import Path

    from granmix.config.run import RunConfig
    from granmix.config.sweep import _config_hash

    root = Path(__file__).resolve().parents[2] / "campaigns" / "paper" / "results" / "reduced"
    runs = sorted(root.glob("sweeps/2a_bidisperse_3-5mm/runs/*/run.json"))
    assert runs, "the committed reduced campaign"
    for path in runs:
        config = json.loads(path.read_text())["config"]
        resolved = RunConfig.model_validate(config).resolved()
        assert "match_inertial_number" in resolved["protocol"]  # the option exists now...
        assert path.parent.name.endswith(_config_hash(resolved))  # ... and the name holds
