"""The contact law translated to LAMMPS gives the requested restitution for every phase pair.

A head-on binary collision (no rotation, no friction involved) in LAMMPS with the lines of
:func:`granmix.campaign.backends.lammps.script.pair_commands`: the rebound speed over the approach
speed is the pair's e_ij. In a 2-5 mm mixture one ``gran/hooke/history`` damping rate would
give 0.60 / 0.49 / 0.08 for small-small / small-large / large-large, so the mixture
goes through ``pair granular`` with ``damping coeff_restitution``; one phase through
``gran/hooke/history`` with gamma_n = eta_n / m*.
"""

import math

import numpy as np
import pytest

from granmix.campaign.backends.lammps.env import lammps_status

OK, WHY = lammps_status()
pytestmark = pytest.mark.skipif(not OK, reason=f"the lammps extra is absent: {WHY}")

from granmix.campaign.backends.lammps.script import pair_commands  # noqa: E402
from granmix.campaign.cells import contact_law  # noqa: E402
from granmix.config.run import RunConfig  # noqa: E402
from granmix.engine.timestep import contact_duration  # noqa: E402


def _config(phases, restitution=None) -> RunConfig:
    doc = {"mixture": {"phase": phases}, "state": {"pressure": 2000.0, "inertial_number": 0.1},
           "cell": {"kind": "lees_edwards", "length_x": 5.0, "length_z": 5.0}}
    if restitution is not None:
        doc["engine"] = {"contact": {"restitution": restitution}}
    return RunConfig.model_validate(doc)


def _collide(pair_lines, d, rho, types, dt_pairs) -> float:
    """Rebound / approach speed of a head-on collision of grains (d[a], rho[a]) of types."""
    from granmix.campaign.backends.lammps.env import preload_mpi

    preload_mpi()
    import lammps

    a, b = types
    L = 20.0 * max(d)
    v0 = 0.01  # [m/s]: overlap ~ v0 sqrt(m*/k_n) << d
    lmp = lammps.lammps(cmdargs=["-screen", "none", "-log", "none", "-nocite"])
    try:
        lmp.commands_list([
            "units si", "atom_style sphere", "atom_modify map array", "boundary p p p",
            "newton off", "comm_modify vel yes",
            f"region box block 0 {L} 0 {L} 0 {L} units box", f"create_box {len(d)} box",
            f"create_atoms {a + 1} single {0.5 * L - 0.5 * d[a] - 1e-4} {0.5 * L} {0.5 * L}"
            " units box",
            f"create_atoms {b + 1} single {0.5 * L + 0.5 * d[b] + 1e-4} {0.5 * L} {0.5 * L}"
            " units box",
            f"set atom 1 diameter {d[a]}", f"set atom 1 density {rho[a]}",
            f"set atom 2 diameter {d[b]}", f"set atom 2 density {rho[b]}",
            *pair_lines, f"neighbor {0.5 * min(d)} bin",
            f"timestep {dt_pairs}", "fix nve all nve/sphere",
            "group one id 1", "group two id 2",
            f"velocity one set {v0} 0 0 units box", f"velocity two set {-v0} 0 0 units box",
            f"run {int(4e-4 / v0 / dt_pairs) + 200}",
        ])
        v = lmp.numpy.extract_atom("v")[:2, 0].copy()
    finally:
        lmp.close()
    return (v[1] - v[0]) / (2 * v0)


@pytest.mark.parametrize("phases, expect", [
    ([{"diameter_mm": 5.0}], "gran/hooke/history"),
    ([{"diameter_mm": 2.0, "fraction": 0.5}, {"diameter_mm": 5.0, "fraction": 0.5}],
     "granular"),
])
def test_every_pair_rebounds_with_its_restitution(phases, expect):
    cfg = _config(phases)
    mixture = cfg.mixture.to_mixture()
    law = contact_law(cfg, mixture)
    d = [p.diameter_mm * 1e-3 for p in cfg.mixture.phases]
    rho = [p.density for p in cfg.mixture.phases]
    mass = np.array([r * math.pi * x**3 / 6 for r, x in zip(rho, d, strict=True)])
    lines = pair_commands(law, mass)
    assert lines[0].split()[1] == expect
    n = len(d)
    # dt = t_c / 400 of the shortest pair: the continuous-time e is the reference. (At the
    # production dt = t_c / 50 the time-discretisation error shows: e = 0.595 with
    # gran/hooke/history and 0.608 with pair granular for e = 0.6, i.e. -0.8 % / +1.3 %.)
    t_c = min(contact_duration(law.k_n, mass[a] * mass[b] / (mass[a] + mass[b]),
                               law.beta[a, b]) for a in range(n) for b in range(n))
    for a in range(n):
        for b in range(a, n):
            e = _collide(lines, d, rho, (a, b), t_c / 400)
            # Linear spring-dashpot without a clamp gives e exactly in continuous time; at
            # >= 400 steps per contact the integrator's O(dt) error is < 0.2 %.
            assert e == pytest.approx(law.restitution[a, b], rel=5e-3), (a, b, e)
