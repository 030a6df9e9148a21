"""Wall time to a mu(I), phi(I) curve at given error targets: today's protocol against
sampling to a target error plus chained state points, side by side on the same machine.

    .venv/bin/python benchmarks/time_to_curve.py --quick          # 3 points, ~140 grains
    .venv/bin/python benchmarks/time_to_curve.py                  # 8 points 3e-3..0.5: ~72 min
    .venv/bin/python benchmarks/time_to_curve.py --bidisperse     # 2-5 mm 50/50 by volume

The curve: ``--points`` inertial numbers log-spaced from ``--I-min`` to ``--I-max`` in the
Lees-Edwards box at P = 2 kPa (monodisperse 5 mm, or 2-5 mm 50/50 by volume), the protocol of
the reduced campaign (``granmix.campaign.profiles.REDUCED_PROTOCOL``), a snapshot every 0.05
strain. A point meets the targets when its coarse-grained block-averaged errors (summary.json,
what ``granmix cg`` reports) can be trusted and are under the targets, as a run that samples
to a target judges them (``granmix.protocol.target.SeriesError``,
docs/protocol.md#sampling-to-a-target-error): for mu (stderr / mu against ``--target-mu``) and
phi (stderr against ``--target-phi``), a converged blocking, at least 20 effective samples
(``reliable``), and the error's upper bound under the target. Both protocols are judged by that
one test: an error bar from a few effective samples does not count as met for either. The
stop's drift guard is not part of it: it keeps a run from stopping inside a transient, but as a
one-shot test of 12 series (6 points, mu and phi) at 2 sigma it fails a stationary curve by
chance about half the time. ``--quick``: 3 points from 0.15 to 0.5 in a box
of 5 D43 (~140 grains), targets 3 % and 0.003 (stderr(phi) = 0.001 needs ~50 strain units in a
box of ~250 grains: measured 0.0013 after 32 at I = 0.22 and 0.5), windows up to 8 strain: a
check of the procedure in ~15 minutes, not the measurement.

The default case fits about an hour of two cores: a box of 6 D43 (~250 grains) and
stderr(phi) <= 0.002. An honest phi error at I = 0.5 in that box needs ~40 strain (phi is
correlated over ~2 strain there), and the old protocol then pays that window at every point, so
the old curve alone takes ~40 minutes at I = 3e-3; ``--target-phi 0.001`` needs ~4x the strain
(``--max-window 256``), and ``--box 8`` ~2.4x the grains: hours for the old curve.

old: what a user does today: independent runs from fresh packings, every point with the same
  fixed sampling window. The shortest window that brings every point under the targets is
  bracketed on the doubling grid from ``--old-window`` strain (:func:`shortest_passing`): a
  curve that passes is tried again with half the window (not below ``--window``), one that
  fails with twice the window (not above ``--max-window``). The old time is the wall time of
  the shortest passing curve alone (the search around it is not counted: a user who knew the
  window would not pay it). The doubling grid is then refined without more DEM
  (:func:`refine_window`): the runs of the longer window of the bracket, cut after each window
  on a grid of 1/32 of it, are the runs of those windows; the shortest cut at which every point
  meets the targets sets the old time, interpolated between the two measured curves.
  ``--keep DIR`` keeps the run folders; ``--refine-from RESULT.json --keep DIR`` refines a
  finished result from them.
new: one chained sweep (``[sweep] chain = true``, docs/protocol.md#chained-sweeps) that
  samples to the targets (``target_mu_stderr`` / ``target_phi_stderr``, at least ``--window``,
  at most ``--max-window`` strain), as W chains (``[sweep] chains``) on W workers, or fewer
  where W chains would step down by more than the sweep's ``WIDE_CHAIN_STEP`` (5x) between
  neighbours (``--chains`` K: K chains instead).

Both run as ``granmix sweep`` does, on a local pool of ``--workers`` = W processes (default 2;
the old curve's independent points and the new curve's W chains share the W workers alike; the
speed-up is stated for the given W). A small chained sweep with
targets runs first, untimed, so that neither side pays the kernels' compilation. Each point's
errors, sampling strain (and the part the run set aside as transient), run wall time and start
are printed, then the totals, the z of each new point against the old passing curve's (mu and
phi: the protocols measure the same state points, so |z| > 2 flags a bias), and last
``time-to-curve speedup new/old: X`` (old wall / new wall). Results go to
``benchmarks/results/time_to_curve-<date>[-quick][-bidisperse].{json,txt}``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

from _old_window import (
    bracket,
    chosen_curve,
    meets,
    old_time,
    refine_window,
    shortest_passing,
    summary_errors,
)
from granmix.campaign.bench import machine_info
from granmix.campaign.profiles import REDUCED_PROTOCOL
from granmix.campaign.sweep import run_sweep
from granmix.config.sweep import WIDE_CHAIN_STEP, SweepConfig, SweepSpec

RESULTS = Path(__file__).resolve().parent / "results"
MONO = [{"diameter_mm": 5.0, "density": 1050.0, "friction": 0.53, "restitution": 0.6,
         "fraction": 1.0}]
BIDISPERSE = [{**MONO[0], "diameter_mm": 2.0, "fraction": 0.5},
              {**MONO[0], "diameter_mm": 5.0, "fraction": 0.5}]
INTERVAL_STRAIN = 0.05


def base_config(args, box: float) -> dict:
    return {"seed": 1, "mixture": {"phase": BIDISPERSE if args.bidisperse else MONO},
            "cell": {"kind": "lees_edwards", "length_x": box, "length_z": box,
                     "bed_height": box},
            "state": {"pressure": 2000.0}, "protocol": dict(REDUCED_PROTOCOL)}


def default_chains(points: list[float], workers: int) -> int:
    """The most chains, at most ``workers``, whose steps between neighbours stay within
    WIDE_CHAIN_STEP (a chained start far below its neighbour relaxes slowly)."""
    for chains in range(min(workers, len(points)), 1, -1):
        step = SweepSpec(inertial_numbers=points, chain=True, chains=chains).widest_chain_step()
        if step is None or step[0] / step[1] <= WIDE_CHAIN_STEP:  # None: one point a chain
            return chains
    return 1


def sweep_of(base: dict, points: list[float], sampling: dict, chains: int = 0) -> SweepConfig:
    """The curve's sweep: independent points (``chains = 0``) or that many chains."""
    chain = {"chain": True, "chains": min(chains, len(points))} if chains else {}
    return SweepConfig.from_dict({**base, "sampling": {"interval_strain": INTERVAL_STRAIN,
                                                       **sampling},
                                  "sweep": {"inertial_numbers": points, **chain,
                                            "label": "new" if chains else "old"}})


def timed_sweep(sweep: SweepConfig, out: Path, workers: int) -> tuple[float, list[dict]]:
    """(wall time [s], one record per point, highest I first) of a sweep run into ``out``."""
    t0 = time.monotonic()
    table = run_sweep(sweep, out, workers=workers, quiet=True)
    wall = time.monotonic() - t0
    points = []
    for row in table.to_dict("records"):
        job = out / "runs" / row["job"]
        run = json.loads((job / "run.json").read_text())
        summary = json.loads((job / "summary.json").read_text())
        points.append({
            **summary_errors(summary),
            "job": row["job"], "I": row["target_inertial_number"], "mu": row["mu"],
            "phi": row["phi"], "steady": bool(run["steady"]),
            "sampling_strain": run["sampling_strain"],
            "transient_strain": (run.get("transient_snapshots", 0) * run["sampling_strain"]
                                 / max(run["n_snapshots"] - 1, 1)),
            "ended_by": run.get("sampling_ended_by"), "started_from": run["started_from"],
            "run_wall": run["wall_time"], "n_particles": run["n_particles"]})
    return wall, sorted(points, key=lambda p: -p["I"])


def describe(p: dict, args) -> str:
    start = "compaction" if p["started_from"] == "compaction" else "chained"
    return (f"  I={p['I']:<8.4g} mu={p['mu']:.4f} +- {100 * p['mu_rel_stderr']:5.2f}%  "
            f"phi={p['phi']:.4f} +- {p['phi_stderr']:.4f}  "
            f"n_eff {p['mu_effective_samples'] or 0:.0f}/{p['phi_effective_samples'] or 0:.0f}  "
            f"{'meets' if meets(p, args) else 'MISSES'} targets  "
            f"window={p['sampling_strain']:6.2f} ({p['ended_by']}; "
            f"{p.get('transient_strain', 0.0):.2f} set aside)  steady={p['steady']}  "
            f"run={p['run_wall']:7.1f} s  from {start}")


def agreement(new: list[dict], old: list[dict]) -> list[dict]:
    """Per point, z = (new - old) / sqrt(err_new^2 + err_old^2) of mu and of phi: the two
    protocols measure the same state points, so |z| beyond ~2 at a point is a bias of one of
    them (a transient sampled as steady), not noise."""
    out = []
    for a, b in zip(new, old, strict=True):
        z = {}
        for key, err in (("mu", lambda p: p["mu_rel_stderr"] * abs(p["mu"])),
                         ("phi", lambda p: p["phi_stderr"])):
            z[key] = (a[key] - b[key]) / math.hypot(err(a), err(b))
        out.append({"I": a["I"], "z_mu": z["mu"], "z_phi": z["phi"]})
    return out


def warm_up(base: dict, tmp: Path, workers: int) -> None:
    """Compile every kernel the timed sweeps use (engine, coarse graining, chained start)."""
    small = {**base, "cell": {**base["cell"], "length_x": 4.0, "length_z": 4.0,
                              "bed_height": 4.0},
             "protocol": {"compaction_time": 2.0, "ramp_strain": 0.05,
                          "steady_window_strain": 0.2, "max_transient_strain": 0.2}}
    sampling = {"window_strain": 0.1, "target_mu_stderr": 1e-6, "max_window_strain": 0.2}
    run_sweep(sweep_of(small, [0.4, 0.5], sampling, chains=1), tmp / "warm-up",
              workers=workers, quiet=True)


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 points 0.15..0.5, box 5 D43")
    ap.add_argument("--bidisperse", action="store_true", help="2-5 mm 50/50 by volume")
    ap.add_argument("--points", type=int, help="number of inertial numbers (8; quick 3)")
    ap.add_argument("--I-min", type=float, help="smallest I (3e-3; quick 0.15)")
    ap.add_argument("--I-max", type=float, default=0.5, help="largest I")
    ap.add_argument("--box", type=float, help="cube side [D43] (6, bidisperse 7; quick 5)")
    ap.add_argument("--target-mu", type=float, help="stderr(mu) / mu (0.02; quick 0.03)")
    ap.add_argument("--target-phi", type=float, help="stderr(phi) (0.002; quick 0.003)")
    ap.add_argument("--window", type=float, default=1.0,
                    help="old: shortest window tried; new: shortest window [strain]")
    ap.add_argument("--old-window", type=float,
                    help="old: first window tried [strain] (32; quick 4)")
    ap.add_argument("--max-window", type=float,
                    help="longest window [strain] (64; quick 8)")
    ap.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1),
                    help="pool size of both sweeps (2, or 1 on one core)")
    ap.add_argument("--chains", type=int, help="chains of the new curve (default --workers, "
                    "fewer where their steps would exceed 5x)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--keep", type=Path, help="run the sweeps in this new folder and keep it")
    ap.add_argument("--refine-from", type=Path, metavar="RESULT.json",
                    help="judge the cut windows of a finished result's old curves, whose run "
                    "folders are under --keep (old-W/runs), and write RESULT-refined")
    args = ap.parse_args(argv)
    if args.refine_from:
        if not args.refine_from.is_file():
            sys.exit(f"--refine-from {args.refine_from}: no such result file")
        return refine_result(args.refine_from, args.keep)
    if args.keep and args.keep.exists():
        sys.exit(f"--keep {args.keep}: exists; give a new folder (the runs of one result)")
    # The quick case's looser targets: see the module docstring.
    args.target_mu = args.target_mu or (0.03 if args.quick else 0.02)
    args.target_phi = args.target_phi or (0.003 if args.quick else 0.002)
    args.max_window = args.max_window or (8.0 if args.quick else 64.0)
    args.old_window = args.old_window or (4.0 if args.quick else 32.0)
    n = args.points or (3 if args.quick else 8)
    I_min = args.I_min or (0.15 if args.quick else 3e-3)
    box = args.box or (5.0 if args.quick else 7.0 if args.bidisperse else 6.0)
    points = [float(I_min * (args.I_max / I_min) ** (k / max(n - 1, 1))) for k in range(n)]
    args.chains = args.chains or default_chains(points, args.workers)
    base = base_config(args, box)
    machine = machine_info()
    case = f"{'bidisperse 2-5 mm' if args.bidisperse else 'monodisperse 5 mm'}, box {box:g} D43"
    print(f"# time to curve: {case}, I = {', '.join(f'{p:.3g}' for p in points)}; targets "
          f"mu {100 * args.target_mu:g} %, phi {args.target_phi:g}; workers {args.workers}, "
          f"new chains {args.chains}")
    print(f"# machine: {machine['cpu']}, {machine['cores']} cores, loadavg {machine['loadavg']}",
          flush=True)
    t_start = time.monotonic()
    if args.keep:
        args.keep.mkdir(parents=True)
    with (contextlib.nullcontext(args.keep) if args.keep
          else tempfile.TemporaryDirectory(prefix="time_to_curve-")) as tmp:
        tmp = Path(tmp)
        warm_up(base, tmp, args.workers)
        new_sampling = {"window_strain": args.window, "target_mu_stderr": args.target_mu,
                        "target_phi_stderr": args.target_phi,
                        "max_window_strain": args.max_window}
        new_wall, new = timed_sweep(sweep_of(base, points, new_sampling,
                                             args.chains),
                                    tmp / "new", args.workers)
        print(f"new (chained, sampling to target): {new_wall:.1f} s")
        for p in new:
            print(describe(p, args), flush=True)
        tries = []

        def passes(window: float) -> bool:
            wall, old = timed_sweep(sweep_of(base, points, {"window_strain": window}),
                                    tmp / f"old-{window:g}", args.workers)
            ok = all(meets(p, args) for p in old)
            tries.append({"window": window, "wall": wall, "points": old, "all_meet": ok})
            print(f"old (independent, window {window:g} strain): {wall:.1f} s, "
                  f"{sum(meets(p, args) for p in old)}/{len(old)} points meet the targets")
            for p in old:
                print(describe(p, args), flush=True)
            return ok

        shortest_passing(args.old_window, args.window, args.max_window, passes)
        chosen = chosen_curve(tries)
        pair = bracket(tries)
        refined = (refine_window(*pair, tmp / f"old-{pair[1]['window']:g}" / "runs", args)
                   if pair else None)
    speedup = old_time(chosen, refined) / new_wall
    agree = agreement(new, chosen["points"])
    print("new against old, z = difference / combined error:")
    for a in agree:
        print(f"  I={a['I']:<8.4g} mu z={a['z_mu']:+5.2f}  phi z={a['z_phi']:+5.2f}")
    total = time.monotonic() - t_start
    machine["loadavg_end"] = machine_info()["loadavg"]
    lines = [old_line(chosen, refined, args),
             f"new: {new_wall:.1f} s, {sum(meets(p, args) for p in new)}/{len(new)} points meet "
             "the targets",
             f"benchmark wall time (warm-up and window search included): {total:.0f} s; "
             f"loadavg at the end {machine['loadavg_end']}"]
    print("\n".join(lines))
    _save(args, case, points, machine, {"wall": new_wall, "points": new},
          {"tries": tries, "refined": refined, "line": lines[0]}, speedup, total, agree)
    print(f"time-to-curve speedup new/old: {speedup:.2f}")
    return speedup


def old_line(chosen: dict, refined: dict | None, args) -> str:
    """The old protocol's result in one line: its window, wall time and how each was found
    (``chosen``: the shortest passing curve, or the longest tried if none passed)."""
    if refined is not None and refined["window"] is not None:
        low, up = refined["between"]
        return (f"old: window {refined['window']:g} strain, {refined['wall']:.1f} s (the runs "
                f"of window {up:g} cut to the shortest window at which every point meets the "
                f"targets, grid {refined['grid_step']:g}; wall interpolated between the curves "
                f"of {low:g} and {up:g})")
    if not chosen["all_meet"]:
        return (f"old: window {chosen['window']:g} strain, {chosen['wall']:.1f} s (NOT every "
                f"point meets the targets at the longest window {args.max_window:g}: the old "
                "time is a lower bound)")
    return f"old: window {chosen['window']:g} strain, {chosen['wall']:.1f} s"


def _save(args, case, points, machine, new, old, speedup, total, agree) -> None:
    args.out.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC)
    name = (f"time_to_curve-{stamp:%Y%m%d-%H%M}{'-quick' if args.quick else ''}"
            f"{'-bidisperse' if args.bidisperse else ''}")
    doc = {"benchmark": "time to curve", "date": stamp.isoformat(timespec="seconds"),
           "command": " ".join(["benchmarks/time_to_curve.py", *sys.argv[1:]]),
           "case": case, "points": points, "machine": machine,
           "targets": {"mu_rel_stderr": args.target_mu, "phi_stderr": args.target_phi},
           "workers": args.workers, "chains": args.chains,
           "new": new, "old": old["tries"], "old_refined": old["refined"],
           "agreement": agree, "speedup": speedup, "wall_total": total}
    (args.out / f"{name}.json").write_text(json.dumps(doc, indent=1, default=_plain) + "\n")
    text = [f"# {doc['benchmark']} {doc['date']}: {doc['command']}", f"# {case}",
            f"# machine: {machine}", f"new: {new['wall']:.1f} s"]
    text += [describe(p, args) for p in new["points"]]
    for t in old["tries"]:
        text.append(f"old window {t['window']:g}: {t['wall']:.1f} s")
        text += [describe(p, args) for p in t["points"]]
    text += [f"new against old at I={a['I']:.4g}: mu z={a['z_mu']:+.2f}, phi z={a['z_phi']:+.2f}"
             for a in agree]
    text += [old["line"], f"benchmark wall time: {total:.0f} s",
             f"time-to-curve speedup new/old: {speedup:.2f}"]
    (args.out / f"{name}.txt").write_text("\n".join(text) + "\n")


def refine_result(result: Path, kept: Path | None) -> float:
    """Refine the old time of a finished result (``--refine-from``) from its kept run folders;
    write ``<result>-refined.{json,txt}``; return the refined speed-up."""
    if kept is None:
        sys.exit("--refine-from needs --keep DIR: the folder with the result's old-W/runs")
    doc = json.loads(result.read_text())
    pair = bracket(doc["old"])
    if pair is None:
        sys.exit(f"{result}: no failing old curve below the one to cut")
    lower, upper = pair
    args = argparse.Namespace(target_mu=doc["targets"]["mu_rel_stderr"],
                              target_phi=doc["targets"]["phi_stderr"],
                              max_window=upper["window"])
    runs = kept / f"old-{upper['window']:g}" / "runs"
    by_target = {json.loads((job / "run.json").read_text())["target_inertial_number"]: job.name
                 for job in runs.iterdir() if (job / "run.json").exists()}
    # A point whose folder was not kept is judged by the two measured curves alone: it must
    # meet the targets in both, and is then taken to meet them at every window between.
    cut, unkept = [], []
    for p in upper["points"]:
        (cut if p["I"] in by_target else unkept).append({**p, "job": by_target.get(p["I"])})
    at_lower = {p["I"]: meets(p, args) for p in lower["points"]}
    if not all(meets(p, args) and at_lower[p["I"]] for p in unkept):
        sys.exit(f"{runs}: no folder for a point that misses a target in a measured curve")
    refined = refine_window(lower, {**upper, "points": cut}, runs, args)
    speedup = old_time(upper, refined) / doc["new"]["wall"]
    doc.update(old_refined=refined, speedup=speedup, refined_from=result.name,
               judged_by_measured_curves_only=[p["I"] for p in unkept])
    stem = result.with_suffix("")
    Path(f"{stem}-refined.json").write_text(json.dumps(doc, indent=1, default=_plain) + "\n")
    text = [f"# {result.name} refined: {' '.join(['benchmarks/time_to_curve.py', *sys.argv[1:]])}",
            f"new: {doc['new']['wall']:.1f} s", old_line(upper, refined, args)]
    text += [f"  I={p['I']:.4g}: no kept folder; meets the targets at {lower['window']:g} and "
             f"{upper['window']:g}, taken to meet them between" for p in unkept]
    if refined["window"]:
        text += [f"  I={p['I']:.4g}: the first {refined['snapshots'][p['job']]} snapshots of "
                 f"its window-{upper['window']:g} run" for p in cut]
    text += [f"  window {w:g}: " + (", ".join(f"I={I:.4g}" for I in miss) + " miss" if miss
                                    else "every point meets")
             for w, miss in refined["missing"].items()]
    text.append(f"time-to-curve speedup new/old: {speedup:.2f}")
    Path(f"{stem}-refined.txt").write_text("\n".join(text) + "\n")
    print("\n".join(text[1:]))
    return speedup


def _plain(x):
    return None if isinstance(x, float) and not math.isfinite(x) else float(x)


if __name__ == "__main__":
    main()
