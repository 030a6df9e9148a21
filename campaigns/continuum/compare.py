"""DEM against continuum for one slope flow: draw the coarse-grained DEM velocity profile of a
run with the continuum profile from laws fitted in simple shear, and report the flow rates.

    python campaigns/continuum/compare.py RUN_DIR FIT_JSON OUT_DIR

RUN_DIR: a finished, coarse-grained run (run.json, profiles.nc); FIT_JSON: a ``granmix fit``
output of the same material in simple shear. Writes OUT_DIR/dem_vs_continuum.png and
OUT_DIR/comparison.json. The paper's closed-form laws are drawn too, for reference.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import xarray as xr

from granmix.continuum import from_fit, from_mixture
from granmix.figures.continuum import compare, plot_dem_vs_continuum
from granmix.figures.sweep_data import mixture_of
from granmix.snapshots.atomic import atomic_write_json


def main(run_dir: str, fit_json: str, out_dir: str) -> dict:
    run_dir, out = Path(run_dir), Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    run = json.loads((run_dir / "run.json").read_text())
    mixture = mixture_of(run["config"])
    with xr.open_dataset(run_dir / "profiles.nc", engine="h5netcdf") as ds:
        ds = ds.load()
    fitted = compare(ds, run, from_fit(fit_json, mixture))
    paper = compare(ds, run, from_mixture(mixture))
    fig = plot_dem_vs_continuum(ds, fitted, title="mono 5 mm, slope 60 deg, P = 500 Pa:",
                                extra={"paper's laws": paper["flow"]})
    fig.savefig(out / "dem_vs_continuum.png", dpi=150)
    result = {"run": str(run_dir), "fit": str(fit_json),
              "Q_dem": fitted["Q_dem"], "Q_continuum_fit": fitted["Q_continuum"],
              "relative_fit": fitted["relative"], "Q_continuum_paper": paper["Q_continuum"],
              "relative_paper": paper["relative"], "units": "m2 s-1 (per unit width)",
              "n_particles": run["n_particles"], "wall_time_s": run["wall_time"],
              "steady": run["steady"], "pressure_error": run["pressure_error"]}
    atomic_write_json(out / "comparison.json", result)
    return result


if __name__ == "__main__":
    print(json.dumps(main(*sys.argv[1:4]), indent=1))
