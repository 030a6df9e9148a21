"""The density check's table: mu and phi of the 500-2500 mixture minus those of the rho 1050
grains at the same target I, each point the mean of its realisations (error widened by their
disagreement, granmix.rheology.replicas), for the numba runs of the reduced campaign and the
LAMMPS runs of the density check (docs/fidelity-mu.md).

    python campaigns/investigation/density_table.py \
        campaigns/paper/results/reduced inv/density_check
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import pandas as pd

from granmix.rheology.replicas import combine_replicas

SETS = {"mixture": "1d_density_500-2500", "reference": "1a_density_1050"}


def points(folder: Path, stem: str) -> pd.DataFrame:
    table = pd.read_csv(folder / "sweeps" / stem / "results.csv")
    table = table[table["target_inertial_number"] >= 0.1].assign(sweep=stem)
    return combine_replicas(table).set_index("target_inertial_number")


def main(numba_dir: Path, lammps_dir: Path) -> None:
    print("| engine | target I | n runs | mu mixture | mu rho 1050 | difference | z "
          "| phi mixture | phi rho 1050 | difference | z |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for engine, folder, suffix in (("numba", numba_dir, ""), ("LAMMPS", lammps_dir, "_lammps")):
        mix, ref = (points(folder, SETS[k] + suffix) for k in ("mixture", "reference"))
        for target in sorted(set(mix.index) & set(ref.index)):
            a, b = mix.loc[target], ref.loc[target]
            cells = []
            for q in ("mu", "phi"):
                diff = a[q] - b[q]
                err = math.hypot(a[f"{q}_stderr"], b[f"{q}_stderr"])
                cells += [f"{a[q]:.4f} +- {a[q + '_stderr']:.4f}",
                          f"{b[q]:.4f} +- {b[q + '_stderr']:.4f}", f"{diff:+.4f}",
                          f"{diff / err:+.1f}"]
            n = f"{int(a.get('replicas', 1))} / {int(b.get('replicas', 1))}"
            print(f"| {engine} | {target:.3g} | {n} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
