"""``granmix sweep`` and ``granmix demo``."""

from __future__ import annotations

from pathlib import Path

import typer

from granmix.cli.app import app


@app.command()
def sweep(
    config: Path = typer.Argument(..., help="Sweep config TOML (\\[sweep] table + run config)."),
    out: Path = typer.Option(..., "--out", "-o", help="Sweep folder."),
    workers: int = typer.Option(None, "--workers", "-j", help="Parallel runs (default: cores)."),
    dask: str = typer.Option(None, "--dask", help="tcp://HOST:PORT or local:N (Dask cluster)."),
    quiet: bool = typer.Option(False, "--quiet", "-q"),
):
    """Run a sweep of state points in parallel (resumable), then coarse-grain each run.

    SIGINT / SIGTERM (to this process or its group): every running job checkpoints and stops,
    exit code 130 / 143, and the last line is the command that resumes (docs/batch.md).
    """
    from granmix.campaign.interrupt import SweepInterrupted
    from granmix.campaign.sweep import run_sweep
    from granmix.config.sweep import load_sweep_config

    cfg = load_sweep_config(config)
    resume = f"continue with: granmix sweep {config} --out {out}" + (
        f" --dask {dask}" if dask else f" --workers {workers}" if workers else "")
    try:
        if dask:
            from granmix.campaign.dask_executor import dask_executor

            with dask_executor(dask) as executor:
                table = run_sweep(cfg, out, executor=executor, quiet=quiet)
        else:
            table = run_sweep(cfg, out, workers=workers, quiet=quiet)
    except SweepInterrupted as exc:
        # SystemExit, not typer.Exit: app.main() drops the code a command returns via click.
        typer.echo(str(exc), err=True)
        typer.echo(resume, err=True)
        raise SystemExit(exc.exit_code) from None
    _print_summary(table, Path(out), quiet)


def _print_summary(table, out: Path, quiet: bool) -> None:
    """The runs and their warnings (docs/batch.md, "Warnings"), where the table is, and the runs
    whose error bars come from too few effective samples."""
    from granmix.rheology.quality import RELIABLE_EFFECTIVE_SAMPLES, short_error_bars

    flagged = table[table["warnings"].fillna("") != ""] if "warnings" in table else table[:0]
    if not quiet:
        for _, row in flagged.iterrows():
            typer.echo(f"warning: {row['job']}: {row['warnings']}")
    note = (f" ({len(flagged)} with warnings: left out of fits unless --include-unsteady)"
            if len(flagged) else "")
    typer.echo(f"{len(table)} runs in {out / 'results.parquet'}{note}")
    short = [(row["job"], short_error_bars(row)) for _, row in table.iterrows()]
    short = [(job, keys) for job, keys in short if keys]
    if short:
        typer.echo(f"note: {len(short)} runs' error bars come from fewer than "
                   f"{RELIABLE_EFFECTIVE_SAMPLES:g} effective samples (underestimates: sample "
                   "longer; docs/measures.md#errors): "
                   + ", ".join(f"{job} ({'/'.join(keys)})" for job, keys in short))


@app.command()
def demo(
    out: Path = typer.Option(Path("granmix-demo"), "--out", "-o", help="Output folder."),
    workers: int = typer.Option(None, "--workers", "-j"),
):
    """A small real monodisperse DEM sweep to a fitted mu(I) and figures (a few minutes)."""
    from granmix.campaign.demo import run_demo

    run_demo(out, workers=workers)
