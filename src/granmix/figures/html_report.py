"""``granmix report``: one self-contained HTML file for one or several sweeps (docs/report.md).

Sections, in the order a reader meets them: cards (one per sweep: runs, fitted mu1 and I0 beside
the paper's, warnings), warnings, then per sweep what was run (mixture, cell, state points,
engine and versions, machine, wall time: from the run.json echoes), the results table with
standard errors, the fitted parameters with 95 % intervals beside the paper's closed-form values
(and a calibration's), model-vs-DEM parity, the DEM-vs-continuum comparison of wall-bounded
runs with gravity, and every figure ``granmix figures`` draws (sweep figures and each run's
profiles). Figures are PNG embedded as base64; tables sort on a click (inline script).
"""

from __future__ import annotations

import datetime
import math
import platform
import tempfile
import warnings
from pathlib import Path

import numpy as np

from granmix import __version__
from granmix.core.errors import GranmixError
from granmix.figures import html as H
from granmix.figures.report import FIGURES, write_figures
from granmix.figures.sweep_data import Sweep, expand, load_sweep
from granmix.rheology.model import PARAM_NAMES, mixture_params

RESULT_COLUMNS = (("I", "I"), ("mu", "mu"), ("phi", "phi"), ("Theta", "Theta"),
                  ("P", "P [Pa]"), ("gammadot", "gammadot [1/s]"))


def _mixture_rows(sweep: Sweep):
    phases = ((sweep.config.get("mixture") or {}).get("phase")) or []
    for k, p in enumerate(phases):
        yield [H.cell(k), H.cell(p.get("diameter_mm")), H.cell(p.get("density")),
               H.cell(p.get("friction")), H.cell(p.get("restitution")),
               H.cell(p.get("fraction"))]


def _what_was_run(sweep: Sweep) -> str:
    info = sweep.runs[0].info
    cfg = info.get("config") or {}
    cell, engine = cfg.get("cell") or {}, cfg.get("engine") or {}
    grid = sweep.config.get("sweep") or {}
    points = grid.get("inertial_numbers") or grid.get("top_speeds") or []
    kind = "I" if grid.get("inertial_numbers") else "V [m/s]"
    versions = info.get("versions") or {}
    wall = [r.info.get("wall_time") for r in sweep.runs]
    wall = [w for w in wall if isinstance(w, (int, float))]
    machine = info.get("machine")
    gravity = cell.get("gravity", "none")
    rows = [
        ("cell", f"{cell.get('kind', info.get('geometry'))}: {cell.get('length_x')} x "
                 f"{cell.get('bed_height')} x {cell.get('length_z')} D43 (x, y, z), gravity "
                 f"{gravity}" + (f" at {cell.get('slope_angle')} deg" if gravity == "slope"
                                 else "")),
        ("state points", f"P = {H.fmt(info.get('pressure'))} Pa; {len(points)} "
                         f"point{'' if len(points) == 1 else 's'} of "
                         f"{kind}: {', '.join(H.fmt(v, 3) for v in points)}"),
        ("runs", f"{len(sweep.runs)} finished"
                 + (f", {len((sweep.status or {}).get('failed') or {})} failed"
                    if sweep.status else "")),
        ("grains", f"{H.fmt(info.get('n_particles'))} flowing, "
                   f"{H.fmt(info.get('n_wall_particles'))} in the plates"),
        ("engine", f"{engine.get('backend', 'numba')}, granmix {versions.get('granmix', '?')} "
                   f"(numpy {versions.get('numpy', '?')}, numba {versions.get('numba', '?')}, "
                   f"python {versions.get('python', '?')}), dt = {H.fmt(info.get('dt'))} s"),
        ("machine", H.esc(machine) if machine else "not recorded in run.json"),
        ("wall time", f"{H.fmt(sum(wall), 3)} s in all, {H.fmt(min(wall), 3)}-"
                      f"{H.fmt(max(wall), 3)} s per run" if wall else "not recorded"),
    ]
    kv = "".join(f"<tr><th class=\"text\">{H.esc(k)}</th><td class=\"text\">{v}</td></tr>"
                 for k, v in rows)
    mix = H.table(["phase", "d [mm]", "rho [kg/m3]", "mu_p", "e", "volume fraction"],
                  _mixture_rows(sweep), sortable=False)
    return f"<h3>What was run</h3><table>{kv}</table>{mix}"


def _results(sweep: Sweep, k: int) -> str:
    t = sweep.table
    headers = ["run"] + [h for _, h in RESULT_COLUMNS] + ["pressure error", "steady"]
    rows = []
    for _, r in t.iterrows():
        row = [H.Cell(H.esc(r.get("job", "")), None)]
        for col, _ in RESULT_COLUMNS:
            v = r.get(col)
            e = r.get(f"{col}_stderr")
            row.append(H.cell(None if v is None or (isinstance(v, float) and math.isnan(v))
                              else float(v), None if e is None else float(e)))
        pe = r.get("pressure_error")
        row.append(H.cell(None if pe is None or pe != pe else float(pe)))
        row.append(H.cell(bool(r["steady"]) if "steady" in r and r["steady"] == r["steady"]
                          else None))
        rows.append(row)
    return ("<h3>Results (coarse grained, bulk; value &plusmn; standard error)</h3>"
            + H.table(headers, rows, table_id=f"results-{k}"))


def _phase_shares(sweep: Sweep, k: int) -> str:
    """Each phase's concentration and stress shares of the runs of a mixture (docs/phases.md)."""
    rows = []
    for run in sweep.runs:
        for ph in run.summary.get("phases") or []:
            rows.append([H.Cell(H.esc(run.name)), H.cell(ph.get("phase")),
                         H.cell(ph.get("concentration")), H.cell(ph.get("pressure_share")),
                         H.cell(ph.get("shear_stress_share")), H.cell(ph.get("velocity_x")),
                         H.cell(ph.get("T"))])
    if not rows:
        return ""
    return ("<h3>Phase shares (analysed region)</h3>"
            + H.table(["run", "phase", "concentration", "pressure share", "shear-stress share",
                       "V_x [m/s]", "T [m2/s2]"], rows, table_id=f"phases-{k}"))


def _params_table(sweep: Sweep, k: int, calibration=None) -> str:
    paper = None
    if sweep.mixture is not None:
        try:
            paper = mixture_params(sweep.mixture).as_dict()
        except GranmixError:
            paper = None
    fit = sweep.fit or {}
    headers = ["parameter", "fitted", "CI95 low", "CI95 high", "paper"]
    if calibration is not None:
        headers.append("calibration")
    rows = []
    for name in PARAM_NAMES:
        e = fit.get(name) or {}
        ci = e.get("ci95") or [None, None]
        row = [H.Cell(name, None), H.cell(e.get("value")), H.cell(ci[0]), H.cell(ci[1]),
               H.cell(paper[name] if paper else None)]
        if calibration is not None:
            row.append(H.cell(calibration.as_dict()[name]))
        rows.append(row)
    note = "" if sweep.fit else "<p class=\"warn\">no fit.json (run granmix fit)</p>"
    return ("<h3>Fitted parameters (95 % intervals) beside the paper's closed-form laws</h3>"
            + note + H.table(headers, rows, table_id=f"params-{k}"))


def _parity(sweep: Sweep, k: int) -> str:
    if sweep.mixture is None:
        return ""
    try:
        law = mixture_params(sweep.mixture)
    except GranmixError as exc:
        return f"<p class=\"warn\">paper model not applicable: {H.esc(exc)}</p>"
    rows = []
    for _, r in sweep.table.iterrows():
        I, mu, phi = (float(r.get(c, np.nan)) for c in ("I", "mu", "phi"))
        if not (I > 0):
            continue
        m_mod, p_mod = float(law.mu(I)), float(law.phi(I))
        rows.append([H.Cell(H.esc(r.get("job", "")), None), H.cell(I), H.cell(mu),
                     H.cell(m_mod), H.cell(100 * (m_mod - mu) / mu), H.cell(phi),
                     H.cell(p_mod), H.cell(100 * (p_mod - phi) / phi)])
    modes = {r.summary.get("mode") for r in sweep.runs} & {"gravity", "slope"}
    note = ("<p class=\"warn\">gravity / slope runs: their I, mu and phi are averages over the "
            "analysed region of a non-uniform flow, not simple-shear points; the laws are "
            "local (see DEM vs continuum)</p>" if modes else "")
    return ("<h3>Paper model vs DEM at the measured I</h3>" + note
            + H.table(["run", "I", "mu DEM", "mu model", "mu dev [%]", "phi DEM",
                       "phi model", "phi dev [%]"], rows, table_id=f"parity-{k}"))


def _sweep_figures(sweeps: list[Sweep]) -> str:
    import pandas as pd

    table = pd.concat([s.table for s in sweeps], ignore_index=True)
    fits = {s.label: s.fit for s in sweeps if s.fit}
    refs = {s.label: s.mixture for s in sweeps if s.mixture is not None}
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            paths = write_figures(table, fits if len(fits) == len(sweeps) else None, tmp,
                                  formats=("png",), references=refs or None)
        except GranmixError as exc:
            return f"<p class=\"warn\">sweep figures not drawn: {H.esc(exc)}</p>"
        blocks = [H.figure_block(p.read_bytes(), H.esc(FIGURES.get(p.stem, p.stem)), p.stem)
                  for p in paths]
    return "<h2 id=\"figures\">Figures</h2>" + "".join(blocks)


def _run_figures(sweeps: list[Sweep]) -> str:
    import xarray as xr

    from granmix.figures.profiles import plot_run_profiles, run_title_and_phases

    out = []
    for s in sweeps:
        blocks = []
        for run in s.runs:
            if not run.has_profiles:
                continue
            title, labels = run_title_and_phases(run.info)
            with xr.open_dataset(run.path / "profiles.nc", engine="h5netcdf") as ds:
                fig = plot_run_profiles(ds.load(), title=f"{run.name}: {title}",
                                        phase_labels=labels)
            blocks.append(H.figure_block(H.figure_png(fig), H.esc(f"{run.name}: profiles"),
                                         f"profiles {s.label} {run.name}"))
        if blocks:
            out.append(f"<details><summary>{H.esc(s.label)}: profiles of each run "
                       f"({len(blocks)})</summary>{''.join(blocks)}</details>")
    return "<h3>Profiles of each run</h3>" + "".join(out) if out else ""


def _continuum(sweeps: list[Sweep]) -> str:
    import xarray as xr

    from granmix.continuum import LocalRheology, from_fit, from_mixture
    from granmix.figures.continuum import compare, plot_dem_vs_continuum

    blocks, rows = [], []
    for s in sweeps:
        for run in s.runs:
            if s.mixture is None or not run.has_profiles or \
                    run.summary.get("mode") not in ("gravity", "slope"):
                continue
            law: LocalRheology = (from_fit(s.path / "fit.json", s.mixture) if s.fit
                                  else from_mixture(s.mixture))
            with xr.open_dataset(run.path / "profiles.nc", engine="h5netcdf") as ds:
                ds = ds.load()
            try:
                cmp = compare(ds, run.info, law)
            except GranmixError as exc:
                rows.append([H.Cell(H.esc(run.name)), H.Cell(H.esc(str(exc)))])
                continue
            blocks.append(H.figure_block(H.figure_png(plot_dem_vs_continuum(ds, cmp,
                                                                            title=run.name)),
                                         H.esc(f"{run.name}: DEM vs continuum"),
                                         f"continuum {s.label} {run.name}"))
            rows.append([H.Cell(H.esc(run.name)), H.cell(cmp["Q_dem"]),
                         H.cell(cmp["Q_continuum"]), H.cell(100 * cmp["relative"])])
    if not rows:
        return ""
    return ("<h2 id=\"continuum\">DEM vs continuum (local rheology)</h2>"
            + H.table(["run", "Q DEM [m2/s]", "Q continuum [m2/s]", "difference [%]"], rows,
                      table_id="continuum") + "".join(blocks))


def _card(s: Sweep) -> str:
    fit = s.fit or {}
    mu1 = (fit.get("mu1") or {}).get("value")
    i0 = (fit.get("I0") or {}).get("value")
    paper = mixture_params(s.mixture).as_dict() if s.mixture is not None else {}
    return (f"<div class=\"card\"><b>{H.esc(s.label)}</b>{len(s.runs)} runs finished<br>"
            f"mu1 = {H.fmt(mu1)} (paper {H.fmt(paper.get('mu1'))})<br>"
            f"I0 = {H.fmt(i0)} (paper {H.fmt(paper.get('I0'))})<br>"
            f"{len(s.warnings)} warning(s)</div>")


def build_report(dirs, *, calibration_file=None) -> str:
    """The report's HTML text for sweep folders ``dirs`` (nothing is written)."""
    sweeps = [load_sweep(p) for p in expand(dirs)]
    calibration = {}
    if calibration_file is not None:
        from granmix.continuum import from_calibration

        calibration = {s.label: from_calibration(calibration_file, s.mixture).params
                       for s in sweeps if s.mixture is not None}
    warn = [w for s in sweeps for w in (f"{s.label}: {x}" for x in s.warnings)]
    body = ["<div class=\"summary-cards\">" + "".join(_card(s) for s in sweeps) + "</div>",
            "<h2 id=\"warnings\">Warnings</h2>"
            + ("".join(f"<div class=\"warn\">{H.esc(w)}</div>" for w in warn) if warn
               else "<div class=\"ok\">none: every run steady, plate pressure within 1 %, "
                    "enough snapshots, block errors converged</div>")]
    for k, s in enumerate(sweeps):
        body.append(f"<h2 id=\"sweep-{k}\">{H.esc(s.label)}</h2><p>{H.esc(s.path)}</p>"
                    + _what_was_run(s) + _results(s, k) + _phase_shares(s, k)
                    + _params_table(s, k, calibration.get(s.label)) + _parity(s, k))
    body.append(_continuum(sweeps))
    body.append(_sweep_figures(sweeps))
    body.append(_run_figures(sweeps))
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    sub = [f"{len(sweeps)} sweep(s): " + H.esc(", ".join(s.label for s in sweeps)),
           f"written {now} by granmix {__version__} on {H.esc(platform.node())} "
           f"({H.esc(platform.machine())}); self-contained, opens offline"]
    return H.page("granmix report", sub, "\n".join(body))


def write_report(dirs, out, *, calibration_file=None) -> Path:
    """Build the report and write it to ``out`` atomically (nothing written on an error)."""
    from granmix.snapshots.atomic import atomic_write_bytes

    text = build_report(dirs, calibration_file=calibration_file)
    out = Path(out)
    atomic_write_bytes(out, text.encode("utf-8"))
    out.chmod(0o644)  # a page to share (the atomic writer's temporary file is private)
    return out
