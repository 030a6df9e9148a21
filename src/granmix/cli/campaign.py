"""``granmix campaign``: every sweep config of a folder as one resumable job queue."""

from __future__ import annotations

from pathlib import Path

import typer

from granmix.cli.app import app


@app.command()
def campaign(
    folder: Path = typer.Argument(..., help="A folder of sweep configs (*.toml with [sweep])."),
    out: Path = typer.Option(..., "--out", "-o", help="Campaign folder."),
    profile: str = typer.Option("paper", "--profile",
                                help="paper: the configs as shipped; quick: every config "
                                     "shrunk the same way; reduced: the reproduction subset in the "
                                     "Lees-Edwards box (docs/campaign.md)."),
    workers: int = typer.Option(None, "--workers", "-j", help="Parallel runs (default: cores)."),
    dask: str = typer.Option(None, "--dask", help="tcp://HOST:PORT or local:N (Dask cluster)."),
    quiet: bool = typer.Option(False, "--quiet", "-q"),
):
    """Run (or resume) a campaign: DIR/campaign.parquet with every run and its mixture.

    SIGINT / SIGTERM (to this process or its group): every running job checkpoints and stops,
    exit code 130 / 143, and the last line is the command that resumes (docs/batch.md).
    """
    from granmix.campaign.interrupt import SweepInterrupted
    from granmix.campaign.multi_sweep import run_campaign

    resume = f"continue with: granmix campaign {folder} --out {out} --profile {profile}" + (
        f" --dask {dask}" if dask else f" --workers {workers}" if workers else "")
    try:
        if dask:
            from granmix.campaign.dask_executor import dask_executor

            with dask_executor(dask) as executor:
                table = run_campaign(folder, out, profile=profile, executor=executor,
                                     quiet=quiet)
        else:
            table = run_campaign(folder, out, profile=profile, workers=workers, quiet=quiet)
    except SweepInterrupted as exc:
        # SystemExit, not typer.Exit: app.main() drops the code a command returns via click.
        typer.echo(str(exc), err=True)
        typer.echo(resume, err=True)
        raise SystemExit(exc.exit_code) from None
    n_sweeps = table["sweep"].nunique() if len(table) else 0
    typer.echo(f"{len(table)} runs of {n_sweeps} sweeps in {Path(out) / 'campaign.parquet'}")
