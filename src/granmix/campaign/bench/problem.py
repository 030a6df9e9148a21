"""The canonical speed benchmark "shear-LE" (benchmarks/README.md): parameters, states, Z.

N monodisperse spheres (d = 5 mm, rho = 1050 kg/m^3) at phi = 0.58 sheared by Lees-Edwards
images at gammadot = I sqrt(P / rho) / d with I = 0.01, P = 2 kPa; linear spring-dashpot with
k_n = 1e5 N/m (= 1e4 P d, docs/contact-law.md), k_t = 2/7 k_n, e = 0.6, eta_t = eta_n / 2,
mu_p = 0.5, dt = t_c / 50. The starting state is the shared LAMMPS data file
``shared/bench/shear-le-4000.data`` (already sheared to steady state); N = 32000 is that state
tiled 2 x 2 x 2 (:func:`granmix.setup.lammps_data.replicate`).

Both ``granmix bench`` (:mod:`granmix.campaign.bench`) and ``benchmarks/vs_lammps.py`` take the
problem from here, so the two engines run the same numbers.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from granmix.core import InputError
from granmix.materials import damping_ratio
from granmix.setup.lammps_data import LammpsData, from_frame, read_lammps_data, replicate

SHARED_STATE_NAME = "bench/shear-le-4000.data"


@dataclass(frozen=True)
class ShearState:
    """The state and contact parameters every shear-LE benchmark case shares (SI units): the
    monodisperse case's, which the polydisperse one (benchmarks/_poly_shear.py) keeps.

    Attributes
    ----------
    density : rho [kg/m^3]
    phi : solid fraction [-]
    inertial_number : I = gammadot D43 / sqrt(P / rho) [-]
    pressure : P [Pa] (sets the shear rate only: the volume is fixed)
    kt_fac : k_t / k_n [-]
    restitution : e [-]
    friction : mu_p [-]
    etat_fac : eta_t / eta_n [-]
    dt_per_tc : dt / t_c [-]
    """

    density: float = 1050.0
    phi: float = 0.58
    inertial_number: float = 0.01
    pressure: float = 2000.0
    kt_fac: float = 2.0 / 7.0
    restitution: float = 0.6
    friction: float = 0.5
    etat_fac: float = 0.5
    dt_per_tc: float = 1.0 / 50.0

    @property
    def d43(self) -> float:
        """D43 [m], the length of I."""
        raise NotImplementedError

    @property
    def contact_time(self) -> float:
        """t_c of the shortest contact [s], which sets dt."""
        raise NotImplementedError

    @property
    def shear_rate(self) -> float:
        """gammadot = I sqrt(P / rho) / D43 [1/s]."""
        return self.inertial_number * math.sqrt(self.pressure / self.density) / self.d43

    @property
    def dt(self) -> float:
        """Time step dt_per_tc t_c [s]."""
        return self.dt_per_tc * self.contact_time

    @property
    def steps_per_strain(self) -> float:
        """Time steps per unit of shear strain, 1 / (gammadot dt) [-]."""
        return 1.0 / (self.shear_rate * self.dt)


@dataclass(frozen=True)
class ShearLE(ShearState):
    """Parameters of shear-LE (SI units): the shared state (:class:`ShearState`) and one
    grain size. Derived quantities are properties.

    Attributes
    ----------
    diameter : d [m]
    k_n : normal stiffness [N/m]
    """

    diameter: float = 5e-3
    k_n: float = 1e5

    @property
    def d43(self) -> float:
        """D43 = d [m] (one size)."""
        return self.diameter

    @property
    def mass(self) -> float:
        """Grain mass rho pi d^3 / 6 [kg]."""
        return self.density * math.pi * self.diameter**3 / 6.0

    @property
    def effective_mass(self) -> float:
        """m* = m / 2 for two equal grains [kg]."""
        return 0.5 * self.mass

    @property
    def k_t(self) -> float:
        """Tangential stiffness [N/m]."""
        return self.kt_fac * self.k_n

    @property
    def eta_n(self) -> float:
        """eta_n = 2 beta(e) sqrt(m* k_n) [kg/s] (docs/contact-law.md)."""
        return 2.0 * damping_ratio(self.restitution) * math.sqrt(self.effective_mass * self.k_n)

    @property
    def eta_t(self) -> float:
        """eta_t = DES_ETAT_FAC eta_n [kg/s]."""
        return self.etat_fac * self.eta_n

    @property
    def contact_time(self) -> float:
        """t_c = pi / sqrt(k_n / m* - (eta_n / 2 m*)^2) [s]."""
        ms = self.effective_mass
        return math.pi / math.sqrt(self.k_n / ms - (self.eta_n / (2.0 * ms)) ** 2)



def shared_dir() -> Path:
    """The shared folder: ``$GRANMIX_SHARED``, else ``<repo>/../shared`` (CI and checkouts)."""
    env = os.environ.get("GRANMIX_SHARED")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[3] / ".." / "shared"


def shared_state_path() -> Path:
    """Path of ``shear-le-4000.data`` (it may not exist: check before reading)."""
    return shared_dir() / SHARED_STATE_NAME


def load_state(n: int, problem: ShearLE = ShearLE(), path: Path | None = None) -> LammpsData:
    """The shear-LE state with ``n`` grains: 4000 (the shared file) or 32000 (it, tiled 2x2x2).

    Raises
    ------
    InputError
        For another ``n``, or when the shared file is missing.
    """
    path = shared_state_path() if path is None else Path(path)
    tiles = {4000: 1, 32000: 2}
    if n not in tiles:
        raise InputError("bench.n", n, "4000 or 32000 (from the shared state)")
    if not path.exists():
        raise InputError("bench.state", os.fspath(path),
                         "an existing file (set GRANMIX_SHARED to the folder holding bench/)")
    data = read_lammps_data(path)
    k = tiles[n]
    return data if k == 1 else replicate(data, (k, k, k), problem.shear_rate)


def contact_number(position: np.ndarray, radius: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   xy_offset: float) -> float:
    """Mean contact number Z = 2 (overlapping pairs) / N in a Lees-Edwards box.

    Counted independently of any engine (scipy KDTree), so both engines' Z are measured alike.
    Positions may be in the tilted (LAMMPS) or the orthogonal frame; x images across y are
    shifted by ``xy_offset``.
    """
    from scipy.spatial import cKDTree

    length = np.asarray(hi, float) - np.asarray(lo, float)
    pos = np.asarray(position, float) - lo
    ny = np.floor(pos[:, 1] / length[1])
    pos[:, 1] -= ny * length[1]
    pos[:, 0] -= ny * xy_offset
    pos[:, [0, 2]] %= length[[0, 2]]
    pos = np.minimum(pos, np.nextafter(length, 0))  # % can round up to the period
    reach = 2.0 * float(np.max(radius))
    if np.any(length < 2.0 * reach):
        raise InputError("contact_number.box", tuple(length), f"every edge >= {2 * reach} m")
    low = np.flatnonzero(pos[:, 1] < reach)
    # images of the bottom layer above the top face: shifted by the offset in x
    images = pos[low] + np.array([xy_offset, length[1], 0.0])
    images[:, 0] %= length[0]
    images[:, 0] = np.minimum(images[:, 0], np.nextafter(length[0], 0))
    points = np.vstack([pos, images])
    owner = np.concatenate([np.arange(len(pos)), low])
    box = np.array([length[0], 3.0 * length[1], length[2]])  # y: no periodic wrap
    pairs = cKDTree(points, boxsize=box).query_pairs(reach, output_type="ndarray")
    n = len(pos)
    pairs = pairs[(pairs[:, 0] < n) | (pairs[:, 1] < n)]  # an image pair repeats a real pair
    a, b = owner[pairs[:, 0]], owner[pairs[:, 1]]
    delta = points[pairs[:, 0]] - points[pairs[:, 1]]
    delta[:, [0, 2]] -= np.round(delta[:, [0, 2]] / length[[0, 2]]) * length[[0, 2]]
    touching = np.einsum("ij,ij->i", delta, delta) < (radius[a] + radius[b]) ** 2
    return 2.0 * float(np.count_nonzero(touching)) / n


# --------------------------------------------------------------------------- derived states
def compressed(data: LammpsData, phi: float) -> LammpsData:
    """``data`` compressed affinely about ``lo`` to solid fraction ``phi`` (tilt scaled alike,
    so the strain is unchanged; velocities kept). Re-shear before timing: the contacts of the
    compressed state are not yet those of steady flow."""
    if not 0.0 < phi < 0.74:
        raise InputError("bench.phi", phi, "(0, 0.74)")
    scale = (data.volume_fraction / phi) ** (1.0 / 3.0)
    return replace(data, position=data.lo + (data.position - data.lo) * scale,
                   hi=data.lo + data.lengths * scale, tilt=data.tilt * scale,
                   comment=f"{data.comment} | compressed to phi={phi} by granmix")


def random_state(n: int, problem: ShearLE = ShearLE(), seed: int = 0,
                 max_overlap: float = 1e-3, diameter: np.ndarray | None = None) -> LammpsData:
    """``n`` grains placed at random in a cube at the problem's phi, overlaps relaxed by
    repeated pair separation (a soft-sphere energy descent, KDTree pairs) until every overlap is
    below ``max_overlap * d_min``; shear profile vx = gammadot (y - L/2). Not yet sheared: run
    it for a strain unit or two before timing.

    ``diameter``: (n,) grain diameters [m] (default: every grain ``problem.diameter``); the
    atom type of a grain is 1 + the rank of its diameter among the distinct ones.
    """
    from scipy.spatial import cKDTree

    d = np.full(n, problem.diameter) if diameter is None else np.asarray(diameter, float)
    if d.shape != (n,) or not np.all(d > 0):
        raise InputError("bench.diameter", d.shape, f"({n},) diameters > 0 m")
    solid = (n * math.pi * problem.diameter**3 / 6.0 if diameter is None
             else float(np.sum(math.pi * d**3 / 6.0)))
    length = (solid / problem.phi) ** (1.0 / 3.0)
    rng = np.random.default_rng(seed)
    pos = rng.random((n, 3)) * length
    for _ in range(10_000):
        pairs = cKDTree(pos, boxsize=length).query_pairs(d.max(), output_type="ndarray")
        delta = pos[pairs[:, 1]] - pos[pairs[:, 0]]
        delta -= np.round(delta / length) * length
        dist = np.sqrt(np.einsum("ij,ij->i", delta, delta))
        overlap = 0.5 * (d[pairs[:, 0]] + d[pairs[:, 1]]) - dist
        if len(overlap) == 0 or overlap.max() < max_overlap * d.min():
            break
        overlap = np.maximum(overlap, 0.0)  # pairs of small grains found within d_max
        push = (0.5 * overlap / np.maximum(dist, 1e-12 * d.min()))[:, None] * delta
        move = np.zeros_like(pos)
        np.add.at(move, pairs[:, 1], push)
        np.add.at(move, pairs[:, 0], -push)
        pos = (pos + move) % length
    else:
        raise InputError("bench.random_state", n, f"a packing that relaxes at phi={problem.phi}")
    vel = np.zeros((n, 3))
    vel[:, 0] = problem.shear_rate * (pos[:, 1] - 0.5 * length)
    types = np.searchsorted(np.unique(d), d).astype(np.int32) + 1
    return LammpsData(ids=np.arange(1, n + 1), types=types,
                      diameter=d, density=problem.density * np.ones(n), position=pos,
                      image=np.zeros((n, 3), np.int64), velocity=vel, omega=np.zeros((n, 3)),
                      lo=np.zeros(3), hi=np.full(3, length), tilt=np.zeros(3),
                      n_types=int(types.max()),
                      comment=f"granmix random state n={n} seed={seed} phi={problem.phi}")


# --------------------------------------------------------------------------- granmix engine
def make_simulation(data: LammpsData, problem: ShearLE = ShearLE(), *, threads: int = 1,
                    integrator: str = "euler", skin: float | None = None):
    """A granmix :class:`~granmix.engine.Simulation` of shear-LE starting from ``data``."""
    from granmix.engine import Boundary, ContactLaw, Simulation, State, compile_contact_law
    from granmix.materials import Mixture, Phase

    phase = Phase(diameter=problem.diameter, density=problem.density,
                  friction=problem.friction, restitution=problem.restitution)
    law = compile_contact_law(ContactLaw(kt_factor=problem.kt_fac,
                                         etat_factor=problem.etat_fac),
                              Mixture.monodisperse(phase), problem.k_n)
    state = State.from_arrays(data.wrapped_position(), data.radius, mass=data.mass,
                              velocity=data.velocity, omega=data.omega, ids=data.ids)
    boundary = Boundary(data.lo, data.hi, y="lees_edwards", shear_rate=problem.shear_rate,
                        xy_offset=float(data.tilt[0]))
    return Simulation(state, boundary, law, dt=problem.dt, integrator=integrator,
                      skin=skin, threads=threads)


def preshear(data: LammpsData, strain: float, problem: ShearLE = ShearLE(),
             threads: int = 1) -> LammpsData:
    """``data`` sheared by granmix for ``strain`` strain units; returns the final state.

    One thread by default: on a machine loaded by other work, two OpenMP threads can run 10x
    slower than one (see benchmarks/README.md)."""
    sim = make_simulation(data, problem, threads=threads)
    sim.run(int(math.ceil(strain * problem.steps_per_strain)))
    return from_frame(sim.frame(), comment=f"{data.comment} | sheared {strain} by granmix")


def bench_state(case: str, problem: ShearLE = ShearLE(), *, cache_dir: Path | None = None,
                pre_strain: float = 1.0) -> tuple[LammpsData, str]:
    """The state of a case ('500', '4000', '32000', 'dense') and how it was made.

    4000: the shared file (else a granmix-made one: random, sheared 2 strain units);
    32000: 4000 tiled 2x2x2; 500: random, sheared 2 strain units by granmix; dense: 4000
    compressed to phi = 0.585 and re-sheared ``pre_strain`` by granmix. Generated states are
    written to ``cache_dir`` (when given) and read from there next time.
    """
    from granmix.setup.lammps_data import write_lammps_data

    cached = None if cache_dir is None else Path(cache_dir) / f"shear-le-{case}.data"
    if cached is not None and cached.exists():
        return read_lammps_data(cached), f"cached {cached}"
    if case in ("4000", "32000") and shared_state_path().exists():
        return load_state(int(case), problem), (
            "shared shear-le-4000.data" + (" tiled 2x2x2" if case == "32000" else ""))
    if case == "500":
        data, how = preshear(random_state(500, problem), 2.0, problem), "random, sheared 2"
    elif case == "4000":
        data, how = preshear(random_state(4000, problem), 2.0, problem), "random, sheared 2"
    elif case == "32000":
        base, how = bench_state("4000", problem, cache_dir=cache_dir)
        data, how = replicate(base, (2, 2, 2), problem.shear_rate), f"{how}, tiled 2x2x2"
    elif case == "dense":
        base, how = bench_state("4000", problem, cache_dir=cache_dir)
        data = preshear(compressed(base, 0.585), pre_strain, problem)
        how = f"{how}, compressed to phi=0.585, sheared {pre_strain}"
    else:
        raise InputError("bench.case", case, "'500', '4000', '32000' or 'dense'")
    if cached is not None:
        cached.parent.mkdir(parents=True, exist_ok=True)
        write_lammps_data(cached, data)
    return data, how
