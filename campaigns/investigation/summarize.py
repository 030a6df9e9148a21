"""Markdown tables of the convention study (the tables of docs/fidelity-mu.md).

Usage:

    .venv/bin/python campaigns/investigation/summarize.py campaigns/investigation/results

reads every ``conventions_<tag>.csv`` there and prints, per tag, one table of mu conventions and
one of Theta conventions: value [stderr] at each run's I, the paper's value, paper / granmix.
Theta also as (Theta_granmix / Theta_paper)^(1/6), the factor that enters the scaling laws.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pandas as pd

MU_ROWS = ("dev_2d/P_tr3", "dev_2d/P_2d", "dev_2d/P_yy", "dev_2d_full/P_tr3",
           "dev_2d_about_P3/P_tr3", "dev_3d/P_tr3", "von_mises/P_tr3", "tau_xy/P_tr3",
           "dev_2d/P_tr3 contact", "dev_2d/P_tr3 per_frame", "dev_2d/P_tr3 local_mean",
           "dev_2d/P_tr3 local_norm", "dev_3d/P_tr3 local_mean", "tau_xy/P_tr3 local_mean")
THETA_ROWS = ("T_tr3/P_tr3 slab", "T_2d/P_tr3 slab", "T_xx/P_tr3 slab", "T_yy/P_tr3 slab",
              "T_xx/P_yy slab", "T_tr3/P_tr3 slab rho_bulk", "T_tr3/P_tr3 affine",
              "T_xx/P_yy affine", "T_tr3/P_tr3 affine rho_bulk", "T_tr3/P_tr3 local_mean",
              "T_tr3/P_tr3 local_fields")


def table(t: pd.DataFrame, names, theta: bool) -> str:
    t = t.sort_values("I")
    jobs = list(dict.fromkeys(t["sweep"] + "/" + t["job"]))
    ref = "T_tr3/P_tr3 slab" if theta else "dev_2d/P_tr3"  # I of the default convention
    head = "| convention | " + " | ".join(
        f"I = {t[((t.sweep + '/' + t.job) == j) & (t.name == ref)]['I'].iloc[0]:.3g}"
        for j in jobs) + " |"
    lines = [head, "|---" * (len(jobs) + 1) + "|"]
    for name in names:
        cells = []
        for j in jobs:
            r = t[((t.sweep + "/" + t.job) == j) & (t.name == name)]
            if r.empty:
                cells.append("")
                continue
            r = r.iloc[0]
            if theta:
                f6 = (1 / r.ratio_paper_over_granmix) ** (1 / 6)
                cells.append(f"{r.value:.3g} / {r.paper:.3g}: x{1 / r.ratio_paper_over_granmix:.2g}"
                             f" (^1/6: {f6:.2f})")
            else:
                cells.append(f"{r.value:.3f} [{r.stderr:.3f}] / {r.paper:.3f}: "
                             f"{r.ratio_paper_over_granmix:.3f}")
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> None:
    folder = Path(sys.argv[1])
    for path in sorted(folder.glob("conventions_*.csv")):
        t = pd.read_csv(path)
        for (sweep, mu_p), g in t.groupby(["sweep", "mu_p"], sort=False):
            tag = path.stem.removeprefix("conventions_")
            print(f"\n### {tag}: {sweep} (mu_p = {mu_p})\n")
            print("mu: granmix [stderr] / paper at that I: paper / granmix\n")
            print(table(g[g.quantity == "mu"], MU_ROWS, theta=False))
            print("\nTheta: granmix / paper (eq. 34 at that I): granmix / paper "
                  "(and its 1/6 power)\n")
            print(table(g[g.quantity == "Theta"], THETA_ROWS, theta=True))


if __name__ == "__main__":
    main()
