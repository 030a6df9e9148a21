"""The three-geometry collapse (paper Fig. 9): the points, and their scatter about the cubics.

Points (docs/collapse.md#the-points), one row each, from finished runs (``run.json`` complete
and ``summary.json`` from ``granmix cg``):

- simple shear (plane shear without gravity, and the Lees-Edwards box): the run's bulk value
  (also from a results table, :func:`table_points`, or from the reference-grain sweeps of a
  campaign table, :func:`campaign_points`);
- gravity and slope: one point per analysed y bin (``summary["local"]``: the bins farther than
  the wall exclusion, default 3 D43, from both plates; the slope keeps only the bottom half of
  the bed, as the paper does), and only the bins that yield measurably, ``I > 0`` and
  ``I > YIELD_SIGNIFICANCE`` standard errors of I (the paper: "all the data presented are for
  beds that are yielding, i.e. where a shear rate is measurable").

A point also needs finite ``mu, phi, Theta > 0`` (logarithms of them are taken). A run whose
points are doubtful is marked ``flagged``: bulk points as :mod:`granmix.rheology.quality`
flags a results row; local points when the run never passed the steady-state test or its plate
stress missed P by more than 1 % (a target I means nothing for a bin of a gravity bed).

Scatter about a cubic (docs/collapse.md#scatter), with L = ln I and the scaled stress ratio
y = mu Theta^p (eq. 34) or mu Theta^p / phi^2 (eq. 35): the ln residual r = ln y - cubic(L);
``rms_ln = sqrt(mean r^2)``; a point is within q when the cubic's mu, mu_pred = mu exp(-r),
lies within q of the measured mu: |exp(-r) - 1| <= q (the 5 % and 15 % lines of paper Fig. 8).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from granmix.core.errors import InputError
from granmix.materials import Mixture, Phase
from granmix.materials.phase import (
    DEFAULT_DENSITY,
    DEFAULT_DIAMETER,
    DEFAULT_FRICTION,
    DEFAULT_RESTITUTION,
)
from granmix.rheology.calibration_table import classify, reference_values, sweep_mixtures
from granmix.rheology.quality import PRESSURE_TOLERANCE, run_warnings
from granmix.rheology.scaling_fits import (
    PAPER_CUBICS,
    SCALING_LAWS,
    band_fractions,
    cubic,
    scaled_stress_ratio,
)
from granmix.snapshots.atomic import read_json_object

#: Analysis mode of ``summary.json`` -> geometry of the collapse (the Lees-Edwards box is
#: homogeneous simple shear without walls).
GEOMETRY_OF_MODE = {"simple_shear": "simple_shear", "lees_edwards": "simple_shear",
                    "gravity": "gravity", "slope": "slope"}
GEOMETRIES = ("simple_shear", "gravity", "slope")
GEOMETRY_NAMES = {"simple_shear": "simple shear", "gravity": "shear with gravity",
                  "slope": "slope"}  # the paper's names (Fig. 9's caption)
DISPERSITIES = ("mono", "poly", "unknown")  # unknown: a results table without sweep.json
#: A bin yields measurably when its I exceeds this many standard errors of I.
YIELD_SIGNIFICANCE = 2.0
POINT_COLUMNS = ("geometry", "dispersity", "label", "job", "y", "I", "mu", "phi", "Theta",
                 "I_stderr", "mu_stderr", "phi_stderr", "Theta_stderr", "flagged")
_MEASURES = ("I", "mu", "phi", "Theta")


def config_mixture(config: dict) -> Mixture | None:
    """The Mixture of a run config's ``[[mixture.phase]]`` tables as ``run.json`` records
    them (``diameter_mm`` [mm], ``density`` [kg/m^3], ``friction``, ``restitution``,
    ``fraction`` by volume; a field left out takes :class:`granmix.materials.Phase`'s
    default). Phases of fraction 0 hold no grains and are left out; the fractions are
    rescaled to sum to one. None for a mixture without phases (a diameter file)."""
    tables = ((config or {}).get("mixture") or {}).get("phase") or []
    tables = [t for t in tables if float(t.get("fraction", 1.0)) > 0]
    if not tables:
        return None
    phases = [Phase(diameter=float(t.get("diameter_mm", DEFAULT_DIAMETER * 1e3)) * 1e-3,
                    density=float(t.get("density", DEFAULT_DENSITY)),
                    friction=float(t.get("friction", DEFAULT_FRICTION)),
                    restitution=float(t.get("restitution", DEFAULT_RESTITUTION)),
                    name=str(t.get("name", ""))) for t in tables]
    return Mixture.normalised(phases, [float(t.get("fraction", 1.0)) for t in tables])


def dispersity(config: dict) -> str:
    """``"mono"`` when a run config's mixture is of one size
    (:attr:`granmix.materials.Mixture.is_single_size`), else ``"poly"`` (the paper's Fig. 9
    tells size mixtures from one size; a density or friction mixture of one size is
    monodisperse); ``"unknown"`` for a mixture read from a diameter file."""
    mixture = config_mixture(config)
    if mixture is None:
        return "unknown"
    return "mono" if mixture.is_single_size else "poly"


def _number(v) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        return math.nan
    return x if math.isfinite(x) else math.nan


def _usable(row: dict) -> bool:
    return all(row[k] > 0 for k in _MEASURES)  # NaN compares False


def run_points(summary: dict, info: dict, *, job: str = "", label: str = "") -> list[dict]:
    """The collapse points of one run (see the module docstring), from its ``summary.json``
    and ``run.json`` contents."""
    mode = summary.get("mode")
    if mode not in GEOMETRY_OF_MODE:
        raise InputError(f"{job or 'run'} summary.mode", mode, f"one of {sorted(GEOMETRY_OF_MODE)}")
    base = {"geometry": GEOMETRY_OF_MODE[mode], "dispersity": dispersity(info.get("config")),
            "label": label or str(info.get("label") or ""), "job": job}
    local = summary.get("local")
    if mode in ("simple_shear", "lees_edwards") or not local:
        row = dict(base, y=math.nan)
        for k in _MEASURES:
            entry = summary.get(k) or {}
            row[k], row[f"{k}_stderr"] = _number(entry.get("value")), _number(entry.get("stderr"))
        results_row = {**info, **{k: row[k] for k in _MEASURES}}
        row["flagged"] = bool(run_warnings(results_row))
        return [row] if _usable(row) else []
    perr = _number(info.get("pressure_error"))
    doubtful = info.get("steady") is False or perr > PRESSURE_TOLERANCE
    rows = []
    for b, y in enumerate(local.get("y") or []):
        row = dict(base, y=float(y), flagged=doubtful)
        for k in _MEASURES:
            entry = local.get(k) or {}
            row[k] = _number((entry.get("value") or [None] * (b + 1))[b])
            row[f"{k}_stderr"] = _number((entry.get("stderr") or [None] * (b + 1))[b])
        err = row["I_stderr"]
        yields = not (err > 0) or row["I"] > YIELD_SIGNIFICANCE * err
        if _usable(row) and yields:
            rows.append(row)
    return rows


def _run_folders(folder: Path) -> list[Path]:
    """Run folders of a run, a sweep (``runs/*``) or a campaign (``sweeps/*/runs/*``)."""
    if (folder / "summary.json").is_file():
        return [folder]
    found = sorted(p for p in folder.glob("runs/*") if p.is_dir())
    found += sorted(p for p in folder.glob("sweeps/*/runs/*") if p.is_dir())
    return found


def has_runs(folder) -> bool:
    """Whether a folder is a run or holds run folders (a sweep's or a campaign's)."""
    return bool(_run_folders(Path(folder)))


def finished_runs(folders, *, field: str = "DIR"):
    """(run folder, run.json, summary.json) of every finished run under ``folders`` (run,
    sweep or campaign folders); refuses a folder without one (``field``: the argument or
    option that named it, for the message)."""
    out = []
    for folder in map(Path, folders):
        found = []
        for run in _run_folders(folder):
            info = read_json_object(run / "run.json")
            summary = read_json_object(run / "summary.json")
            if info and info.get("complete") and summary:
                found.append((run, info, summary))
        if not found:
            raise InputError(field, str(folder), "a run, sweep or campaign folder with at least "
                                                 "one finished run (run.json and summary.json)")
        out.extend(found)
    return out


def _has_table(folder: Path) -> bool:
    return any((folder / n).is_file() for n in ("results.parquet", "results.csv"))


def _bulk_point(rec, *, sizes: str, label: str) -> dict | None:
    """The simple-shear point of one results or campaign table row; None when unusable."""
    row = {"geometry": "simple_shear", "dispersity": sizes, "label": label,
           "job": str(rec.get("job", "")), "y": math.nan, "flagged": bool(run_warnings(rec))}
    for k in _MEASURES:
        row[k], row[f"{k}_stderr"] = _number(rec.get(k)), _number(rec.get(f"{k}_stderr"))
    return row if _usable(row) else None


def table_points(folder: Path, *, field: str = "DIR") -> list[dict]:
    """Bulk simple-shear points of a folder that holds only a results table (``results.csv``
    or ``.parquet``, no run folders). A results table holds one bulk value per run: it serves
    simple shear only. With the folder's ``sweep.json`` the cell is checked (a gravity or
    slope sweep is refused: its points are the run folders' bins) and the sizes are read;
    without it the rows are taken as simple shear of sizes ``"unknown"``."""
    import pandas as pd

    name = next(n for n in ("results.parquet", "results.csv") if (folder / n).is_file())
    table = (pd.read_parquet if name.endswith("parquet") else pd.read_csv)(folder / name)
    sweep = read_json_object(folder / "sweep.json")
    sizes = "unknown"
    if sweep:
        sweep = sweep.get("base") or {}  # sweep.json: the points' run config under "base"
        cell = sweep.get("cell") or {}
        if cell.get("kind") != "lees_edwards" and cell.get("gravity", "none") != "none":
            raise InputError(field, str(folder), "the run folders of a gravity or slope sweep "
                                                 "(its points are per-bin values of runs/*/"
                                                 "summary.json, not the results table)")
        sizes = dispersity(sweep) if (sweep.get("mixture") or {}).get("phase") else sizes
    rows = (_bulk_point(rec, sizes=sizes, label=str(rec.get("label") or folder.name))
            for rec in table.to_dict("records"))
    return [row for row in rows if row is not None]


def campaign_points(table):
    """Simple-shear points of a campaign table (docs/collapse.md#in-the-fidelity-report): one
    bulk point per run of every sweep of the reference grains, of one size or several.

    The paper's Fig. 9 sets (5 mm, 2-5 mm, 2-3-5 mm) differ from its reference grains in size
    only; the reference friction and density are the calibration's
    (:func:`granmix.rheology.calibration_table.reference_values`). Sizes from each sweep's
    phases (:attr:`granmix.materials.mixture.Mixture.is_single_size`). Returns a DataFrame
    with :data:`POINT_COLUMNS` (no rows without a reference).
    """
    import pandas as pd

    sweeps = classify(table)
    mu_ref, rho_ref = reference_values(sweeps)
    mixtures = sweep_mixtures(table, sweeps)
    rows = []
    for s in sweeps:
        if s.family not in ("monodisperse", "size_mixture") or mu_ref is None \
                or not (_same(s.friction, mu_ref) and _same(s.density, rho_ref)):
            continue
        sizes = "mono" if mixtures[s.label].is_single_size else "poly"
        for rec in table.iloc[list(s.rows)].to_dict("records"):
            row = _bulk_point(rec, sizes=sizes, label=s.label)
            if row is not None:
                rows.append(row)
    return pd.DataFrame(rows, columns=list(POINT_COLUMNS))


def _same(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(1.0, abs(b))  # NaN (several values) is never the same


def collapse_points(folders, *, field: str = "DIR"):
    """Every collapse point of the finished runs under ``folders`` (run, sweep or campaign
    folders; a folder with only a results table gives its rows, :func:`table_points`), as a
    pandas DataFrame with :data:`POINT_COLUMNS`; ``field`` names the folders' argument or
    option in a refusal."""
    import pandas as pd

    rows, with_runs = [], []
    for folder in map(Path, folders):
        if not has_runs(folder) and _has_table(folder):
            rows.extend(table_points(folder, field=field))
        else:
            with_runs.append(folder)
    for run, info, summary in finished_runs(with_runs, field=field):
        rows.extend(run_points(summary, info, job=run.name))
    return pd.DataFrame(rows, columns=list(POINT_COLUMNS))


# ----------------------------------------------------------------------------- scatter
def ln_residuals(I, mu, Theta, phi=None, *, law: str, coeffs=None) -> np.ndarray:
    """r = ln(scaled stress ratio) - cubic(ln I) (default: the paper's cubic of ``law``)."""
    coeffs = PAPER_CUBICS[law] if coeffs is None else coeffs
    y = scaled_stress_ratio(mu, Theta, phi, law=law)
    return np.log(y) - cubic(np.log(np.asarray(I, float)), coeffs)


def scatter_stats(residuals) -> dict:
    """n, rms of the ln residuals, and the fractions within 5 % and 15 % (module docstring);
    None values for no point."""
    r = np.asarray(residuals, float)
    rms = float(np.sqrt(np.mean(r * r))) if r.size else None
    return {"n": int(r.size), "rms_ln": rms, **band_fractions(np.abs(np.exp(-r) - 1.0))}


def _require(points, columns) -> None:
    missing = [c for c in columns if c not in points.columns]
    if missing:
        raise InputError("collapse points", f"no column {missing[0]!r}",
                         f"columns {', '.join(columns)} (granmix.rheology.collapse."
                         "collapse_points makes them from run folders)")


def collapse_scatter(points, *, cubics=None, include_flagged: bool = False) -> dict:
    """Scatter of each geometry (and each geometry's mono- and polydisperse points) about each
    cubic: the ``collapse`` entry of ``fit.json``.

    Parameters
    ----------
    points : pandas.DataFrame
        Columns ``geometry``, ``I``, ``mu``, ``Theta``, ``phi`` (``dispersity`` and ``flagged``
        optional), as :func:`collapse_points` makes.
    cubics : mapping law -> (c3, c2, c1, c0), optional
        Default: the paper's eqs. (34) and (35), with p = 1/6.
    include_flagged : bool
        Also count points of runs with warnings.

    Returns
    -------
    dict: ``rows`` (one per geometry, dispersity and law: ``geometry``, ``dispersity``
    (``"all"``, ``"mono"``, ``"poly"``), ``law``, ``n``, ``rms_ln``, ``within_5pct``,
    ``within_15pct``), ``left_out_flagged`` (points of runs with warnings not counted),
    ``cubics`` and the definitions.
    """
    _require(points, ("geometry", "I", "mu", "Theta", "phi"))
    unknown = sorted(set(points["geometry"].astype(str)) - set(GEOMETRIES))
    if unknown:
        raise InputError("collapse points geometry", unknown[0], f"one of {GEOMETRIES}")
    cubics = dict(PAPER_CUBICS if cubics is None else cubics)
    keep = np.ones(len(points), bool)
    if "flagged" in points.columns and not include_flagged:
        keep = ~points["flagged"].fillna(False).astype(bool).to_numpy()
    used = points[keep]
    disp = used["dispersity"].astype(str) if "dispersity" in used.columns else None
    rows = []
    for geometry in GEOMETRIES:
        in_geometry = (used["geometry"] == geometry).to_numpy()
        for which in ("all", *DISPERSITIES):
            sel = in_geometry if which == "all" or disp is None else \
                in_geometry & (disp == which).to_numpy()
            if which != "all" and (disp is None or not sel.any()):
                continue
            sub = used[sel]
            for law in SCALING_LAWS:
                r = ln_residuals(sub["I"], sub["mu"], sub["Theta"], sub["phi"], law=law,
                                 coeffs=cubics[law]) if len(sub) else []
                rows.append({"geometry": geometry, "dispersity": which, "law": law,
                             **scatter_stats(r)})
    return {"rows": rows, "left_out_flagged": int((~keep).sum()),
            "cubics": {law: list(c) for law, c in cubics.items()},
            "residual": "r = ln(scaled mu) - cubic(ln I); within q: |exp(-r) - 1| <= q",
            "yield_significance": YIELD_SIGNIFICANCE}
