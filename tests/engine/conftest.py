"""Small builders shared by the engine tests."""

from __future__ import annotations

import os
import types

# Test machines are shared: with OpenMP's default (spinning) wait policy a parallel region
# costs ~1 ms when the other core is busy with someone else's process, ~30 us with "passive".
# Must be set before libgomp starts (the first parallel kernel call).
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numpy as np
import pytest

from granmix.engine import (
    Boundary,
    ContactLaw,
    PlanarWall,
    Simulation,
    State,
    compile_contact_law,
)
from granmix.materials import Mixture, Phase


def mono(d=0.005, rho=1050.0, mu=0.5, e=0.6):
    return Mixture.monodisperse(Phase(diameter=d, density=rho, friction=mu, restitution=e))


def law_for(mixture, k_n=1e5, **spec):
    return compile_contact_law(ContactLaw(**spec), mixture, k_n)


def lattice_gas(n_side, phi, d=0.005, rho=1050.0, speed=0.5, seed=1, y="periodic",
                shear_rate=0.0):
    """n_side^3 spheres on a jittered cubic lattice at solid fraction phi, random velocities."""
    rng = np.random.default_rng(seed)
    a = d * (np.pi / (6.0 * phi)) ** (1.0 / 3.0)
    g = (np.arange(n_side) + 0.5) * a
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos += rng.uniform(-0.45, 0.45, pos.shape) * (a - d)
    vel = rng.normal(0.0, speed, pos.shape)
    vel -= vel.mean(axis=0)
    omega = rng.normal(0.0, speed / d, pos.shape)
    state = State.from_arrays(pos, d / 2, density=rho, velocity=vel, omega=omega)
    box = Boundary([0, 0, 0], [n_side * a] * 3, y=y, shear_rate=shear_rate)
    return state, box


def relative_normal_speed(frame, i=0, j=1):
    p = frame.particles
    dx = p.position[j] - p.position[i]
    n = dx / np.linalg.norm(dx)
    return float(np.dot(p.velocity[j] - p.velocity[i], n))


@pytest.fixture
def kit():
    return types.SimpleNamespace(mono=mono, law_for=law_for, lattice_gas=lattice_gas,
                                 Simulation=Simulation, State=State, Boundary=Boundary,
                                 PlanarWall=PlanarWall,
                                 relative_normal_speed=relative_normal_speed)
