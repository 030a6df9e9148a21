"""A setting an engine cannot honour is refused by name when the config is validated."""

import pytest
from pydantic import ValidationError

from granmix.config.run import RunConfig


def _cfg(**engine):
    return {"state": {"inertial_number": 0.1}, "engine": engine}


@pytest.mark.parametrize(("engine", "named"), [
    ({"backend": "lammps"}, "engine.integrator = 'symplectic_euler'"),
    ({"backend": "lammps", "integrator": "velocity_verlet"}, "engine.contact.history = 'mfix'"),
    ({"backend": "lammps", "integrator": "velocity_verlet",
      "contact": {"history": "projected", "mew_r": 1e-4}}, "engine.contact.mew_r"),
])
def test_lammps_refuses_what_it_would_swap(engine, named):
    with pytest.raises(ValidationError, match="not available with engine.backend = 'lammps'") \
            as err:
        RunConfig.model_validate(_cfg(**engine))
    assert named in str(err.value)


def test_each_engine_accepts_what_it_runs():
    lammps = {"backend": "lammps", "integrator": "velocity_verlet",
              "contact": {"history": "projected"}}
    assert RunConfig.model_validate(_cfg(**lammps)).engine.backend == "lammps"
    for integrator in ("symplectic_euler", "velocity_verlet"):
        for history in ("mfix", "projected"):
            RunConfig.model_validate(_cfg(integrator=integrator, contact={"history": history}))
