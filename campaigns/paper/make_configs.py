"""Write the paper's campaign (docs/model.md#the-papers-campaign) as sweep configs, one TOML
file per set.

Run from the repository root: ``python campaigns/paper/make_configs.py``. Each file is a normal
``granmix sweep`` config: the paper's plane-shear cell (rough plates, two layers), P = 2 kPa,
22 top-plate speeds log-spaced from 1e-4 to 32 m/s, mixtures 50/50 (or 1/3 each) by volume.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import tomli_w

HERE = Path(__file__).resolve().parent
SPEEDS = [float(f"{v:.4g}") for v in np.geomspace(1e-4, 32.0, 22)]


def phase(d_mm=5.0, rho=1050.0, mu=0.53, frac=1.0):
    return {"diameter_mm": d_mm, "density": rho, "friction": mu, "restitution": 0.6,
            "fraction": frac}


def sweep(label, phases, gravity="none", normalise=False):
    return {
        "sweep": {"top_speeds": SPEEDS, "label": label},
        "seed": 1,
        "mixture": {"phase": phases, "normalise": normalise},
        "cell": {"kind": "plane_shear", "length_x": 10.0, "length_z": 10.0,
                 "bed_height": 20.0, "plate_layers": 2, "gravity": gravity},
        "state": {"pressure": 2000.0},
        "protocol": {"compaction_time": 30.0, "ramp_strain": 0.2,
                     "steady_window_strain": 1.0, "max_transient_strain": 10.0},
        "sampling": {"interval_strain": 0.05, "window_strain": 3.0},
    }


def campaign() -> dict[str, dict]:
    sets: dict[str, dict] = {}
    for rho in (500.0, 1050.0, 2500.0):
        sets[f"1a_density_{rho:g}"] = sweep(f"rho {rho:g}", [phase(rho=rho)])
    for d in (1.75, 2.0, 3.0, 4.0, 5.0):
        sets[f"1b_diameter_{d:g}mm"] = sweep(f"d {d:g} mm", [phase(d_mm=d)])
    for mu in (0.09, 0.25, 0.8):
        sets[f"1c_friction_{mu:g}"] = sweep(f"mu_p {mu:g}", [phase(mu=mu)])
    for a, b in ((1050.0, 2500.0), (500.0, 1050.0), (500.0, 2500.0)):
        sets[f"1d_density_{a:g}-{b:g}"] = sweep(
            f"rho {a:g}-{b:g}", [phase(rho=a, frac=0.5), phase(rho=b, frac=0.5)])
    for a, b in ((0.09, 0.53), (0.25, 0.53), (0.53, 0.8), (0.25, 0.8)):
        sets[f"1e_friction_{a:g}-{b:g}"] = sweep(
            f"mu_p {a:g}-{b:g}", [phase(mu=a, frac=0.5), phase(mu=b, frac=0.5)])
    for small in (1.75, 2.0, 3.0, 4.0):
        sets[f"2a_bidisperse_{small:g}-5mm"] = sweep(
            f"{small:g}-5 mm", [phase(d_mm=small, frac=0.5), phase(d_mm=5.0, frac=0.5)])
    for sizes in ((5.0, 3.0, 2.0), (5.0, 4.0, 2.0)):
        name = "-".join(f"{s:g}" for s in sizes)
        sets[f"2b_tridisperse_{name}mm"] = sweep(
            f"{name} mm", [phase(d_mm=s, frac=1.0) for s in sizes], normalise=True)
    geometry_mixtures = {
        "mono_5mm": [phase()],
        "bi_2-5mm": [phase(d_mm=2.0, frac=0.5), phase(d_mm=5.0, frac=0.5)],
        "tri_2-3-5mm": [phase(d_mm=s, frac=1.0) for s in (2.0, 3.0, 5.0)],
    }
    for gravity, tag in (("vertical", "gravity"), ("slope", "slope60")):
        for name, phases in geometry_mixtures.items():
            sets[f"3_{tag}_{name}"] = sweep(f"{name} {tag}", phases, gravity=gravity,
                                            normalise=len(phases) == 3)
    return sets


def main() -> None:
    for name, data in campaign().items():
        (HERE / f"{name}.toml").write_text(
            "# The paper's campaign (docs/model.md#the-papers-campaign), by make_configs.py\n"
            + tomli_w.dumps(data))


if __name__ == "__main__":
    main()
