"""A synthetic campaign drawn from known laws with Gaussian noise: the self-check of
:func:`granmix.rheology.calibration.calibrate` (docs/calibration.md, "Synthetic recovery").

The design is the paper's campaign (sets 1a-1e, 2a, 2b): the same mixtures, ``n_points``
log-spaced inertial numbers per sweep. Each run's (mu, phi, Theta) is the laws' value plus noise
of the standard errors written beside it: relative ``mu_rel`` on mu, absolute ``phi_abs`` on
phi, relative ``theta_rel`` on Theta. Theta follows from the chosen scaling law solved for it:
Theta = (phi^2 f(I) / mu)^(1/p) (modified, eq. 35) or (f(I) / mu)^(1/p) (Kim-Kamrin, eq. 34).

The truth must be one set of curves: the paper's eqs. 10-15 and its friction law at
mu_p = 0.53 are two fits of the same grains that differ by their own noise (mu1 0.4607 against
0.4589), so :func:`synthetic_truth` takes the friction law at the reference friction as the
monodisperse parameters, and the paper's numbers for everything else.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from granmix.materials import Mixture, Phase
from granmix.rheology.calibration_table import mixture_descriptors
from granmix.rheology.model import (
    PAPER_FRICTION_LAW,
    SIZE_CORRECTIONS,
    Laws,
    mixture_params,
)

MM = 1e-3
# (label, [(diameter [mm], density [kg/m^3], friction [-], volume fraction [-]), ...])
PAPER_DESIGN: tuple[tuple[str, tuple[tuple[float, float, float, float], ...]], ...] = (
    ("rho 500", ((5, 500, 0.53, 1),)),
    ("rho 2500", ((5, 2500, 0.53, 1),)),
    ("d 2 mm", ((2, 1050, 0.53, 1),)),
    ("d 5 mm", ((5, 1050, 0.53, 1),)),
    ("mu_p 0.09", ((5, 1050, 0.09, 1),)),
    ("mu_p 0.25", ((5, 1050, 0.25, 1),)),
    ("mu_p 0.8", ((5, 1050, 0.8, 1),)),
    ("rho 500-2500", ((5, 500, 0.53, 0.5), (5, 2500, 0.53, 0.5))),
    ("mu_p 0.09-0.53", ((5, 1050, 0.09, 0.5), (5, 1050, 0.53, 0.5))),
    ("mu_p 0.25-0.8", ((5, 1050, 0.25, 0.5), (5, 1050, 0.8, 0.5))),
    ("1.75-5 mm", ((1.75, 1050, 0.53, 0.5), (5, 1050, 0.53, 0.5))),
    ("2-5 mm", ((2, 1050, 0.53, 0.5), (5, 1050, 0.53, 0.5))),
    ("3-5 mm", ((3, 1050, 0.53, 0.5), (5, 1050, 0.53, 0.5))),
    ("4-5 mm", ((4, 1050, 0.53, 0.5), (5, 1050, 0.53, 0.5))),
    ("5-3-2 mm", ((5, 1050, 0.53, 1 / 3), (3, 1050, 0.53, 1 / 3), (2, 1050, 0.53, 1 / 3))),
    ("5-4-2 mm", ((5, 1050, 0.53, 1 / 3), (4, 1050, 0.53, 1 / 3), (2, 1050, 0.53, 1 / 3))),
)


def synthetic_truth() -> Laws:
    """The paper's laws made one consistent truth (module docstring)."""
    return Laws(monodisperse=PAPER_FRICTION_LAW(0.53), friction=PAPER_FRICTION_LAW,
                size_corrections=dict(SIZE_CORRECTIONS), source="synthetic truth")


def design_mixture(phases) -> Mixture:
    return Mixture(tuple(Phase(name=str(k), diameter=d * MM, density=rho, friction=mu)
                         for k, (d, rho, mu, _) in enumerate(phases)),
                   tuple(f for *_, f in phases))


def synthetic_campaign(seed: int, *, laws: Laws | None = None, design=PAPER_DESIGN,
                       n_points: int = 10, I_range=(1e-3, 1.0), mu_rel: float = 0.01,
                       phi_abs: float = 0.0015, theta_rel: float = 0.04,
                       theta_law: str = "modified") -> pd.DataFrame:
    """One campaign table (:mod:`calibration_table` columns) drawn from ``laws``.

    Parameters
    ----------
    seed : int
        Seed of the noise (numpy default_rng).
    laws : Laws
        The truth (default :func:`synthetic_truth`); size mixtures use its size corrections
        with number-weighted delta and S, friction mixtures the volume-weighted friction law.
    theta_law : {"modified", "kim_kamrin"}
        Which scaling the Theta column obeys exactly (before noise).
    """
    laws = synthetic_truth() if laws is None else laws
    rng = np.random.default_rng(seed)
    I = np.geomspace(*I_range, n_points)
    L = np.log(I)
    columns: dict[str, list] = {}
    for label, phases in design:
        mix = design_mixture(phases)
        params = mixture_params(mix, phase_law="auto", laws=laws)
        mu, phi = params.mu(I), params.phi(I)
        if theta_law == "modified":
            f = np.exp(np.polyval(laws.modified_cubic, L))
            Theta = (phi**2 * f / mu) ** (1.0 / laws.scaling_exponent)
        else:
            f = np.exp(np.polyval(laws.kim_kamrin_cubic, L))
            Theta = (f / mu) ** (1.0 / laws.scaling_exponent)
        se_mu, se_phi, se_T = mu_rel * mu, np.full(n_points, phi_abs), theta_rel * Theta
        run = {"sweep": [label] * n_points, "I": I, "target_inertial_number": I,
               "mu": mu + se_mu * rng.standard_normal(n_points), "mu_stderr": se_mu,
               "phi": phi + se_phi * rng.standard_normal(n_points), "phi_stderr": se_phi,
               "Theta": Theta + se_T * rng.standard_normal(n_points), "Theta_stderr": se_T,
               **{k: [v] * n_points for k, v in mixture_descriptors(mix).items()}}
        for k, v in run.items():
            columns.setdefault(k, []).extend(list(v))
    return pd.DataFrame(columns)


def truth_coefficients(laws: Laws | None = None) -> dict[str, dict[str, float]]:
    """The true value of every coefficient a calibration reports, {law: {name: value}}."""
    laws = synthetic_truth() if laws is None else laws
    m = laws.monodisperse
    f = laws.friction
    out = {"monodisperse": m.as_dict(),
           "friction_law": dict(zip(
               ("mu1_A", "mu1_B", "mu1_k", "mu2", "I0_A", "I0_B",
                "phic_A", "phic_B", "phic_k", "a", "gamma_A", "gamma_B"),
               (*f.mu1, f.mu2, *f.I0, *f.phic, f.a, *f.gamma), strict=True)),
           "size_corrections": {
               f"{k}_{'C' if k in ('mu1', 'mu2', 'I0') else 'D'}{i + 1}": v[i]
               for k, v in laws.size_corrections.items() for i in range(3)},
           "scaling": {f"{law}_{n}": v for law, cubic in (
               ("kim_kamrin", laws.kim_kamrin_cubic), ("modified", laws.modified_cubic))
               for n, v in zip(("c3", "c2", "c1", "c0"), cubic, strict=True)}}
    return out
