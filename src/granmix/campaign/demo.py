"""``granmix demo``: a small real monodisperse sweep to a fitted mu(I) and figures.

About 1100 grains of 5 mm (rho 1050, mu_p 0.53, e 0.6) in a 10 x 10 x 10 D43 Lees-Edwards box
at constant pressure P = 2 kPa (the wall-free bulk cell: it sets I exactly and needs no plates),
five inertial numbers from 0.02 to 0.5, then coarse graining, the mu(I) and phi(I) fits with 95 %
intervals, the figures, and a one-screen comparison with the paper. The plane-shear cell with
rough plates is one config key away (``cell.kind = "plane_shear"``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

from granmix.campaign.sweep import run_sweep
from granmix.config.sweep import SweepConfig
from granmix.rheology.model import MONODISPERSE

DEMO_INERTIAL_NUMBERS = [0.02, 0.05, 0.1, 0.2, 0.5]

DEMO_SWEEP = {
    "sweep": {"inertial_numbers": DEMO_INERTIAL_NUMBERS, "label": "demo mono 5 mm"},
    "seed": 7,
    "mixture": {"phase": [{"diameter_mm": 5.0, "density": 1050.0, "friction": 0.53,
                           "restitution": 0.6, "fraction": 1.0}]},
    "cell": {"kind": "lees_edwards", "length_x": 10.0, "length_z": 10.0, "bed_height": 10.0},
    "state": {"pressure": 2000.0},
    "protocol": {"compaction_time": 30.0, "ramp_strain": 0.2, "steady_window_strain": 1.0,
                 "steady_rel_tol": 0.05, "max_transient_strain": 3.0},
    "sampling": {"interval_strain": 0.05, "window_strain": 2.0},
}


def demo_sweep() -> SweepConfig:
    """The demo's sweep config (a normal sweep: ``granmix sweep`` runs the same)."""
    return SweepConfig.from_dict(json.loads(json.dumps(DEMO_SWEEP)), "demo")


def summary_table(fit: dict) -> Table:
    """Fitted parameters with 95 % intervals beside the paper's monodisperse values."""
    table = Table("parameter", "granmix demo (95 % CI)", "paper (5 mm)",
                  title="mu(I) = mu1 + (mu2 - mu1)/(1 + I0/I),  phi(I) = phic - a I^gamma")
    paper = MONODISPERSE.as_dict()
    for name in ("mu1", "mu2", "I0", "phic", "a", "gamma"):
        entry = fit.get(name) or {}
        value, ci = entry.get("value"), entry.get("ci95") or [None, None]
        if value is None:
            shown = "n/a"
        elif ci[0] is None:
            shown = f"{value:.4f}"
        else:
            shown = f"{value:.4f}  [{ci[0]:.4f}, {ci[1]:.4f}]"
        if entry.get("determined") is False:  # the data do not fix it (docs/fits.md)
            shown += "  not determined"
        table.add_row(name, shown, f"{paper[name]:.4f}")
    return table


def measured_table(results) -> Table:
    """The sweep's bulk measures, one row per run, with the run's warnings (not steady, I off
    its target, pressure error) in the last column."""
    cols = ["I", "I_stderr", "mu", "mu_stderr", "phi", "phi_stderr", "Theta"]
    data = Table(*cols, "warnings", title="measured (coarse grained, bulk, mean +- standard "
                                          "error)")
    for _, row in results.iterrows():
        flags = row.get("warnings") if isinstance(row.get("warnings"), str) else ""
        data.add_row(*[f"{row[c]:.4g}" if row[c] is not None else "n/a" for c in cols],
                     flags or "-")
    return data


def run_demo(out, *, workers: int | None = None, console: Console | None = None) -> dict:
    """Run the demo into ``out``; returns the fit dict (also in ``out/fit.json``)."""
    from granmix.figures import write_figures
    from granmix.figures.html_report import write_report
    from granmix.rheology.fits import fit_rheology
    from granmix.snapshots.atomic import atomic_write_json

    console = console or Console()
    out = Path(out)
    t0 = time.monotonic()
    console.print(f"granmix demo: {len(DEMO_INERTIAL_NUMBERS)} Lees-Edwards DEM runs of ~1100 "
                  f"grains (I = {', '.join(map(str, DEMO_INERTIAL_NUMBERS))}) into {out}")
    table = run_sweep(demo_sweep(), out, workers=workers)
    fit = fit_rheology(table)
    atomic_write_json(out / "fit.json", fit)
    paths = write_figures(table, {"demo mono 5 mm": fit}, out / "figures", formats=("png",))
    console.print(measured_table(table))
    console.print(summary_table(fit))
    console.print(f"wrote {out / 'fit.json'}, {out / 'results.csv'} and "
                  f"{len(paths)} figures in {out / 'figures'} "
                  f"({time.monotonic() - t0:.0f} s)")
    report = write_report([out], out / "report.html")
    console.print(f"wrote {report}: the whole demo on one page (opens offline in a browser)")
    return fit
