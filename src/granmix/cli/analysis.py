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


def _shown(name: str, entry: dict | None) -> str:
    if entry is None:
        return f"{name:>6} = not fitted"
    ci = entry.get("ci95") or [None, None]
    interval = f"[{ci[0]:.4g}, {ci[1]:.4g}]" if None not in ci else "[no interval: on a bound]"
    flag = "" if entry.get("determined", True) else "  NOT DETERMINED"
    return f"{name:>6} = {entry['value']:.4g} {interval}{flag}"


@app.command()
def fit(
    sweep_dir: Path = typer.Argument(..., help="A sweep folder (with results.parquet)."),
    include_unsteady: bool = typer.Option(
        False, "--include-unsteady",
        help="Also fit runs with warnings (not steady, I > 20 % off target, P error > 1 %)."),
    collapse_with: list[Path] = typer.Option(
        None, "--collapse-with",
        help="More run, sweep or campaign folders (other geometries) whose points join this "
             "folder's in the collapse scatter table (repeatable; docs/collapse.md)."),
):
    """Fit mu(I), phi(I) and the scaling laws: DIR/fit.json.

    Each law is fitted when the data allow it; a parameter whose 95 % interval spans zero or
    is wider than its value is marked NOT DETERMINED (docs/batch.md).
    """
    from granmix.core.errors import GranmixError
    from granmix.rheology.fits import fit_rheology
    from granmix.rheology.quality import flagged
    from granmix.snapshots.atomic import atomic_write_json

    table = _results_table(sweep_dir)
    bad = flagged(table) if not include_unsteady else None
    used = table if bad is None else table[~bad]
    names = list(table["job"][bad]) if bad is not None and "job" in table else []
    result = fit_rheology(used)
    result["include_unsteady"] = include_unsteady
    result["excluded_runs"] = names
    if result.get("mu1") is None and result.get("phic") is None:
        raise GranmixError("fit: neither mu(I) nor phi(I) could be fitted: "
                           + "; ".join(result["notes"]))
    result["collapse"] = _collapse_scatter([sweep_dir, *(collapse_with or [])],
                                           include_unsteady)
    atomic_write_json(sweep_dir / "fit.json", result)
    if names:
        typer.echo(f"left out ({len(names)} runs with warnings; --include-unsteady to fit "
                   f"them): {', '.join(names)}")
    typer.echo(f"fitted {result['n_points']} points, 95 % intervals:")
    for name in ("mu1", "mu2", "I0", "phic", "a", "gamma"):
        typer.echo(_shown(name, result.get(name)))
    for name in result["not_determined"]:
        if "." in name:
            typer.echo(f"NOT DETERMINED: {name}")
    for note in result["notes"]:
        typer.echo(f"note: {note}")
    _show_collapse(result["collapse"])
    typer.echo(f"wrote {sweep_dir / 'fit.json'}")


@app.command()
def compare(
    sweep_dir: Path = typer.Argument(..., help="The sweep folder whose points are compared."),
    reference: Path = typer.Option(..., "--reference", "-r",
                                   help="The sweep folder whose fitted curves they are set "
                                        "against."),
    include_unsteady: bool = typer.Option(
        False, "--include-unsteady",
        help="Also compare runs with warnings (not steady, I > 20 % off target, P error > 1 %); "
             "the reference's flagged runs are left out either way."),
):
    """Set a sweep's mu(I), phi(I) points against another sweep's fitted curves (eqs. 8-9) at
    their measured I, with combined errors: DIR/agreement.json (docs/batch.md#comparing-two-sweeps).
    """
    from granmix.rheology.curve_agreement import agreement_table, curve_agreement
    from granmix.rheology.quality import flagged
    from granmix.snapshots.atomic import atomic_write_json

    table, ref = _results_table(sweep_dir), _results_table(reference)
    left_out = []
    if not include_unsteady:
        bad = flagged(table)
        left_out = [str(j) for j in (table["job"] if "job" in table.columns
                                     else table.index)[bad]]
        table = table[~bad]
    result = curve_agreement(table, ref[~flagged(ref)])
    result.update(reference=str(reference), include_unsteady=include_unsteady,
                  excluded_runs=left_out)
    atomic_write_json(sweep_dir / "agreement.json", result)
    if left_out:
        typer.echo(f"left out ({len(left_out)} runs with warnings; --include-unsteady to "
                   f"compare them): {', '.join(left_out)}")
    for line in agreement_table(result):
        typer.echo(line)
    typer.echo(f"wrote {sweep_dir / 'agreement.json'}")


def _collapse_scatter(folders: list[Path], include_flagged: bool) -> dict | None:
    """The scatter of each geometry about the paper's cubics (docs/collapse.md): the points of
    the fitted folder's finished runs and of the --collapse-with folders; None when there
    are none (a fitted folder with a results table only, and no other folder)."""
    from granmix.rheology.collapse import collapse_points, collapse_scatter

    if not any((folders[0] / sub).is_dir() for sub in ("runs", "sweeps")):
        folders = folders[1:]
    if not folders:
        return None
    return collapse_scatter(collapse_points(folders), include_flagged=include_flagged)


def _show_collapse(collapse: dict | None) -> None:
    if not collapse:
        return
    typer.echo("collapse: scatter about the paper's cubics, eq. (34) ln(mu Theta^1/6) and "
               "eq. (35) ln(mu Theta^1/6 / phi^2)")
    typer.echo(f"{'geometry':<13}{'sizes':<8}{'law':<11}{'n':>6}{'rms ln':>9}{'in 5 %':>8}"
               f"{'in 15 %':>9}")
    for r in collapse["rows"]:
        if not r["n"]:
            continue
        typer.echo(f"{r['geometry']:<13}{r['dispersity']:<8}{r['law']:<11}{r['n']:>6}"
                   f"{r['rms_ln']:>9.3f}{r['within_5pct']:>8.0%}{r['within_15pct']:>9.0%}")
    if collapse["left_out_flagged"]:
        typer.echo(f"collapse: {collapse['left_out_flagged']} points of runs with warnings "
                   "left out (--include-unsteady counts them)")


@app.command()
def figures(
    sweep_dirs: list[Path] = typer.Argument(
        ..., help="One or several sweep folders, or one run folder."),
    out: Path = typer.Option(None, "--out", "-o", help="Figure folder (default: DIR/figures)."),
    coefficients: Path = typer.Option(None, "--coefficients", "-c",
                                      help="A calibration file: its curves beside the paper's "
                                           "(campaign folders; default DIR/coefficients.toml "
                                           "when present)."),
    collapse: bool = typer.Option(
        False, "--collapse", help="Draw the three-geometry collapse (paper Fig. 9) of all "
                                  "the folders' runs: collapse_fig9.png/.pdf "
                                  "(docs/collapse.md)."),
    nonlocal_fit: Path = typer.Option(
        None, "--nonlocal", help="A fit.json of granmix fit (a simple-shear sweep): draw each "
                                 "gravity run's measured shear rate against the local mu(I) "
                                 "law's (docs/collapse.md)."),
):
    """Draw mu(I), phi(I), parity and scaling figures of sweeps (PNG and PDF), the profiles of
    one run, or a campaign's figures.

    A campaign folder (campaign.parquet) gets the campaign figures: per family, parity, both
    scalings, with the paper's and the calibrated curves (docs/calibration.md)."""
    from granmix.cli.calibrate import campaign_figures, is_campaign

    if collapse or nonlocal_fit is not None:
        for path in _geometry_figures(sweep_dirs, out, collapse, nonlocal_fit):
            typer.echo(str(path))
        return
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


def _geometry_figures(folders: list[Path], out: Path | None, collapse: bool,
                      nonlocal_fit: Path | None) -> list[Path]:
    """``granmix figures DIR... --collapse`` and ``--nonlocal FIT``: docs/collapse.md."""
    from granmix.figures.collapse import write_collapse_figure, write_nonlocal_figures
    from granmix.rheology.collapse import collapse_points
    from granmix.rheology.nonlocal_check import law_of_fit

    out = out or folders[0] / "figures"
    paths = []
    if collapse:
        points = collapse_points(folders)
        if not len(points):
            raise InputError("DIR", ", ".join(map(str, folders)),
                             "runs with usable points (finite I, mu, phi, Theta > 0)")
        paths += write_collapse_figure(points, out)
    if nonlocal_fit is not None:
        try:
            fit_json = json.loads(Path(nonlocal_fit).read_text())
        except (OSError, ValueError) as exc:
            raise InputError("--nonlocal", str(nonlocal_fit),
                             f"a readable fit.json of granmix fit ({exc})") from None
        paths += write_nonlocal_figures(folders, law_of_fit(fit_json), out)
    return paths
