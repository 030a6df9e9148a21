"""Write the engine-check sweeps: state points of the reduced campaign (granmix campaign
campaigns/paper --profile reduced) rerun on the LAMMPS backend, so numba and LAMMPS are set side
by side on identical configs (the same seed, box, protocol and sampling; docs/fidelity-mu.md).

    python campaigns/investigation/make_engine_check.py campaigns/investigation/engine_check
    granmix campaign campaigns/investigation/engine_check --out inv/engine_check --workers 1

With ``--density`` it writes the density check instead: the 500-2500 mixture and the rho 1050
grains at the reduced campaign's two inertial numbers >= 0.1, in its four realisations and
12-strain windows, on LAMMPS: is the mixture's lower mu (docs/fidelity.md, density collapse)
the contact model's or numba's?

    python campaigns/investigation/make_engine_check.py \
        campaigns/investigation/density_check --density
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import tomli_w

from granmix.campaign.profiles import REDUCED_I, apply_profile
from granmix.config.sweep import load_sweep_config

PAPER = Path(__file__).resolve().parents[1] / "paper"
GRID = np.geomspace(REDUCED_I["start"], REDUCED_I["stop"], REDUCED_I["num"])
# (paper config, indices into the reduced grid): three I of the monodisperse 5 mm set, one of
# a friction mixture and one of a size mixture.
CHECKS = (("1a_density_1050", (2, 3, 4)), ("1e_friction_0.25-0.8", (3,)),
          ("2a_bidisperse_2-5mm", (3,)))
DENSITY_CHECKS = (("1a_density_1050", (4, 5)), ("1d_density_500-2500", (4, 5)))


def main(out: Path, checks=CHECKS) -> None:
    out.mkdir(parents=True, exist_ok=True)
    for stem, picks in checks:
        reduced, _ = apply_profile(load_sweep_config(PAPER / f"{stem}.toml"), "reduced")
        base = dict(reduced.base)
        label = (reduced.sweep.label or stem) + " (LAMMPS)"
        sweep = {"inertial_numbers": [float(GRID[k]) for k in picks], "label": label}
        # the reduced profile's per-point windows and replicas, for the points kept
        for key in ("window_strains", "replicas"):
            per_point = getattr(reduced.sweep, key, None)
            if isinstance(per_point, list):
                sweep[key] = [per_point[k] for k in picks]
        cfg = {**base, "sweep": sweep}
        # LAMMPS runs fix nve/sphere and pair granular's rotated spring: the config names them
        # (the numba side keeps its defaults, so the check covers engine, integrator and
        # spring history together).
        engine = cfg.setdefault("engine", {})
        engine.update(backend="lammps", integrator="velocity_verlet")
        engine.setdefault("contact", {})["history"] = "projected"
        (out / f"{stem}_lammps.toml").write_text(
            f"# Engine check of {stem} (reduced profile), by make_engine_check.py\n"
            + tomli_w.dumps(cfg))


if __name__ == "__main__":
    main(Path(sys.argv[1]), DENSITY_CHECKS if "--density" in sys.argv[2:] else CHECKS)
