"""The LAMMPS input of a granmix Lees-Edwards bulk cell: contact law, box, integrator, computes.

Contact law (SPEC.md section 3) translated to LAMMPS:

- one phase-pair restitution (monodisperse, or ``contact.restitution`` given):
  ``pair_style gran/hooke/history k_n k_t gamma_n gamma_t xmu 1`` with the damping rates per
  unit effective mass, ``gamma_n = eta_n / m* = 2 beta sqrt(k_n / m*)`` [1/s] and
  ``gamma_t = etat_factor gamma_n``; ``k_t = kt_factor k_n``; ``dampflag = 1``. LAMMPS takes one
  gamma_n for every pair, so this is exact only when every pair has the same m* (one phase);
- otherwise ``pair_style granular`` with ``hooke k_n e_ab damping coeff_restitution`` and
  ``tangential linear_history k_t etat_factor mu_ab`` per type pair, which gives SPEC.md's
  eta_n = 2 sqrt(m* k_n) |ln e| / sqrt(pi^2 + ln^2 e) for every pair (slower).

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

# Names of the computes and fixes the protocol reads (see protocol.py).
STRESS_SUM = "granmix_ssum"  # sum over atoms of the per-atom stress (yy, xy) [Pa m^3], negated P
PAIR_LOCAL = "granmix_pl"
PAIR_ATOMS = "granmix_pp"


def _f(x: float) -> str:
    return repr(float(x))


def pair_commands(law, phase_mass: np.ndarray) -> list[str]:
    """``pair_style`` / ``pair_coeff`` lines for a compiled granmix law (hooke only).

    Parameters
    ----------
    law : granmix.engine CompiledLaw (k_n [N/m], friction, restitution, damp tables)
    phase_mass : (n_phases,) grain mass of each phase [kg]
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
    if n == 1 or (same_e and same_mu and np.allclose(phase_mass, phase_mass[0])):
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
