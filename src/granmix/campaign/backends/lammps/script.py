"""The LAMMPS input of a granmix cell: contact law, box, integrator, computes.

:func:`setup_commands` sets up the Lees-Edwards bulk cell, :func:`plane_setup_commands` the
plane-shear cell (frozen bottom plate, rigid servo-driven top plate, gravity).

Contact law (docs/contact-law.md) translated to LAMMPS:

- one phase-pair restitution (monodisperse, or ``contact.restitution`` given):
  ``pair_style gran/hooke/history k_n k_t gamma_n gamma_t xmu 1`` with the damping rates per
  unit effective mass, ``gamma_n = eta_n / m* = 2 beta sqrt(k_n / m*)`` [1/s] and
  ``gamma_t = etat_factor gamma_n``; ``k_t = kt_factor k_n``; ``dampflag = 1``. LAMMPS takes one
  gamma_n for every pair, so this is exact only when every pair has the same m* (one phase);
- otherwise ``pair_style granular`` with ``hooke k_n e_ab damping coeff_restitution`` and
  ``tangential linear_history k_t etat_factor mu_ab`` per type pair, which gives
  docs/contact-law.md's eta_n = 2 sqrt(m* k_n) |ln e| / sqrt(pi^2 + ln^2 e) for every pair (slower).

Departures from the numba engine (both kept small and documented in run.json's ``engine``):
LAMMPS rotates the tangential spring into the tangent plane (granmix's ``history =
"projected"``, not MFIX's default), puts the contact point at the radius of each grain instead
of the radical plane (a lever-arm difference of delta_n / 2 ~ 1e-4 d at kappa = 1e4), and
integrates with velocity Verlet (``fix nve/sphere``).
"""

from __future__ import annotations

import math
import os

import numpy as np

from granmix.core.errors import InputError

# Names of the computes and fixes the drivers read (bulk_driver.py, plane_driver.py).
STRESS_SUM = "granmix_ssum"  # sum over atoms of the per-atom stress (yy, xy) [Pa m^3], negated P
PAIR_LOCAL = "granmix_pl"
PAIR_ATOMS = "granmix_pp"
# Plane-shear cell (plane_driver.py): groups, the top plate's contact force and the plates' faces.
BOTTOM, TOP, FLOW = "granmix_bottom", "granmix_top", "granmix_flow"
TOP_FACE, BOTTOM_FACE = "granmix_topface", "granmix_botface"
TOP_FORCE = "granmix_topf"  # sum of the contact forces on the top plate [N] (3,)
FREEZE = "granmix_freeze"  # fix freeze of the bottom plate: its vector = the force on it [N]
RIGID = "granmix_rigid"
SERVO_DAMPER = "granmix_servo"  # fix viscous of the top plate (the servo's -c v_y)


def _f(x: float) -> str:
    return repr(float(x))


def pair_commands(law, phase_mass: np.ndarray, *, per_pair: bool = False) -> list[str]:
    """``pair_style`` / ``pair_coeff`` lines for a compiled granmix law (hooke only).

    Parameters
    ----------
    law : granmix.engine CompiledLaw (k_n [N/m], friction, restitution, damp tables)
    phase_mass : (n_phases,) grain mass of each phase [kg]
    per_pair : always ``pair granular`` with per-pair restitution. The plane-shear cell needs
        it even for one phase: a grain against a plate grain has m* = m (frozen or rigid
        plate), against another grain m / 2, and gran/hooke/history's one damping rate per
        unit mass would give the grain-plate pairs e = 0.48 instead of 0.6.
    """
    spec = law.spec
    if spec.normal != "hooke" or spec.tangential != "linear_history":
        raise InputError("engine.contact.normal", spec.normal, "'hooke' with the lammps backend")
    if spec.mew_r > 0:
        raise InputError("engine.contact.mew_r", spec.mew_r, "0 with the lammps backend")
    if spec.clamp_normal:
        raise InputError("engine.contact.clamp_normal", True, "false with the lammps backend")
    n = law.n_phases
    k_n, k_t = law.k_n, spec.kt_factor * law.k_n
    same_e = np.allclose(law.restitution, law.restitution[0, 0], rtol=0, atol=0)
    same_mu = np.allclose(law.friction, law.friction[0, 0], rtol=0, atol=0)
    one_law = n == 1 or (same_e and same_mu and np.allclose(phase_mass, phase_mass[0]))
    if one_law and not per_pair:
        m_star = 0.5 * float(phase_mass[0])
        gamma_n = float(law.damp[0, 0]) * math.sqrt(k_n / m_star)
        return [f"pair_style gran/hooke/history {_f(k_n)} {_f(k_t)} {_f(gamma_n)} "
                f"{_f(spec.etat_factor * gamma_n)} {_f(law.friction[0, 0])} 1",
                "pair_coeff * *"]
    lines = ["pair_style granular"]
    for a in range(n):
        for b in range(a, n):
            lines.append(f"pair_coeff {a + 1} {b + 1} hooke {_f(k_n)} {_f(law.restitution[a, b])} "
                         f"tangential linear_history {_f(k_t)} {_f(spec.etat_factor)} "
                         f"{_f(law.friction[a, b])} damping coeff_restitution")
    return lines


def setup_commands(data_file: str | os.PathLike, pair_lines: list[str], *, dt: float,
                   skin: float) -> list[str]:
    """The set-up of a fully periodic triclinic box read from ``data_file`` (no run).

    Besides the system it defines the computes the protocol and the snapshots read:
    ``STRESS_SUM`` (sum of ``stress/atom``: yy, xy, i.e. ``-V sigma``), the contact number
    ``v_granmix_Z``, and for snapshots ``PAIR_LOCAL`` (per neighbour pair within r_i + r_j:
    distance, x_i - x_j, normal and tangential force on i) with ``PAIR_ATOMS`` (their atom IDs,
    the same loop, hence the same order).
    """
    return [
        "units si", "atom_style sphere", "atom_modify map array", "boundary p p p",
        "newton off", "comm_modify vel yes",
        f"read_data {os.fspath(data_file)}", "change_box all triclinic",
        *pair_lines,
        f"neighbor {_f(skin)} bin", "neigh_modify delay 0 every 1 check yes",
        f"timestep {_f(dt)}",
        "fix granmix_nve all nve/sphere",
        "compute granmix_satom all stress/atom NULL",
        f"compute {STRESS_SUM} all reduce sum c_granmix_satom[2] c_granmix_satom[4]",
        "compute granmix_nc all contact/atom", "compute granmix_ncs all reduce sum c_granmix_nc",
        "variable granmix_Z equal c_granmix_ncs/atoms",
        f"compute {PAIR_LOCAL} all pair/local dist dx dy dz fx fy fz p1 p2 p3 cutoff radius",
        f"compute {PAIR_ATOMS} all property/local patom1 patom2 cutoff radius",
        "thermo_style custom step v_granmix_Z", "thermo 1000000000", "thermo_modify norm no",
    ]


def id_ranges(ids) -> str:
    """LAMMPS ``group ID id`` arguments for a set of atom IDs: ``a:b`` ranges and singletons."""
    ids = np.unique(np.asarray(ids, dtype=np.int64))
    if len(ids) == 0:
        raise InputError("group ids", "none", "at least one atom")
    breaks = np.flatnonzero(np.diff(ids) != 1)
    starts = np.concatenate([[ids[0]], ids[breaks + 1]])
    ends = np.concatenate([ids[breaks], [ids[-1]]])
    return " ".join(f"{a}" if a == b else f"{a}:{b}" for a, b in zip(starts, ends, strict=True))


def plane_setup_commands(data_file: str | os.PathLike, pair_lines: list[str], *, dt: float,
                         skin: float, groups: dict, load: float, damping: float,
                         gravity) -> list[str]:
    """The set-up of the plane-shear cell read from ``data_file`` (no run).

    - ``boundary p s p``: periodic in x and z; in y the plates confine, the box shrink-wraps.
    - bottom plate ``BOTTOM``: no integrator, velocity zero, ``fix freeze`` (forces zeroed each
      step; the pair styles then take m* = m_grain against it, as granmix's infinite mass, and
      the fix's vector is the contact force on the plate).
    - top plate ``TOP``: ``fix rigid single``, x and z force and all torques off (x velocity
      stays as imposed by ``velocity``), y integrated with the contact force, the load
      ``load`` [N] (``fix addforce``, split over the members) and the damper ``-damping v_y``
      [kg/s] (``fix viscous``, gamma = damping / members): granmix's damped servo
      ``M dv_y/dt = F_y - P A - c v_y`` with M = the plate grains' mass. ``fix store/force``,
      defined before the load and the damper, keeps the contact force alone (``TOP_FORCE``).
    - grains ``FLOW``: ``fix nve/sphere``, ``fix gravity`` (granmix applies none to the plates).
    - plate-plate pairs are excluded from the neighbour lists (granmix leaves them out too).

    ``groups`` maps BOTTOM, TOP, TOP_FACE, BOTTOM_FACE to LAMMPS atom IDs.

    Departure from the numba engine: against a top-plate grain, LAMMPS' pair styles take
    m* = m M / (m + M) with M the rigid body's mass (``fix rigid``), where granmix takes m
    (infinite plate mass, docs/contact-law.md); the dashpot of those pairs is sqrt(M / (m + M))
    weaker: 1 % for a 48-grain plate, 0.1 % for 374. The bottom plate (``fix freeze``) has m* = m.
    """
    n_top = len(groups[TOP])
    g = np.asarray(gravity, dtype=np.float64)
    lines = [
        "units si", "atom_style sphere", "atom_modify map array", "boundary p s p",
        "newton off", "comm_modify vel yes",
        f"read_data {os.fspath(data_file)}",
        *(f"group {name} id {id_ranges(groups[name])}"
          for name in (BOTTOM, TOP, TOP_FACE, BOTTOM_FACE)),
        f"group granmix_plates union {BOTTOM} {TOP}",
        f"group {FLOW} subtract all granmix_plates",
        *pair_lines,
        f"neighbor {_f(skin)} bin", "neigh_modify delay 0 every 1 check yes",
        "neigh_modify exclude group granmix_plates granmix_plates",
        f"timestep {_f(dt)}",
        f"velocity {BOTTOM} set 0.0 0.0 0.0",
        f"fix {FREEZE} {BOTTOM} freeze",
        f"fix granmix_nve {FLOW} nve/sphere",
        f"fix granmix_store {TOP} store/force",
        f"fix granmix_load {TOP} addforce 0.0 {_f(load / n_top)} 0.0",
        f"fix {SERVO_DAMPER} {TOP} viscous {_f(damping / n_top)}",
        f"fix {RIGID} {TOP} rigid single force * off on off torque * off off off",
        f"compute {TOP_FORCE} {TOP} reduce sum f_granmix_store[1] f_granmix_store[2] "
        "f_granmix_store[3]",
        f"compute granmix_topy {TOP_FACE} reduce ave y",
        f"compute granmix_boty {BOTTOM_FACE} reduce ave y",
        f"compute granmix_bedvx {FLOW} reduce ave vx",
        f"compute granmix_topv {TOP} reduce ave vx vy vz",
        "compute granmix_nc all contact/atom",
        f"compute granmix_ncs {FLOW} reduce sum c_granmix_nc",
        f"variable granmix_Z equal c_granmix_ncs/count({FLOW})",
        f"compute {PAIR_LOCAL} all pair/local dist dx dy dz fx fy fz p1 p2 p3 cutoff radius",
        f"compute {PAIR_ATOMS} all property/local patom1 patom2 cutoff radius",
        "thermo_style custom step v_granmix_Z", "thermo 1000000000", "thermo_modify norm no",
    ]
    if np.any(g != 0.0):
        mag = float(np.linalg.norm(g))
        lines.insert(lines.index(f"fix {RIGID} {TOP} rigid single force * off on off torque * "
                                 "off off off"),
                     f"fix granmix_gravity {FLOW} gravity {_f(mag)} vector "
                     f"{_f(g[0] / mag)} {_f(g[1] / mag)} {_f(g[2] / mag)}")
    return lines


ATOM_COLUMNS = "id type radius mass x y z vx vy vz omegax omegay omegaz"


def write_snapshot_dumps(lmp, folder, k: int) -> None:
    """Snapshot ``k`` as text dumps (both cells): atoms sorted by id, and the touching pairs
    with their atom ids, in full precision; dumps.py reads them."""
    lmp.command(f"write_dump all custom {folder}/atoms.{k}.txt {ATOM_COLUMNS} "
                "modify sort id format float %.17g")
    lmp.command(f"write_dump all local {folder}/pairs.{k}.txt c_{PAIR_ATOMS}[1] "
                f"c_{PAIR_ATOMS}[2] c_{PAIR_LOCAL}[*] modify format float %.17g")
