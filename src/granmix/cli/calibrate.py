"""``granmix calibrate``: the paper's closed-form laws re-derived from a campaign."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from rich.console import Console
from rich.markup import escape

from granmix.cli.app import app
from granmix.core.errors import InputError

CAMPAIGN_TABLES = ("campaign.parquet", "campaign.csv")


def read_campaign_table(source: Path):
    """The campaign table of a ``granmix campaign`` folder, or a .parquet / .csv file."""
    import pandas as pd

    source = Path(source)
    candidates = [source] if source.is_file() else [source / n for n in CAMPAIGN_TABLES]
    for path in candidates:
        if path.is_file():
            return pd.read_parquet(path) if path.suffix == ".parquet" else pd.read_csv(path)
    raise InputError("DIR", str(source), "a campaign folder with campaign.parquet or "
                     "campaign.csv (granmix campaign), or such a file")


def _fmt(x) -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:.5g}"


def print_calibration(cal, console: Console) -> None:
    console.print(f"reference grains: mu_p = {cal.reference_friction}, "
                  f"rho = {cal.reference_density} kg/m^3; {cal.n_runs} runs, "
                  f"{cal.n_points} state points in {len(cal.sweeps)} sweeps")
    if cal.dropped_runs:
        console.print(f"[yellow]left out[/] (no finite I, mu or phi): "
                      f"{escape(', '.join(cal.dropped_runs))}")
    if cal.unsteady_runs:
        console.print(f"[yellow]not steady[/] (used, flagged in the file): "
                      f"{escape(', '.join(cal.unsteady_runs))}")
    for name, law in cal.laws_.items():
        # Law texts hold brackets ("[/ phi^2]"): escaped, not read as rich markup.
        console.print(f"[bold]{escape(name)}[/] ({escape(law.equations)}): "
                      f"{escape(law.status)}")
        if law.missing:
            console.print(f"  missing: {law.missing}", markup=False)
        for text in law.warnings():
            console.print(f"  [yellow]warning[/]: {escape(text)}")
        for k, entry in law.coefficients().items():
            lo, hi = entry["ci95"]
            console.print(f"  {k:16s} = {_fmt(entry['value']):>11s}  "
                          f"95 % [{_fmt(lo)}, {_fmt(hi)}]", markup=False)
        for y, groups in law.tests.items():
            if y == "mu_prediction":
                continue
            res = groups.get("all")
            if res:
                console.print(f"  {y}: chi2/n = {res['chi2_dof']:.3g} over {res['n']} points, "
                              f"p = {res['p_value']:.3g}")


@app.command()
def calibrate(
    campaign_dir: Path = typer.Argument(..., help="A campaign folder (campaign.parquet), or a "
                                                  "campaign table file."),
    out: Path = typer.Option(None, "--out", "-o",
                             help="Calibration file (default: DIR/coefficients.toml)."),
    quiet: bool = typer.Option(False, "--quiet", "-q"),
):
    """Re-derive the paper's laws (eqs. 10-35, Table 1) from a campaign, with 95 % intervals."""
    from granmix.rheology.calibration import calibrate as run_calibration
    from granmix.rheology.calibration_file import write_calibration

    table = read_campaign_table(campaign_dir)
    cal = run_calibration(table)
    if out is None:
        out = (campaign_dir if campaign_dir.is_dir() else campaign_dir.parent) \
            / "coefficients.toml"
    write_calibration(cal, out, campaign=str(campaign_dir))
    if not quiet:
        print_calibration(cal, Console(highlight=False, soft_wrap=True))
    typer.echo(f"calibration written to {out}")


def is_campaign(folder: Path) -> bool:
    return any((Path(folder) / n).is_file() for n in CAMPAIGN_TABLES)


def campaign_figures(folder: Path, out: Path | None, coefficients: Path | None) -> list[Path]:
    """The campaign figures of ``folder`` (``granmix figures DIR``), with the calibration of
    ``coefficients`` (default: DIR/coefficients.toml when present) beside the paper's."""
    from granmix.figures.campaign_figures import write_campaign_figures
    from granmix.rheology.calibration_file import load_laws

    folder = Path(folder)
    if coefficients is None and (folder / "coefficients.toml").is_file():
        coefficients = folder / "coefficients.toml"
    laws = load_laws(coefficients) if coefficients is not None else None
    return write_campaign_figures(read_campaign_table(folder), out or folder / "figures",
                                  laws=laws)


@app.command()
def fidelity(
    campaign_dir: Path = typer.Argument(..., help="A campaign folder (campaign.parquet)."),
    out: Path = typer.Option(..., "--out", "-o", help="The report (markdown); its figures go "
                                                      "in a folder of the same stem beside it."),
    coefficients: Path = typer.Option(None, "--coefficients",
                                      help="Calibration (default: DIR/coefficients.toml)."),
    figures: bool = typer.Option(True, "--figures/--no-figures",
                                 help="Draw the campaign figures beside the page."),
    collapse_with: list[Path] = typer.Option(
        None, "--collapse-with",
        help="Gravity and slope run, sweep or campaign folders: their points and the "
             "campaign's simple shear make the page's Fig. 9 section (repeatable; "
             "docs/collapse.md)."),
):
    """How far a campaign reproduces the paper: a verdict per published result."""
    from granmix.figures.fidelity_report import write_fidelity_report
    from granmix.rheology.calibration_file import load_laws, read_document
    from granmix.rheology.collapse import collapse_points

    given = coefficients is not None
    coefficients = coefficients or Path(campaign_dir) / "coefficients.toml"
    if not coefficients.is_file():
        raise InputError("--coefficients", str(coefficients),
                         "a calibration file (run granmix calibrate DIR first)")
    geometry_points = (collapse_points(collapse_with, field="--collapse-with")
                       if collapse_with else None)
    command = " ".join([f"granmix fidelity {campaign_dir} --out {out}",
                        *([f"--coefficients {coefficients}"] if given else []),
                        *([] if figures else ["--no-figures"]),
                        *(f"--collapse-with {d}" for d in collapse_with or [])])
    path = write_fidelity_report(campaign_dir, out, table=read_campaign_table(campaign_dir),
                                 doc=read_document(coefficients), laws=load_laws(coefficients),
                                 command=command, figures=figures,
                                 geometry_points=geometry_points)
    typer.echo(f"fidelity report written to {path}")
