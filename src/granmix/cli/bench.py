"""``granmix bench``: the engine's speed on the canonical shear-LE problem."""

from __future__ import annotations

import json
from pathlib import Path

import typer
from rich.console import Console

from granmix.cli.app import app


@app.command()
def bench(
    case: list[str] = typer.Option(["4000"], "--case", "-c",
                                   help="500, 4000, 32000 or dense (phi = 0.585); repeat."),
    threads: list[int] = typer.Option([1, 2], "--threads", "-t", help="numba threads; repeat."),
    steps: int = typer.Option(10_000, help="Timed steps per repeat."),
    repeats: int = typer.Option(3, help="Repeats (the fastest counts)."),
    json_out: Path = typer.Option(None, "--json", help="Also write the results to this file."),
):
    """Particle-steps per second of granmix on shear-LE (N = 4000, phi = 0.58, I = 0.01).

    The side-by-side comparison with LAMMPS is benchmarks/vs_lammps.py."""
    from granmix.campaign.bench import run_bench
    from granmix.snapshots.atomic import atomic_write_json

    # Generated states (500, dense, or 4000 without the shared file) cost minutes once: cache.
    cache = Path.home() / ".cache" / "granmix" / "bench"
    result = run_bench(tuple(case), tuple(threads), steps=steps, repeats=repeats,
                       cache_dir=cache, console=Console())
    if json_out is not None:
        atomic_write_json(json_out, json.loads(json.dumps(result, default=str)))
