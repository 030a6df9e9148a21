"""``granmix cg``, ``granmix fit`` and ``granmix figures``: post-processing of runs and sweeps."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from granmix.cli.app import app
from granmix.core.errors import InputError


def _results_table(folder: Path):
    import pandas as pd

    for name in ("results.parquet", "results.csv"):
        path = folder / name
        if path.exists():
            return pd.read_parquet(path) if name.endswith("parquet") else pd.read_csv(path)
    raise InputError("DIR", str(folder), "a sweep folder with results.parquet or results.csv "
                                         "(run granmix sweep first)")


@app.command()
def cg(
    run_dir: Path = typer.Argument(..., help="A run folder (with snapshots.h5)."),
    cutoff: float = typer.Option(None, help="Lucy cutoff [D43] (default: the run's, or 2)."),
    n_bins: int = typer.Option(None, help="Number of y bins."),
):
    """Coarse-grain a run: DIR/profiles.nc and DIR/summary.json."""
    from granmix.rheology.measures import coarse_grain_run

    _, summary = coarse_grain_run(run_dir, cutoff=cutoff, n_bins=n_bins)
    for k in ("mu", "phi", "I", "Theta", "P"):
        v = summary.get(k) or {}
        value, err = v.get("value"), v.get("stderr")
        shown = "n/a" if value is None else f"{value:.5g}"
        if value is not None and err is not None:
            shown += f" +- {err:.2g}"
        typer.echo(f"{k:>6} = {shown}")
    for ph in summary.get("phases") or []:  # a mixture: each phase's share (docs/phases.md)
        typer.echo(f"phase {ph['phase']}: concentration {ph['concentration']:.4f}, pressure "
                   f"share {ph['pressure_share']:.4f}, T {ph['T']:.3g} m^2/s^2")


@app.command()
def fit(
    sweep_dir: Path = typer.Argument(..., help="A sweep folder (with results.parquet)."),
):
    """Fit mu(I), phi(I) and the scaling laws: DIR/fit.json."""
    from granmix.rheology.fits import fit_rheology
    from granmix.snapshots.atomic import atomic_write_json

    result = fit_rheology(_results_table(sweep_dir))
    atomic_write_json(sweep_dir / "fit.json", result)
    typer.echo(json.dumps({k: result[k] for k in ("mu1", "mu2", "I0", "phic", "a", "gamma")
                           if k in result}, indent=1))


@app.command()
def figures(
    sweep_dirs: list[Path] = typer.Argument(
        ..., help="One or several sweep folders, or one run folder."),
    out: Path = typer.Option(None, "--out", "-o", help="Figure folder (default: DIR/figures)."),
    coefficients: Path = typer.Option(None, "--coefficients", "-c",
                                      help="A calibration file: its curves beside the paper's "
                                           "(campaign folders; default DIR/coefficients.toml "
                                           "when present)."),
):
    """Draw mu(I), phi(I), parity and scaling figures of sweeps (PNG and PDF), the profiles of
    one run, or a campaign's figures.

    A campaign folder (campaign.parquet) gets the campaign figures: per family, parity, both
    scalings, with the paper's and the calibrated curves (docs/calibration.md)."""
    from granmix.cli.calibrate import campaign_figures, is_campaign

    if len(sweep_dirs) == 1 and is_campaign(sweep_dirs[0]):
        for path in campaign_figures(sweep_dirs[0], out, coefficients):
            typer.echo(str(path))
        return
    if coefficients is not None:
        raise InputError("--coefficients", str(coefficients),
                         "with one campaign folder (granmix campaign), not sweep folders")
    import pandas as pd

    from granmix.figures import write_figures
    from granmix.figures.profiles import write_run_figures

    if len(sweep_dirs) == 1 and (sweep_dirs[0] / "profiles.nc").is_file():
        for p in write_run_figures(sweep_dirs[0], out):
            typer.echo(str(p))
        return

    tables, fits = [], {}
    for d in sweep_dirs:
        t = _results_table(d)
        if "label" not in t or t["label"].isna().all() or (t["label"] == "").all():
            t["label"] = d.name
        tables.append(t)
        fit_path = d / "fit.json"
        if fit_path.exists():
            fits[str(t["label"].iloc[0])] = json.loads(fit_path.read_text())
    out = out or sweep_dirs[0] / "figures"
    paths = write_figures(pd.concat(tables, ignore_index=True), fits, out)
    for p in paths:
        typer.echo(str(p))
