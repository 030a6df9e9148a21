"""The polydisperse shear-LE case of ``vs_lammps.py``: a 2-5 mm mixture, 50/50 by volume.

Problem (:class:`PolyShearLE`): about 4000 grains (3758 of 2 mm, 242 of 5 mm; the grain volume
is split 50/50 between the sizes), rho = 1050 kg/m^3, at the monodisperse case's state: phi =
0.58, gammadot = I sqrt(P / rho) / D43 with I = 0.01, P = 2 kPa, D43 = 3.5 mm. Contact law as
granmix's for a mixture (docs/contact-law.md): one k_n = 1e4 P D43 = 7e4 N/m for every pair,
k_t = 2/7 k_n, eta_n = 2 beta(e) sqrt(m* k_n) with each pair's own m* (e = 0.6), eta_t =
eta_n / 2, mu_p = 0.5; dt = t_c / 50 of the lightest pair (two 2 mm grains). Verlet skin 0.1
d_min in both engines.

LAMMPS runs ``pair granular`` (``hooke k_n e``, ``damping coeff_restitution``, ``tangential
linear_history k_t 0.5 mu``; :func:`granmix.campaign.backends.lammps.script.pair_commands`):
gran/hooke/history's single damping rate per unit mass cannot give e = 0.6 for small-small,
small-large and large-large pairs at once. Neighbours as the LAMMPS manual advises for a wide
size range: ``neighbor SKIN multi`` (one bin set and stencil per atom type, a collection each)
and ``comm_modify mode multi`` (ghosts per collection cutoff), ``neigh_modify delay 0 every 1
check yes``.

State: ``benchmarks/data/shear-le-poly-4000.data``, made by :func:`poly_state` (random grains
relaxed at phi 0.58, sheared 1.5 strain units by granmix); rebuilt when missing.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from granmix.campaign.bench import random_state
from granmix.campaign.bench.problem import ShearState
from granmix.setup.lammps_data import LammpsData, from_frame, write_lammps_data


@dataclass(frozen=True)
class PolyShearLE(ShearState):
    """Parameters of the polydisperse shear-LE case (SI units): the monodisperse case's state
    and contact parameters (:class:`granmix.campaign.bench.problem.ShearState`) with two sizes;
    derived values are properties.

    Attributes
    ----------
    d_small, d_large : grain diameters [m]
    large_fraction : share of the grain volume in large grains [-]
    n_target : about this many grains [-]
    kappa : k_n / (P D43) [-]
    skin_over_dmin : Verlet skin / d_small [-]
    """

    d_small: float = 2e-3
    d_large: float = 5e-3
    large_fraction: float = 0.5
    n_target: int = 4000
    kappa: float = 1e4
    skin_over_dmin: float = 0.1

    @property
    def mixture(self):
        """The granmix Mixture (phase 0 small, phase 1 large; LAMMPS types 1 and 2)."""
        from granmix.materials import Mixture, Phase

        phases = tuple(Phase(d, self.density, self.friction, self.restitution, name=name)
                       for d, name in ((self.d_small, "small"), (self.d_large, "large")))
        return Mixture(phases, (1.0 - self.large_fraction, self.large_fraction))

    @property
    def counts(self) -> tuple[int, int]:
        """(small, large) grain numbers: the volume split nearest to ``n_target`` grains."""
        per_large = (1.0 - self.large_fraction) / self.large_fraction * (
            self.d_large / self.d_small) ** 3  # small grains per large one
        n_large = round(self.n_target / (1.0 + per_large))
        return round(n_large * per_large), n_large

    @property
    def d43(self) -> float:
        """D43 = sum eps_i d_i [m] (volume-weighted mean diameter)."""
        return float(self.mixture.D43)

    @property
    def k_n(self) -> float:
        """k_n = kappa P D43 [N/m], one for every pair (docs/contact-law.md#stiffness)."""
        from granmix.engine import normal_stiffness

        return normal_stiffness(self.pressure, self.d43, self.kappa)

    @property
    def contact_time(self) -> float:
        """t_c of two small grains, the shortest contact [s] (docs/timestep.md)."""
        from granmix.engine.timestep import contact_duration
        from granmix.materials import damping_ratio

        m = self.density * math.pi * self.d_small**3 / 6.0
        return contact_duration(self.k_n, 0.5 * m, damping_ratio(self.restitution))

    @property
    def skin(self) -> float:
        """Verlet skin [m] of both engines."""
        return self.skin_over_dmin * self.d_small

    def law(self):
        """The compiled granmix contact law (default sub-models, as the monodisperse case)."""
        from granmix.engine import ContactLaw, compile_contact_law

        return compile_contact_law(ContactLaw(kt_factor=self.kt_fac, etat_factor=self.etat_fac),
                                   self.mixture, self.k_n)


def make_poly_simulation(data: LammpsData, problem: PolyShearLE, *, threads: int = 1,
                         integrator: str = "euler", skin: float | None = None):
    """A granmix Simulation of the case from ``data`` (phase = LAMMPS type - 1); the signature
    of :func:`granmix.campaign.bench.make_simulation`, for ``time_engine(make=...)``."""
    from granmix.engine import Boundary, Simulation, State

    state = State.from_arrays(data.wrapped_position(), data.radius, mass=data.mass,
                              phase=(data.types - 1).astype(np.int32), velocity=data.velocity,
                              omega=data.omega, ids=data.ids)
    boundary = Boundary(data.lo, data.hi, y="lees_edwards", shear_rate=problem.shear_rate,
                        xy_offset=float(data.tilt[0]))
    return Simulation(state, boundary, problem.law(), dt=problem.dt, integrator=integrator,
                      skin=problem.skin if skin is None else skin, threads=threads)


def contact_pressure(sim) -> float:
    """Contact part of the pressure, P = -(1/3V) sum_c f_c . b_c [Pa] (f on i, b = x_j - x_i;
    compression positive), the quantity LAMMPS' ``stress/atom NULL pair`` sums to."""
    frame = sim.frame()
    c = frame.contacts
    volume = float(np.prod(sim.boundary.hi - sim.boundary.lo))
    return -float(np.einsum("ij,ij->", c.force, c.branch)) / (3.0 * volume)


def sample_granmix(data: LammpsData, problem: PolyShearLE, *, steps: int, samples: int = 20,
                   threads: int = 1) -> dict:
    """Mean and standard deviation of the contact pressure and of Z (the engine's count) over
    ``samples`` instants ``steps / samples`` apart, from ``data``: the state the timing runs."""
    sim = make_poly_simulation(data, problem, threads=threads)
    p, z = [], []
    every = max(1, steps // samples)

    def record(s):
        p.append(contact_pressure(s))
        z.append(s.mean_contact_number())

    sim.run(every * samples, callback=record, every=every)
    return {"P_mean": float(np.mean(p)), "P_std": float(np.std(p)),
            "Z_mean": float(np.mean(z)), "Z_std": float(np.std(z)), "samples": len(p),
            "sample_steps": every * samples}


def lammps_commands(problem: PolyShearLE, data_file: str | os.PathLike, *,
                    newton: str = "off") -> list[str]:
    """The LAMMPS set-up of the case (no run): ``pair granular`` per type pair, ``neighbor
    multi`` with ``comm_modify mode multi``, and the contact pressure ``v_P`` [Pa] and contact
    number ``v_Z`` the sampling run averages."""
    from granmix.campaign.backends.lammps.script import pair_commands

    masses = np.array([p.mass for p in problem.mixture.phases])
    return [
        "units si", "atom_style sphere", "atom_modify map array", "boundary p p p",
        f"newton {newton}",
        # neighbor multi first: LAMMPS refuses comm mode multi without multi neighbour lists
        f"neighbor {problem.skin!r} multi", "comm_modify mode multi vel yes",
        f"read_data {os.fspath(data_file)}",
        *pair_commands(problem.law(), masses, per_pair=True),
        "neigh_modify delay 0 every 1 check yes",
        f"timestep {problem.dt!r}",
        "fix integrate all nve/sphere",
        f"fix shear all deform 1 xy erate {problem.shear_rate!r} remap v flip yes",
        "compute ncontact all contact/atom", "compute zsum all reduce sum c_ncontact",
        "variable Z equal c_zsum/atoms", "variable xy equal xy",
        "compute spair all stress/atom NULL pair",
        "compute ssum all reduce sum c_spair[1] c_spair[2] c_spair[3]",
        "variable P equal -(c_ssum[1]+c_ssum[2]+c_ssum[3])/(3.0*vol)",
        "thermo_style custom step c_zsum", "thermo 1000000000", "thermo_modify norm no",
    ]


def lammps_sample_run(steps: int, samples: int = 20) -> dict:
    """An untimed LAMMPS run after the timed ones: ``v_P`` and ``v_Z`` averaged over
    ``samples`` instants (``fix ave/time``), reported as ``Pmean`` and ``Zmean``."""
    every = max(1, steps // samples)
    return {"label": "sample", "steps": every * samples, "report": ["Z", "Pmean", "Zmean"],
            "pre": ["timer timeout off",
                    f"fix pav all ave/time {every} 1 {every} v_P v_Z ave running",
                    "variable Pmean equal f_pav[1]", "variable Zmean equal f_pav[2]"]}


def poly_state(problem: PolyShearLE, target: Path, *, strain: float = 1.5, seed: int = 2026,
               threads: int = 1, log=print) -> LammpsData:
    """Build the case's state: the grains placed at random at phi and relaxed
    (:func:`granmix.campaign.bench.random_state`), sheared ``strain`` units by granmix, written
    to ``target``. Logs Z and the contact pressure every 0.25 strain (the state is steady when
    they stop drifting)."""
    n_small, n_large = problem.counts
    diameter = np.concatenate([np.full(n_small, problem.d_small), np.full(n_large,
                                                                          problem.d_large)])
    data = random_state(len(diameter), problem, seed=seed, diameter=diameter)
    sim = make_poly_simulation(data, problem, threads=threads)
    every = int(math.ceil(0.25 * problem.steps_per_strain))

    def report(s):
        log(f"# poly state: strain {s.box_strain:.2f} Z {s.mean_contact_number():.2f} "
            f"P_contact {contact_pressure(s):.0f} Pa")

    sim.run(int(math.ceil(strain / 0.25)) * every, callback=report, every=every)
    out = from_frame(sim.frame(), comment=(
        f"granmix shear-LE poly: {n_small} x {problem.d_small} m + {n_large} x "
        f"{problem.d_large} m, phi {problem.phi}, random (seed {seed}), sheared {strain}"))
    target.parent.mkdir(parents=True, exist_ok=True)
    part = target.with_name(target.name + ".part")
    write_lammps_data(part, out)
    part.replace(target)  # atomic: an interrupted build leaves no half file
    return out
