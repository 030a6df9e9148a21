"""Paper / granmix ratios of mu and Theta, and the phi difference, on the validation sweep.

Usage:

    .venv/bin/python campaigns/investigation/validation_ratios.py \
        campaigns/validation/results/mono_5mm_lees_edwards/results.csv \
        --out campaigns/investigation/results/validation_ratios.csv

Paper mu(I), phi(I): eqs. (8)-(15) (monodisperse mu_p = 0.53); paper Theta at matched I: the
paper's scalings solved for Theta with the paper's own mu(I), phi(I) (eq. 34: ``Theta_KK``,
eq. 35: ``Theta_mod``). Each granmix value is taken at its own measured I.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from granmix.rheology.model import (
    MONODISPERSE,
    SCALING_EXPONENT,
    kim_kamrin_scaling,
    modified_scaling,
)


def ratios(table: pd.DataFrame) -> pd.DataFrame:
    I = table["I"].to_numpy()
    p = MONODISPERSE
    mu_p, phi_p = p.mu(I), p.phi(I)
    theta_kk = (kim_kamrin_scaling(I) / mu_p) ** (1 / SCALING_EXPONENT)
    theta_mod = (modified_scaling(I) * phi_p**2 / mu_p) ** (1 / SCALING_EXPONENT)
    out = pd.DataFrame({
        "I": I, "mu": table["mu"], "mu_stderr": table["mu_stderr"], "mu_paper": mu_p,
        "mu_ratio_paper_over_granmix": mu_p / table["mu"],
        "mu_3d_ratio": mu_p / table["mu_3d"], "tau_over_P_ratio": mu_p / table["tau_over_P"],
        "phi": table["phi"], "phi_paper": phi_p, "phi_paper_minus_granmix": phi_p - table["phi"],
        "Theta": table["Theta"], "Theta_paper_kk": theta_kk, "Theta_paper_mod": theta_mod,
        "Theta_ratio_granmix_over_paper_kk": table["Theta"] / theta_kk,
        "T_over_gd2": table["Theta"] / I**2, "T_over_gd2_paper_kk": theta_kk / I**2,
    })
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    out = ratios(pd.read_csv(args.results))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    out.to_csv(args.out, index=False, float_format="%.5g")
    print(out.to_string(index=False, float_format=lambda v: f"{v:.4g}"))


if __name__ == "__main__":
    main()
