"""What a report reads from sweep folders: the sweep config, the finished runs (run.json,
summary.json), the results table, fit.json and sweep_status.json; and the warnings they raise.

A folder is a sweep when it holds ``sweep.json`` or a results table (``results.csv`` /
``results.parquet``); a folder that is neither but holds sweep folders (a campaign) stands for
all of them. A run is finished when its ``run.json`` says ``"complete": true`` and its
``summary.json`` exists (``granmix cg`` ran).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from granmix.core.errors import InputError
from granmix.materials.mixture import Mixture
from granmix.materials.phase import Phase
from granmix.snapshots.atomic import read_json_object

RESULTS_FILES = ("results.parquet", "results.csv")
#: A run with fewer snapshots than this gets a warning: block-averaged errors of fewer
#: snapshots rest on 2-3 blocks (granmix.rheology.statistics).
FEW_SNAPSHOTS = 20
#: A run whose steady plate normal stress is off P by more than this fraction gets a warning
#: (the servo's target: < 1 %, docs of the plane-shear cell).
PRESSURE_ERROR_LIMIT = 0.01


def is_sweep(path: Path) -> bool:
    return (path / "sweep.json").is_file() or any((path / n).is_file() for n in RESULTS_FILES)


@dataclass
class Run:
    path: Path
    info: dict  # run.json
    summary: dict  # summary.json

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def has_profiles(self) -> bool:
        return (self.path / "profiles.nc").is_file()


@dataclass
class Sweep:
    path: Path
    label: str
    config: dict  # sweep.json (or the first run's config)
    runs: list[Run]
    table: object  # pandas.DataFrame
    fit: dict | None
    status: dict | None
    mixture: Mixture | None
    warnings: list[str] = field(default_factory=list)


def mixture_of(config: dict) -> Mixture | None:
    """The Mixture of a config's ``mixture`` section given by phases (None otherwise)."""
    phases = ((config or {}).get("mixture") or {}).get("phase") or []
    if not phases:
        return None
    try:
        ph = [Phase(diameter=p.get("diameter_mm", 5.0) * 1e-3, density=p.get("density", 1050.0),
                    friction=p.get("friction", 0.53), restitution=p.get("restitution", 0.6),
                    name=str(p.get("name") or "")) for p in phases]
        fr = [float(p.get("fraction", 1.0)) for p in phases]
        if (config.get("mixture") or {}).get("normalise"):
            return Mixture.normalised(ph, fr)
        return Mixture(tuple(ph), tuple(fr))
    except (InputError, TypeError, ValueError):
        return None


def expand(dirs) -> list[Path]:
    """Sweep folders of the given folders (a campaign folder stands for its sweeps)."""
    out = []
    for d in map(Path, dirs):
        if not d.is_dir():
            raise InputError("DIR", str(d), "an existing sweep folder")
        if is_sweep(d):
            out.append(d)
            continue
        inner = sorted(p for p in d.iterdir() if p.is_dir() and is_sweep(p))
        if not inner:
            raise InputError("DIR", str(d), "a sweep folder (sweep.json or results.csv, as "
                                            "granmix sweep writes) or a folder of sweeps")
        out.extend(inner)
    return out


def _finished_runs(path: Path) -> list[Run]:
    runs = []
    for run_dir in sorted((path / "runs").glob("*")) if (path / "runs").is_dir() else []:
        info = read_json_object(run_dir / "run.json")
        summary = read_json_object(run_dir / "summary.json")
        if info and info.get("complete") and summary:
            runs.append(Run(run_dir, info, summary))
    return runs


def _results_table(path: Path):
    import pandas as pd

    for name in RESULTS_FILES:
        p = path / name
        if p.is_file():
            try:
                t = pd.read_parquet(p) if name.endswith("parquet") else pd.read_csv(p)
            except (OSError, ValueError):
                continue
            if len(t):
                return t
    return pd.DataFrame()


def run_warnings(run: Run) -> list[str]:
    """The run's doubtful points, one line each."""
    out = []
    info, s = run.info, run.summary
    if info.get("steady") is False:
        out.append(f"{run.name}: not steady (no steady state within max_transient_strain; "
                   "sampled anyway)")
    pe = info.get("pressure_error")
    if isinstance(pe, (int, float)) and math.isfinite(pe) and pe > PRESSURE_ERROR_LIMIT:
        out.append(f"{run.name}: plate pressure off P by {100 * pe:.2g} % "
                   f"(> {100 * PRESSURE_ERROR_LIMIT:g} %)")
    n = s.get("n_frames", info.get("n_snapshots"))
    if isinstance(n, int) and n < FEW_SNAPSHOTS:
        out.append(f"{run.name}: only {n} snapshots (< {FEW_SNAPSHOTS}): errors from few blocks")
    unconverged = [k for k in ("mu", "phi", "I") if isinstance(s.get(k), dict)
                   and s[k].get("block_converged") is False]
    if unconverged:
        out.append(f"{run.name}: block averaging not converged for {', '.join(unconverged)} "
                   "(errors may be underestimated)")
    return out


def load_sweep(path: Path) -> Sweep:
    """Read one sweep folder; refuses one without a finished run."""
    runs = _finished_runs(path)
    table = _results_table(path)
    if not runs or not len(table):
        raise InputError("DIR", str(path), "a sweep with at least one finished run (runs/*/"
                                           "run.json complete and summary.json; results.csv)")
    config = read_json_object(path / "sweep.json") or runs[0].info.get("config") or {}
    label = ((config.get("sweep") or {}).get("label") or runs[0].info.get("label")
             or path.name)
    if "label" not in table or table["label"].isna().all():
        table["label"] = label
    table["label"] = table["label"].fillna(label).astype(str)
    status = read_json_object(path / "sweep_status.json")
    fit = read_json_object(path / "fit.json")
    sweep = Sweep(path, str(label), config, runs, table, fit, status,
                  mixture_of(config) or mixture_of(runs[0].info.get("config") or {}))
    for run in runs:
        sweep.warnings.extend(run_warnings(run))
    for name, why in ((status or {}).get("failed") or {}).items():
        sweep.warnings.append(f"{name}: failed ({why})")
    for note in (sweep.fit or {}).get("notes") or []:
        sweep.warnings.append(f"fit: {note}")
    return sweep
