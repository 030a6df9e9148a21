"""Local volume-mean diameter of each analysed bin of a size-mixture bed, against the bed's D43
that granmix cg uses in I = |gammadot| D43 / sqrt(P / rho_s) (docs/measures.md#inertial-number).

D43(y) = sum_p phi_p(y) d_p / sum_p phi_p(y) (= sum d^4 / sum d^3 of the grains the kernel
weights at y), from each run's profiles.nc (phase_phi) and run.json (the phases' diameters).
Prints per run: the analysed bins, min/max of D43(y)/D43, and the largest |ln| shift it would
make in I (a shift ln(D43(y)/D43) of ln I).

    python local_d43.py SWEEP_FOLDER...

needs each run's profiles.nc, which is not committed: run it on the folders the README's
granmix sweep commands write."""
import json
import sys
from pathlib import Path

import numpy as np
import xarray as xr

for sweep in sys.argv[1:]:
    for run in sorted(Path(sweep, "runs").glob("*/")):
        if not (run / "profiles.nc").exists():
            continue
        meta = json.loads((run / "run.json").read_text())
        d = np.array([p["diameter_mm"] for p in meta["config"]["mixture"]["phase"]]) * 1e-3
        ds = xr.open_dataset(run / "profiles.nc")
        mask = ds["analysed"].values.astype(bool)
        pphi = ds["phase_phi"].values[:, mask]
        local = (pphi * d[:, None]).sum(0) / pphi.sum(0)
        ratio = local / meta["D43"]
        small = pphi[0] / pphi.sum(0)
        print(f"{sweep.rstrip('/').split('/')[-1]} {run.name}: {mask.sum()} bins, "
              f"D43(y)/D43 {ratio.min():.3f}-{ratio.max():.3f}, small-grain share "
              f"{small.min():.2f}-{small.max():.2f} (bottom {small[0]:.2f}, top {small[-1]:.2f}), "
              f"max |ln shift| of I {np.abs(np.log(ratio)).max():.3f}")
