"""The run config reaches the engine's contact law: every contact key has an effect."""

import pytest

from granmix.campaign.cells import contact_law
from granmix.config.mixture import ConfigFileError
from granmix.config.run import RunConfig
from granmix.engine.contact import models


def _cfg(contact):
    return RunConfig.model_validate({"state": {"inertial_number": 0.1},
                                     "engine": {"contact": contact}})


def test_mew_r_switches_rolling_resistance_on():
    cfg = _cfg({"mew_r": 2.5e-4})
    law = contact_law(cfg, cfg.mixture.to_mixture())
    assert law.law_i[models.LI_ROLLING] == models.ROLLING_MFIX
    assert law.law_f[3] == pytest.approx(2.5e-4)
    off = _cfg({})
    assert contact_law(off, off.mixture.to_mixture()).law_i[models.LI_ROLLING] == \
        models.ROLLING_NONE


def test_stiffness_follows_kappa_P_d():
    cfg = _cfg({"kappa": 2e4})
    law = contact_law(cfg, cfg.mixture.to_mixture())
    assert law.k_n == pytest.approx(2e4 * 2000.0 * 5e-3)  # k_n = kappa P D43


def test_hertz_from_a_config_is_refused_with_the_way_to_use_it():
    with pytest.raises((ConfigFileError, ValueError), match="Python API"):
        _cfg({"normal": "hertz"})


@pytest.mark.parametrize("kind", ["plane_shear", "lees_edwards"])
@pytest.mark.parametrize("factor", [50.0, 25.0])
def test_time_step_is_t_c_over_dt_factor(kind, factor):
    from granmix.campaign.cells.lees_edwards import build_bulk_cell
    from granmix.campaign.cells.plane import build_cell

    cfg = RunConfig.model_validate({
        "state": {"inertial_number": 0.1}, "engine": {"dt_factor": factor},
        "cell": {"kind": kind, "length_x": 5, "length_z": 5, "bed_height": 6}})
    build = build_bulk_cell if kind == "lees_edwards" else build_cell
    sim = build(cfg, threads=1).simulation
    assert sim.t_c / sim.dt == pytest.approx(factor, rel=1e-12)
