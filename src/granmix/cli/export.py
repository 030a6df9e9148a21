"""``granmix export`` (a run's snapshots for ParaView / OVITO) and ``granmix export-rheology``
(fitted laws for a continuum solver); see docs/batch.md."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from granmix.cli.app import app
from granmix.core.errors import InputError


@app.command()
def export(
    run_dir: Path = typer.Argument(..., help="A run folder (with snapshots.h5)."),
    vtk: bool = typer.Option(False, "--vtk", help="ParaView: DIR/vtk/particles.pvd (+ .vtp)."),
    lammps_dump: bool = typer.Option(False, "--lammps-dump",
                                     help="OVITO: DIR/dump/atoms.dump and contacts.dump."),
    every: int = typer.Option(1, "--every", help="Every K-th snapshot (K >= 1)."),
    out: Path = typer.Option(None, "--out", "-o", help="Folder (default: DIR/vtk or DIR/dump)."),
):
    """Export a run's snapshots: VTK PolyData series or LAMMPS dump text files."""
    from granmix.snapshots import open_snapshots
    from granmix.snapshots.export import export_lammps_dump, export_vtk_series

    if vtk == lammps_dump:
        raise InputError("granmix export", None, "exactly one of --vtk or --lammps-dump")
    if every < 1:
        raise InputError("--every", every, "an integer >= 1")
    snapshots = run_dir / "snapshots.h5"
    if not snapshots.is_file():
        raise InputError("RUN", str(run_dir), "a run folder with snapshots.h5")
    with open_snapshots(snapshots) as reader:
        if vtk:
            folder = out or run_dir / "vtk"
            written = export_vtk_series(reader, folder, every=every)
        else:
            folder = out or run_dir / "dump"
            folder.mkdir(parents=True, exist_ok=True)
            dt = _run_dt(run_dir)
            written = [export_lammps_dump(reader, folder / "atoms.dump", dt=dt, every=every,
                                          contacts_path=folder / "contacts.dump"),
                       folder / "contacts.dump"]
        n = len(range(0, len(reader), every))
    typer.echo(f"{n} snapshots: " + ", ".join(str(p) for p in written))


def _run_dt(run_dir: Path) -> float | None:
    """The run's time step [s] from run.json (LAMMPS timesteps = time / dt), else None."""
    try:
        return float(json.loads((run_dir / "run.json").read_text())["dt"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


@app.command("export-rheology")
def export_rheology(
    fit_json: Path = typer.Argument(..., help="A fit.json written by granmix fit."),
    fmt: str = typer.Option("json", "--format", help="json or csv."),
    out: Path = typer.Option(None, "--out", "-o",
                             help="Output file (default: rheology.json / .csv beside FIT)."),
):
    """Write the fitted mu(I) and phi(I) laws for a continuum solver (fields in docs/batch.md)."""
    from granmix.rheology.solver_export import rheology_csv, rheology_table
    from granmix.snapshots.atomic import atomic_write_json, atomic_write_text

    if fmt not in ("json", "csv"):
        raise InputError("--format", fmt, "json or csv")
    try:
        fit = json.loads(fit_json.read_text())
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise InputError("FIT.json", str(fit_json), f"a readable fit.json ({exc})") from None
    table = rheology_table(fit, str(fit_json))
    path = out or fit_json.with_name(f"rheology.{fmt}")
    if fmt == "json":
        atomic_write_json(path, table)
    else:
        atomic_write_text(path, rheology_csv(table))
    for name in table["not_determined"]:
        typer.echo(f"warning: {name} is not determined by the data (see its interval)")
    typer.echo(f"wrote {path} ({', '.join(table['laws']) or 'no law fitted'})")
