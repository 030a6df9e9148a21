"""Synthetic results tables from the paper's laws with noise (for the figure tests and for
looking at the figures): mu, phi from eqs. (8)-(9) of a mixture, Theta from the modified
scaling (eq. 35) solved for Theta, standard errors as a block-averaged sweep would give."""

import numpy as np
import pandas as pd

from granmix.materials.mixture import Mixture
from granmix.materials.phase import Phase
from granmix.rheology.model import mixture_params, modified_scaling

MONO = Mixture.monodisperse()
BIDISPERSE = Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5))


def sweep(mixture: Mixture, label: str, *, n=14, I_range=(1e-3, 1.0), seed=0,
          rel_mu=0.02, abs_phi=0.002, rel_theta=0.05) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    I = np.logspace(np.log10(I_range[0]), np.log10(I_range[1]), n)
    law = mixture_params(mixture)
    mu, phi = law.mu(I), law.phi(I)
    Theta = (phi**2 * modified_scaling(I) / mu) ** 6.0
    s_mu, s_phi, s_theta, s_I = rel_mu * mu, np.full(n, abs_phi), rel_theta * Theta, 0.01 * I
    return pd.DataFrame({
        "label": label,
        "I": I + s_I * rng.standard_normal(n), "I_stderr": s_I,
        "mu": mu + s_mu * rng.standard_normal(n), "mu_stderr": s_mu,
        "phi": phi + s_phi * rng.standard_normal(n), "phi_stderr": s_phi,
        "Theta": Theta * np.exp(rel_theta * rng.standard_normal(n)), "Theta_stderr": s_theta,
    })


def two_sweeps() -> tuple[pd.DataFrame, dict[str, Mixture]]:
    table = pd.concat([sweep(MONO, "mono 5 mm", seed=1),
                       sweep(BIDISPERSE, "bidisperse 2-5 mm", seed=2)], ignore_index=True)
    return table, {"mono 5 mm": MONO, "bidisperse 2-5 mm": BIDISPERSE}
