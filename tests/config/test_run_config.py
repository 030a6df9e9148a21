"""Run-config validation: each bad field is refused with a line naming it."""

import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from granmix.config.examples import SIMPLE_SHEAR, example
from granmix.config.mixture import ConfigFileError
from granmix.config.run import RunConfig, load_run_config
from granmix.core.errors import InputError


def test_example_is_valid_and_resolves_defaults():
    cfg = RunConfig.model_validate(tomllib.loads(SIMPLE_SHEAR))
    res = cfg.resolved()
    assert res["state"]["inertial_number"] == 0.1
    assert res["engine"]["contact"]["kt_factor"] == pytest.approx(2 / 7)
    assert res["sampling"]["interval_strain"] == 0.05
    with pytest.raises(InputError):
        example("nope")


@pytest.mark.parametrize(
    "patch, needle",
    [
        ({"cell": {"bed_height": 2.0}}, "cell.bed_height"),
        ({"cell": {"initial_solid_fraction": 0.8}}, "cell.initial_solid_fraction"),
        ({"engine": {"dt_factor": 5.0}}, "engine.dt_factor"),
        ({"state": {"pressure": -1.0, "inertial_number": 0.1}}, "state.pressure"),
        ({"state": {"inertial_number": 0.1, "top_speed": 1.0}}, "exactly one"),
        ({"cell": {"colour": "red"}}, "cell.colour"),
        ({"analysis": {"cutoff": 0.5}}, "largest grain"),
        ({"cell": {"kind": "lees_edwards", "gravity": "vertical"}}, "Lees-Edwards"),
        ({"sampling": {"interval_time": 0.1, "interval_strain": 0.1}}, "not both"),
        ({"mixture": {"phase": [{"diameter_mm": 5, "fraction": 0.4}]}}, "summing to 1"),
        ({"checkpoint": {"keep": 1}}, "checkpoint.keep"),
        ({"checkpoint": {"every_minutes": 0.0}}, "checkpoint.every_minutes"),
        ({"checkpoint": {"every_steps": 2.5}}, "checkpoint.every_steps"),
        ({"checkpoint": {"every": 3}}, "checkpoint.every"),
        # the unsafe combinations name their reason, not only the bound
        ({"engine": {"dt_factor": 9.0}}, "above t_c / 10"),
        ({"cell": {"initial_solid_fraction": 0.4}}, "random sequential insertion jams"),
        # what the config accepts, the cell builder builds (no later refusal by setup)
        ({"cell": {"length_x": 3.5}}, "cell.length_x"),
        ({"cell": {"bed_height": 3.9}}, "at least 4 D43"),
    ],
)
def test_bad_field_is_named(tmp_path, patch, needle):
    data = tomllib.loads(SIMPLE_SHEAR)
    for section, values in patch.items():
        if section == "state":
            data["state"] = values
        else:
            data.setdefault(section, {}).update(values)
    path = tmp_path / "c.toml"
    import tomli_w

    path.write_text(tomli_w.dumps(data))
    with pytest.raises((ConfigFileError, InputError)) as info:
        load_run_config(path)
    assert needle in str(info.value)


_values = st.one_of(st.none(), st.booleans(), st.integers(-10, 10**6),
                    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=5))
_sections = st.sampled_from(["cell", "state", "protocol", "sampling", "engine", "analysis",
                             "mixture", "checkpoint", "bogus"])
_keys = st.sampled_from(["kind", "length_x", "bed_height", "pressure", "top_speed",
                         "inertial_number", "dt_factor", "cutoff", "phase", "interval_strain",
                         "compaction_time", "threads", "seed", "gravity", "x",
                         "every_steps", "every_minutes", "keep"])


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(_sections, st.dictionaries(_keys, _values, max_size=4), max_size=5))
def test_random_configs_never_raise_anything_but_clear_errors(tmp_path_factory, data):
    import tomli_w

    path = tmp_path_factory.mktemp("cfg") / "c.toml"
    try:
        path.write_text(tomli_w.dumps({k: {kk: vv for kk, vv in v.items() if vv is not None}
                                       for k, v in data.items()}))
    except (TypeError, ValueError):
        return  # not representable in TOML
    try:
        load_run_config(path)
    except (ConfigFileError, InputError) as exc:
        assert str(exc).strip()


def test_checkpoint_section_defaults_and_either_trigger():
    data = tomllib.loads(SIMPLE_SHEAR)
    c = RunConfig.model_validate(data).resolved()["checkpoint"]
    assert c == {"every_steps": None, "every_minutes": 10.0, "keep": 2}
    data["checkpoint"] = {"every_steps": 5000, "every_minutes": None}
    c = RunConfig.model_validate(data).checkpoint
    assert c.every_steps == 5000 and c.every_minutes is None


def test_every_numeric_field_states_its_unit():
    """So that every refusal line ('...; field is <description>') carries the unit."""
    import typing

    from granmix.config import run as r

    models = [r.CellConfig, r.StateConfig, r.ProtocolConfig, r.SamplingConfig, r.ContactConfig,
              r.EngineConfig, r.AnalysisConfig, r.CheckpointConfig, r.RunConfig]
    missing = []
    for model in models:
        for name, info in model.model_fields.items():
            kinds = typing.get_args(info.annotation) or (info.annotation,)
            if any(k in (int, float) for k in kinds) and "[" not in (info.description or ""):
                missing.append(f"{model.__name__}.{name}")
    assert missing == []


def test_matching_the_inertial_number_is_refused_where_the_drive_is_the_bulk_rate():
    def matching(**sections):
        data = {"state": {"inertial_number": 0.1}, **sections}
        data["protocol"] = {"match_inertial_number": True}
        return RunConfig.model_validate(data).protocol.match_inertial_number

    plane = {"kind": "plane_shear"}
    assert RunConfig.model_validate({"state": {"inertial_number": 0.1}, "cell": plane}) \
        .protocol.match_inertial_number is False  # opt-in (docs/servo.md)
    assert matching(cell=plane) is True
    lammps = {"backend": "lammps", "integrator": "velocity_verlet",
              "contact": {"history": "projected"}}
    for sections in ({"cell": {**plane, "gravity": "vertical"}},
                     {"cell": {"kind": "lees_edwards"}}, {"cell": plane, "engine": lammps},
                     {"cell": plane, "state": {"top_speed": 0.1}}):
        with pytest.raises(ValueError, match="match_inertial_number = true needs"):
            matching(**sections)
