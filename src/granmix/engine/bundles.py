"""The arguments of the compiled kernels, bundled by what they describe (docs/design.md#the-engine).

Each bundle is a ``typing.NamedTuple`` of numpy arrays and scalars; numba types it as a tuple
(one field = one argument, no copy), so a kernel reads ``grains.x`` where it took ``x``, and
the kernels take a handful of bundles instead of 20-48 positional arrays. The
:class:`~granmix.engine.Simulation` keeps its arrays as attributes (the neighbour rebuild
permutes and replaces them) and builds the bundles afresh before each kernel call
(:func:`kernel_bundles`), so no bundle can hold a stale array.

The parallel kernels (``prange``) unpack their bundles into local arrays before the parallel
loop: numba's parallel lowering takes arrays and scalars into a ``prange`` body, not tuples.

Units are SI throughout; shapes use N particles, P pair slots, C chunks, W planar walls,
G rigid groups.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: ``Settings.integrator`` codes.
INTEGRATOR_EULER = 0
INTEGRATOR_VERLET = 1

#: What :func:`granmix.engine.loop.advance` returns beside the steps done.
STATUS_DONE = 0  # all steps run
STATUS_REBUILD = 1  # a grain may have spent the skin: rebuild the list, call again
STATUS_OVERLAP = 2  # an overlap above max_overlap_fraction (guard record says where)
STATUS_NAN = 3  # a non-finite position or velocity

#: ``guard[t, GUARD_J]`` of a worst overlap against a planar wall (no partner grain).
PARTNER_WALL = -1


class Settings(NamedTuple):
    """What the run loop needs besides the state: the scheme and its limits."""

    integrator: int  #: INTEGRATOR_EULER | INTEGRATOR_VERLET
    dt: float  #: time step [s]
    gravity: np.ndarray  #: (3,) [m/s^2]
    skin: float  #: Verlet skin [m]
    cutoff: float  #: largest pair cutoff 2 R_max + skin [m]
    max_overlap: float  #: stop when an overlap exceeds this fraction of the smaller diameter


class Grains(NamedTuple):
    """Per-particle arrays, in the engine's cell-sorted row order (N rows)."""

    x: np.ndarray  #: (N, 3) positions [m] (not wrapped between builds)
    v: np.ndarray  #: (N, 3) velocities [m/s]
    w: np.ndarray  #: (N, 3) angular velocities [rad/s]
    f: np.ndarray  #: (N, 3) contact force of the last step [N]
    torque: np.ndarray  #: (N, 3) contact torque of the last step [N m]
    radius: np.ndarray  #: (N,) [m]
    mass: np.ndarray  #: (N,) [kg]
    inv_mass: np.ndarray  #: (N,) 1/m, 0 for frozen grains [1/kg]
    inv_inertia: np.ndarray  #: (N,) 1/I, 0 for frozen grains [1/(kg m^2)]
    frozen: np.ndarray  #: (N,) bool: imposed motion, infinite mass in contacts
    phase: np.ndarray  #: (N,) int32 phase index into the law's pair tables
    x0: np.ndarray  #: (N, 4) position at the last build [m], reference x-velocity [m/s]


class PairList(NamedTuple):
    """The CSR Verlet half list with each pair's image and tangential spring."""

    offsets: np.ndarray  #: (N+1,) int64: row i holds pairs offsets[i]:offsets[i+1]
    nbr: np.ndarray  #: (P,) int32 partner j > i
    image: np.ndarray  #: (P,) uint8 image code | TOUCHED (granmix.engine.images)
    xi: np.ndarray  #: (P, 3) tangential spring [m]
    shift: np.ndarray  #: (N_IMAGES, 4) per-step image shifts [m] and x-velocity jump [m/s]


class LawTables(NamedTuple):
    """The compiled contact law (docs/contact-law.md): sub-model codes and coefficients."""

    codes: np.ndarray  #: int64 (LI_*) normal, tangential, history, rolling, clamp codes
    params: np.ndarray  #: float64 (LF_*) k_n [N/m], kt_factor, etat_factor, mew_r [m]
    friction: np.ndarray  #: (n, n) mu_ij per phase pair [-]
    damp: np.ndarray  #: (n, n) damping prefactor (2 beta or sqrt(5) beta) [-]
    e_star: np.ndarray  #: (n, n) effective Young's modulus [Pa] (hertz)
    g_star: np.ndarray  #: (n, n) effective shear modulus [Pa] (mindlin)
    e_star_wall: float  #: against a rigid plane [Pa]
    g_star_wall: float  #: against a rigid plane [Pa]


class Walls(NamedTuple):
    """Planar walls y = const."""

    table: np.ndarray  #: (W, PW_SIZE) position, side, friction, damping, velocity
    xi: np.ndarray  #: (N, W, 3) grain-wall tangential springs [m]
    force: np.ndarray  #: (W, 3) force of the grains on each wall at the last step [N]


class Groups(NamedTuple):
    """Rigid groups of frozen grains (plates) and their servos."""

    table: np.ndarray  #: (G, G_SIZE) velocity, servo mode and coefficients, contact force
    members: np.ndarray  #: (M,) int64 member rows, group by group
    start: np.ndarray  #: (G+1,) int64: group g's members are members[start[g]:start[g+1]]
    acc: np.ndarray  #: (G, 4) force sums over steps and the step count


class Chunks(NamedTuple):
    """The row ranges the force and integration kernels split over, with private buffers."""

    bounds: np.ndarray  #: (C+1,) int64 row ranges
    spill_start: np.ndarray  #: (C+1,) int64 into ``spill``
    spill: np.ndarray  #: rows outside its range each chunk's pairs write (sorted per chunk)
    fbuf: np.ndarray  #: (C, N, 3) private force buffers [N]
    tbuf: np.ndarray  #: (C, N, 3) private torque buffers [N m]
    guard: np.ndarray  #: (C, 4) worst overlap ratio, its i and j, virial sum f_y b_y [N m]
    report: np.ndarray  #: (C, 3) max squared displacement [m^2], non-finite flag, sum m v_y^2 [J]
    wall_chunk: np.ndarray  #: (C, W, 3) force of each chunk's grains on each wall [N]


class Bundles(NamedTuple):
    """All the bundles of one system, in the order :func:`granmix.engine.loop.advance` takes."""

    settings: Settings
    box: np.ndarray
    grains: Grains
    pairs: PairList
    law: LawTables
    walls: Walls
    groups: Groups
    chunks: Chunks


def law_tables(law) -> LawTables:
    """The kernel view of a :class:`granmix.engine.contact.law.CompiledLaw`."""
    return LawTables(law.law_i, law.law_f, law.friction, law.damp, law.e_star, law.g_star,
                     law.e_star_wall, law.g_star_wall)


def kernel_bundles(sim, integrator: int) -> Bundles:
    """The bundles of a :class:`granmix.engine.Simulation`'s current arrays."""
    return Bundles(
        Settings(integrator, sim.dt, sim.gravity, sim.skin, sim.cutoff,
                 sim.max_overlap_fraction),
        sim.boundary.params,
        Grains(sim.x, sim.v, sim.w, sim.f, sim.torque, sim.radius, sim.mass, sim.inv_mass,
               sim.inv_inertia, sim.frozen, sim.phase, sim.x0),
        PairList(sim.offsets, sim.nbr, sim.image, sim.xi, sim.shift),
        law_tables(sim.law),
        Walls(sim.walls, sim.xi_wall, sim.wall_force_table),
        Groups(sim.groups_table, sim.members, sim.group_start, sim.group_acc),
        Chunks(sim.chunks, sim.spill_start, sim.spill, sim.fbuf, sim.tbuf, sim.guard,
               sim.report, sim.wall_chunk),
    )
