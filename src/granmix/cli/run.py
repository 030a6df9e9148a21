"""``granmix run``: one shear-cell experiment from a config file."""

from __future__ import annotations

from pathlib import Path

import typer

from granmix.cli.app import app
from granmix.core.errors import InputError


@app.command()
def run(
    config: Path = typer.Argument(None, help="Run config TOML (see --example)."),
    out: Path = typer.Option(None, "--out", "-o", help="Output folder."),
    example: str = typer.Option(None, "--example",
                                help="Print an annotated example config (simple-shear)."),
    force: bool = typer.Option(False, "--force", help="Overwrite a complete output."),
    resume: bool = typer.Option(False, "--resume",
                                help="Continue from the newest valid checkpoint in DIR."),
    threads: int = typer.Option(None, "--threads",
                                help="numba threads (default: 1 per 2000 grains, at most the "
                                     "cores numba may use)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress display."),
    mpi: int = typer.Option(None, "--mpi", help="MPI ranks for engine.backend = 'lammps'."),
):
    """Run one shear-cell experiment: DIR/snapshots.h5 and DIR/run.json.

    Checkpoints go to DIR/checkpoints ([checkpoint] in the config). SIGINT/SIGTERM write one
    and exit with 130/143; --resume continues bit-identically.
    """
    if example is not None:
        from granmix.config.examples import example as get_example

        typer.echo(get_example(example), nl=False)
        return
    if config is None or out is None:
        raise InputError("granmix run", None, "CONFIG.toml and --out DIR (or --example NAME)")
    from granmix.campaign.run import RunInterrupted, run_experiment
    from granmix.config.run import RunConfig, load_run_config

    cfg = load_run_config(config)
    if mpi is not None:
        if mpi < 1:
            raise InputError("--mpi", mpi, "an integer >= 1")
        # Validated again with the ranks in: the config's checks see them (numba has none).
        data = cfg.resolved()
        data["engine"]["mpi"] = mpi
        cfg = RunConfig.model_validate(data)
    if force and resume:
        raise InputError("--force", True, "either --force (start over) or --resume, not both")
    if force:
        from granmix.campaign.outputs import discard_run_outputs

        discard_run_outputs(out)  # all of the old run, before anything new is written
    from granmix.campaign.progress import compile_notice

    compile_notice(quiet=quiet)
    try:
        info = run_experiment(cfg, out, force=force, resume=resume, threads=threads,
                              quiet=quiet)
    except RunInterrupted as exc:
        # SIGINT / SIGTERM: a checkpoint was written; exit 128 + signal (130, 143). SystemExit,
        # not typer.Exit: app.main() drops the code a command returns through click.
        typer.echo(str(exc).replace("CONFIG", str(config)), err=True)
        raise SystemExit(exc.exit_code) from None
    except KeyboardInterrupt:
        # A second Ctrl-C: stopped at once (typer would turn it into a silent exit code 0 here).
        typer.echo(f"interrupted again: stopped at once, without writing a checkpoint; any "
                   f"written before is intact: granmix run {config} --out {out} --resume",
                   err=True)
        raise SystemExit(130) from None
    from granmix.campaign.progress import log_run_summary
    from granmix.rheology.quality import run_warnings

    warnings = run_warnings(info)  # measured I is known after coarse graining only
    log_run_summary(Path(out) / "run.log", info, warnings)
    for w in warnings:
        typer.echo(f"warning: {w}", err=True)
    if not quiet:
        typer.echo(f"wrote {Path(out) / 'snapshots.h5'} ({info['n_snapshots']} snapshots) and "
                   f"{Path(out) / 'run.json'}; pressure error {info['pressure_error']:.2%}, "
                   f"{info['particle_steps_per_second']:.3g} particle-steps/s")
