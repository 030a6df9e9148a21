"""numba against LAMMPS on identical state points: the reduced campaign's rows (numba) beside
the engine-check campaign's (LAMMPS), with z = (a - b) / sqrt(sa^2 + sb^2) for mu and phi and
the Theta ratio (docs/fidelity-mu.md).

    python campaigns/investigation/engine_table.py REDUCED_DIR ENGINE_CHECK_DIR > table.md
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd


def engine_table(reduced: Path, check: Path) -> pd.DataFrame:
    numba = pd.read_csv(reduced / "campaign.csv")
    lammps = pd.read_csv(check / "campaign.csv")
    lammps["sweep_config"] = lammps["sweep_config"].str.removesuffix("_lammps")
    key = ["sweep_config", "target_inertial_number"]
    for t in (numba, lammps):
        t["target_inertial_number"] = t["target_inertial_number"].round(6)
    both = lammps.merge(numba, on=key, suffixes=("_lammps", "_numba"))
    for q in ("mu", "phi"):
        both[f"z_{q}"] = (both[f"{q}_numba"] - both[f"{q}_lammps"]) / np.hypot(
            both[f"{q}_stderr_numba"], both[f"{q}_stderr_lammps"])
    both["Theta_numba_over_lammps"] = both["Theta_numba"] / both["Theta_lammps"]
    return both


def markdown(both: pd.DataFrame) -> str:
    lines = ["| set | I target | mu numba | mu LAMMPS | z | phi numba | phi LAMMPS | z | "
             "Theta numba / LAMMPS |", "|---|---|---|---|---|---|---|---|---|"]
    for _, r in both.iterrows():
        lines.append(
            f"| {r['sweep_config']} | {r['target_inertial_number']:.3g} | "
            f"{r['mu_numba']:.4f} +- {r['mu_stderr_numba']:.4f} | "
            f"{r['mu_lammps']:.4f} +- {r['mu_stderr_lammps']:.4f} | {r['z_mu']:+.1f} | "
            f"{r['phi_numba']:.4f} +- {r['phi_stderr_numba']:.4f} | "
            f"{r['phi_lammps']:.4f} +- {r['phi_stderr_lammps']:.4f} | {r['z_phi']:+.1f} | "
            f"{r['Theta_numba_over_lammps']:.2f} |")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown(engine_table(Path(sys.argv[1]), Path(sys.argv[2]))))
