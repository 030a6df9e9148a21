"""``granmix report``: one self-contained HTML file for sweeps or a campaign."""

from __future__ import annotations

from pathlib import Path

import typer

from granmix.cli.app import app


@app.command()
def report(
    dirs: list[Path] = typer.Argument(..., help="Sweep folders, or a folder of sweeps."),
    out: Path = typer.Option(None, "--out", "-o",
                             help="The HTML file (default: DIR/report.html)."),
    coefficients: Path = typer.Option(None, "--coefficients",
                                      help="A calibration file, shown beside the fit."),
):
    """Write one HTML report (figures embedded, sortable tables, opens offline)."""
    from granmix.figures.html_report import write_report

    path = write_report(dirs, out or dirs[0] / "report.html", calibration_file=coefficients)
    typer.echo(f"wrote {path}")
