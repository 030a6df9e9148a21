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
    """Run a sweep of state points in parallel (resumable), then coarse-grain each run."""
    from granmix.campaign.sweep import run_sweep
    from granmix.config.sweep import load_sweep_config

    cfg = load_sweep_config(config)
    if dask:
        from granmix.campaign.dask_executor import dask_executor

        with dask_executor(dask) as executor:
            table = run_sweep(cfg, out, executor=executor, quiet=quiet)
    else:
        table = run_sweep(cfg, out, workers=workers, quiet=quiet)
    typer.echo(f"{len(table)} runs in {Path(out) / 'results.parquet'}")


@app.command()
def demo(
    out: Path = typer.Option(Path("granmix-demo"), "--out", "-o", help="Output folder."),
    workers: int = typer.Option(None, "--workers", "-j"),
):
    """A small real monodisperse DEM sweep to a fitted mu(I) and figures (a few minutes)."""
    from granmix.campaign.demo import run_demo

    run_demo(out, workers=workers)
