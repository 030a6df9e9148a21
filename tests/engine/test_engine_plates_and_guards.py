"""Rigid plates with the pressure servo, the instability guard and the time-step rule."""

from __future__ import annotations

import numpy as np
import pytest

from granmix.core.errors import InputError, InstabilityError
from granmix.engine import PressureServo, RigidGroup


def _plate_cell(kit, mode, n_side=4, layers=4, d=0.005, pressure=2000.0, seed=2, servo=None):
    """An FCC stack (square layers in each other's hollows, [100] along y) on a flat wall, a
    frozen square-grid plate in the hollows of the top layer, driven by the servo."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.25) * d
    gx, gz = np.meshgrid(g, g, indexing="ij")
    spacing = 1.001 * d / np.sqrt(2.0)  # layer spacing of touching FCC layers, plus a gap

    def layer(k):
        shift = 0.5 * d * (k % 2)
        return np.stack([gx.ravel() + shift, np.full(gx.size, 0.5 * d + k * spacing),
                         gz.ravel() + shift], -1)

    grains = np.concatenate([layer(k) for k in range(layers)])
    grains[:, [0, 2]] += rng.uniform(-1e-3, 1e-3, (len(grains), 2)) * d
    plate = layer(layers)
    plate[:, 1] += 0.01 * d  # a small gap: the servo closes it
    pos = np.concatenate([grains, plate])
    n_g, n_p = len(grains), len(plate)
    frozen = np.r_[np.zeros(n_g, bool), np.ones(n_p, bool)]
    group = np.r_[np.full(n_g, -1), np.zeros(n_p, int)]
    mix = kit.mono(d=d, mu=0.5, e=0.6)
    state = kit.State.from_mixture(pos, np.zeros(len(pos), int), mix, frozen=frozen, group=group)
    length = n_side * d
    wall = kit.PlanarWall(0.0, "bottom", friction=0.5, restitution=0.6)
    box = kit.Boundary([0, -d, 0], [length, (layers + 3) * d, length], walls=[wall])
    area = length * length
    law = kit.law_for(mix, 1e4 * pressure * d)
    servo = PressureServo(pressure, area, direction=-1.0, mode=mode,
                          **(servo(state.mass[n_g:].sum(), state.mass[0], law) if servo else {}))
    sim = kit.Simulation(state, box, law, groups=[RigidGroup("top", servo=servo)], threads=1)
    return sim, pressure * area


def _relative(mass, grain_mass, law):
    """The relative law with the time scales of the cell's defaults (docs/servo.md): M / c =
    6 t_c, tau = 15 t_c (t_c of a grain pair), c_s = c."""
    t_c = np.pi / np.sqrt(law.k_n / (0.5 * grain_mass))
    c = mass / (6.0 * t_c)
    return {"mass": mass, "damping": c, "filter_time": 15.0 * t_c, "slow_damping": c}


@pytest.mark.parametrize("mode", ["damped", "proportional", "relative"])
def test_servo_settles_static_packing_to_target_force(kit, mode):
    sim, target = _plate_cell(kit, mode, servo=_relative if mode == "relative" else None)
    sim.run(10_000)
    sim.group_mean_force("top", reset=True)
    sim.run(2_000)
    mean = sim.group_mean_force("top")
    # The grains push the plate up with P A (1 %), and the wall below carries the same load.
    assert mean[1] == pytest.approx(target, rel=0.01)
    assert sim.group_force("top")[1] == pytest.approx(target, rel=0.01)
    assert -sim.wall_force("bottom_wall")[1] == pytest.approx(target, rel=0.01)
    fr = sim.frame()
    # Static (free-fall approach speed P A / c ~ 1e-2 m/s; settled runs reach < 1e-7 m/s).
    assert fr.walls["top_velocity"][1] == pytest.approx(0.0, abs=1e-6)
    assert fr.walls["top_force"][1] == pytest.approx(target, rel=0.01)
    assert fr.walls["bottom_wall_position"] == 0.0


def test_imposed_group_velocity_moves_plate(kit):
    sim, _ = _plate_cell(kit, "damped")
    sim.set_group_velocity("top", vx=0.1)
    y0 = sim.frame().walls["top_y"]
    x0 = sim.frame().particles.position[sim.frame().particles.frozen, 0].copy()
    sim.run(100)
    p = sim.frame().particles
    dx = (p.position[p.frozen, 0] - x0 + 0.01) % 0.02 - 0.01  # periodic in x (Lx = 20 mm)
    np.testing.assert_allclose(dx, 0.1 * 100 * sim.dt, rtol=1e-9)
    assert sim.frame().walls["top_y"] < y0  # the servo pushes the plate down meanwhile


def test_guard_names_step_pair_and_causes(kit):
    mix = kit.mono()
    law = kit.law_for(mix, 1e5)
    d = 0.005
    st = kit.State.from_mixture([[0.02, 0.02, 0.02], [0.02 + 0.9 * d, 0.02, 0.02]], [0, 0], mix,
                                ids=[7, 42])
    box = kit.Boundary([0, 0, 0], [0.05] * 3, y="periodic")
    sim = kit.Simulation(st, box, law)
    with pytest.raises(InstabilityError) as err:
        sim.run(10)
    msg = str(err.value)
    assert "step 1" in msg and "7 and 42" in msg and "overlapping" in msg and "dt" in msg
    assert "0.1" in msg  # the overlap itself (10 % of d)


def test_guard_catches_nan(kit):
    mix = kit.mono()
    law = kit.law_for(mix, 1e5)
    st = kit.State.from_mixture([[0.02, 0.02, 0.02], [0.03, 0.02, 0.02]], [0, 0], mix)
    box = kit.Boundary([0, 0, 0], [0.05] * 3, y="periodic")
    sim = kit.Simulation(st, box, law)
    sim.v[0, 0] = np.nan  # as if a force had blown up
    with pytest.raises(InstabilityError, match="non-finite"):
        sim.run(5)


def test_unsafe_time_step_refused(kit):
    mix = kit.mono()
    law = kit.law_for(mix, 1e5)
    st = kit.State.from_mixture([[0.02, 0.02, 0.02]], [0], mix)
    box = kit.Boundary([0, 0, 0], [0.05] * 3, y="periodic")
    t_c = kit.Simulation(st, box, law).t_c
    kit.Simulation(st, box, law, dt=t_c / 10)  # the limit itself is allowed
    with pytest.raises(InputError) as err:
        kit.Simulation(st, box, law, dt=t_c / 5)
    assert err.value.field == "dt" and "t_c/10" in err.value.allowed
