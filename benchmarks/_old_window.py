"""The old protocol's side of ``time_to_curve.py``: how a point is judged, and the search
for the shortest fixed window that brings every point of a curve under the targets.

A point meets the targets when both its errors can be trusted (``SeriesError.reliable``:
a converged blocking, at least 20 effective samples) and their upper bounds are under the
targets (docs/protocol.md#sampling-to-a-target-error). The search brackets the shortest passing
window on the doubling grid (:func:`shortest_passing`, one whole curve per window tried), then
refines it without more DEM by cutting the longer window's runs (:func:`refine_window`).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from pathlib import Path

from granmix.protocol.target import SeriesError, series_errors
from granmix.rheology.measures import coarse_grain_frames, snapshot_bulk
from granmix.snapshots import open_snapshots


def summary_errors(summary: dict) -> dict:
    """A point's error fields, as :func:`meets` judges them, from its summary.json."""
    mu, phi = summary["mu"], summary["phi"]
    return {**{f"{key}_{field}": summary[key].get(field) for key in ("mu", "phi")
               for field in ("effective_samples", "n_blocks", "drift_z")},
            "mu_rel_stderr": (mu["stderr"] / abs(mu["value"]) if mu["stderr"] is not None
                              else math.inf),
            "phi_stderr": phi["stderr"] if phi["stderr"] is not None else math.inf,
            "converged": bool(mu.get("block_converged") and phi.get("block_converged"))}


def judged_errors(p: dict) -> dict[str, SeriesError]:
    """A point's mu and phi errors as the stop-at-target test sees them."""
    return {key: SeriesError(p[f"{key}_rel_stderr" if key == "mu" else "phi_stderr"],
                             p["converged"], int(p[f"{key}_n_blocks"] or 0),
                             float(p[f"{key}_effective_samples"] or 0.0),
                             float(p[f"{key}_drift_z"] or 0.0))
            for key in ("mu", "phi")}


def errors_meet(e: dict[str, SeriesError], args) -> bool:
    """Both series' errors can be trusted and their upper bounds meet the targets."""
    return (e["mu"].reliable and e["phi"].reliable and e["mu"].bound <= args.target_mu
            and e["phi"].bound <= args.target_phi)


def meets(p: dict, args) -> bool:
    return errors_meet(judged_errors(p), args)


def cut_meets(job: Path, n_snapshots: int, args) -> bool:
    """Whether a run's first ``n_snapshots`` snapshots, coarse-grained as ``granmix cg`` does,
    meet the targets."""
    with open_snapshots(job / "snapshots.h5") as reader:
        _, summary = coarse_grain_frames(itertools.islice(reader, n_snapshots),
                                         dict(reader.attrs))
    return meets(summary_errors(summary), args)


def run_measures(job: Path) -> list[dict]:
    """Per snapshot of a finished run, the bulk measures sampling to a target watches
    (:func:`granmix.rheology.measures.snapshot_bulk`; their errors are those ``granmix cg``
    reports for the same snapshots)."""
    with open_snapshots(job / "snapshots.h5") as reader:
        attrs = dict(reader.attrs)
        return [snapshot_bulk(frame, attrs) for frame in reader]


def refine_window(lower: dict, upper: dict, runs: Path, args) -> dict:
    """The shortest window above a failing curve's (``lower``) and up to a longer curve's
    (``upper``), on a grid of 1/32 of the longer window, at which every point meets the
    targets, with its wall time (``window`` None if there is none); ``missing``: per window
    tried, the inertial numbers that miss.

    A fixed-window run is the first part of a longer one from the same packing and seed: the
    drive, the steady test and the snapshots do not depend on the window. So the longer
    curve's runs (folders under ``runs``, by ``job`` of ``upper["points"]``), cut after the
    snapshots a window W holds, are the runs a user with window W gets; they are judged as
    :func:`meets` judges a point (by the summaries of the cut runs, which ``granmix cg`` would
    write). Their cost grows linearly with the window at a fixed I (compaction and transient do
    not depend on it), so the wall of the curve at W is interpolated between the two measured
    curves."""
    w_low, w_up = lower["window"], upper["window"]
    series = {p["I"]: (p["job"], run_measures(runs / p["job"])) for p in upper["points"]}

    def snapshots(m: list, window: float) -> int:
        return 1 + round((len(m) - 1) * window / w_up)

    step = w_up / 32
    missing = {}
    window = w_low + step
    while window <= w_up:
        # The per-snapshot errors find the candidate; the summaries of the cut runs decide.
        missing[window] = ([I for I, (job, m) in series.items()
                            if not errors_meet(series_errors(m[:snapshots(m, window)]), args)]
                           or [I for I, (job, m) in series.items()
                               if not cut_meets(runs / job, snapshots(m, window), args)])
        if not missing[window]:
            share = (window - w_low) / (w_up - w_low)
            return {"window": window, "grid_step": step, "between": [w_low, w_up],
                    "wall": lower["wall"] + share * (upper["wall"] - lower["wall"]),
                    "snapshots": {job: snapshots(m, window) for job, m in series.values()},
                    "missing": missing}
        window += step
    return {"window": None, "grid_step": step, "between": [w_low, w_up], "missing": missing}


def chosen_curve(tries: list[dict]) -> dict:
    """The old curve that stands: the shortest passing one, or, if none passed, the longest
    tried (its time then a lower bound of the old time)."""
    passing = [t for t in tries if t["all_meet"]]
    return (min(passing, key=lambda t: t["window"]) if passing
            else max(tries, key=lambda t: t["window"]))


def old_time(chosen: dict, refined: dict | None) -> float:
    """The old wall time [s]: the refined window's if a cut passed, else the chosen curve's."""
    return refined["wall"] if refined and refined["window"] is not None else chosen["wall"]


def bracket(tries: list[dict]) -> tuple[dict, dict] | None:
    """The curves whose windows bracket the shortest passing one: (the longest failing curve
    below the :func:`chosen_curve`, that curve); None if there is no failing curve below."""
    upper = chosen_curve(tries)
    below = [t for t in tries if not t["all_meet"] and t["window"] < upper["window"]]
    return (max(below, key=lambda t: t["window"]), upper) if below else None


def shortest_passing(first: float, lowest: float, highest: float,
                     passes: Callable[[float], bool]) -> float | None:
    """The shortest window ``first * 2**k`` in [lowest, highest] for which ``passes`` holds,
    found by halving a passing window until its half fails (or would fall below ``lowest``) and
    doubling a failing one; None if every window up to ``highest`` fails. ``passes`` runs a
    whole curve, so each window is tried once."""
    window = first
    if passes(window):
        while window / 2 >= lowest and passes(window / 2):
            window /= 2
        return window
    while 2 * window <= highest:
        window *= 2
        if passes(window):
            return window
    return None


