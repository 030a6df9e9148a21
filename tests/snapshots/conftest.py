"""Frame factories shared by the snapshot tests (seeded, small), handed out as fixtures
(the suite runs with --import-mode=importlib, so test modules cannot import a helper module)."""

from __future__ import annotations

import numpy as np
import pytest

from granmix.core import Box, Contacts, Frame, Particles


def make_frame(seed: int = 0, n: int = 12, m: int = 7, *, lees_edwards: bool = False,
               time: float = 0.125) -> Frame:
    """A frame with random values in every field (walls for a wall cell, LE shear otherwise)."""
    rng = np.random.default_rng(seed)
    box = (Box(lo=[0, 0, 0], hi=[0.05, 0.04, 0.05], periodic=(True, True, True),
               xy_offset=0.0123, shear_velocity=0.5) if lees_edwards
           else Box(lo=[0, -0.001, 0], hi=[0.05, 0.1, 0.05]))
    particles = Particles(
        id=rng.permutation(n) + 100, phase=rng.integers(0, 3, n),
        radius=rng.uniform(1e-3, 2.5e-3, n), mass=rng.uniform(1e-5, 1e-4, n),
        position=rng.uniform(0, 0.05, (n, 3)), velocity=rng.normal(0, 0.1, (n, 3)),
        omega=rng.normal(0, 10, (n, 3)), frozen=rng.random(n) < 0.3)
    if m and n:
        contacts = Contacts(i=rng.integers(0, n, m), j=rng.integers(0, n, m),
                            force=rng.normal(0, 1e-2, (m, 3)), branch=rng.normal(0, 4e-3, (m, 3)),
                            point=rng.uniform(0, 0.05, (m, 3)))
    else:
        contacts = Contacts.empty()
    walls = {} if lees_edwards else {
        "bottom_y": 0.0025, "top_y": 0.095, "bottom_force": rng.normal(size=3),
        "top_force": rng.normal(size=3), "top_velocity": [0.3, -1e-4, 0.0]}
    return Frame(time=time, box=box, particles=particles, contacts=contacts, walls=walls)


def run_attrs(**extra) -> dict:
    attrs = {"D43": 5e-3, "rho_s": 1050.0, "geometry": "plane_shear",
             "gravity": [0.0, -9.81, 0.0],
             "config": {"mixture": {"phases": [{"diameter_mm": 5.0}]}, "seed": 7,
                        "nested": [1, 2.5, "x", None, True]}}
    attrs.update(extra)
    return attrs


def bits(a) -> np.ndarray:
    """The raw bytes of an array, so NaN payloads and -0.0 compare exactly."""
    a = np.ascontiguousarray(a)
    return a.view(np.uint8)


def assert_frames_identical(a: Frame, b: Frame) -> None:
    for name, x, y in (("time", a.time, b.time), ("xy_offset", a.box.xy_offset, b.box.xy_offset),
                       ("shear_velocity", a.box.shear_velocity, b.box.shear_velocity)):
        assert bits(np.float64(x)).tobytes() == bits(np.float64(y)).tobytes(), name
    for name in ("lo", "hi"):
        np.testing.assert_array_equal(bits(getattr(a.box, name)), bits(getattr(b.box, name)))
    assert a.box.periodic == b.box.periodic
    for group, names in (("particles", ("id", "phase", "radius", "mass", "position", "velocity",
                                        "omega", "frozen")),
                         ("contacts", ("i", "j", "force", "branch", "point"))):
        for name in names:
            x, y = getattr(getattr(a, group), name), getattr(getattr(b, group), name)
            assert x.dtype == y.dtype and x.shape == y.shape, (group, name)
            assert bits(x).tobytes() == bits(y).tobytes(), (group, name)
    assert set(a.walls) == set(b.walls)
    for key in a.walls:
        assert a.walls[key].shape == b.walls[key].shape
        assert bits(a.walls[key]).tobytes() == bits(b.walls[key]).tobytes(), key


class Helpers:
    make_frame = staticmethod(make_frame)
    run_attrs = staticmethod(run_attrs)
    assert_frames_identical = staticmethod(assert_frames_identical)


@pytest.fixture(scope="session")
def snap():
    """Frame factories and the bit-exact frame comparison."""
    return Helpers
