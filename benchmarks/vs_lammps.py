"""shear-LE side by side: granmix (1 and 2 numba threads) against LAMMPS (1 and 2 MPI ranks).

    .venv/bin/python benchmarks/vs_lammps.py --quick     # N = 4000 and poly, ~10 minutes
    .venv/bin/python benchmarks/vs_lammps.py             # 500, 4000, 32000, dense (phi 0.585), poly

Same problem in both engines (:class:`granmix.campaign.bench.ShearLE`), same initial state (a
LAMMPS data file read by both), same Verlet skin (0.1 d, granmix's default; LAMMPS was as fast
or faster with it than with 0.05 or 0.2 d) and the same number of steps. LAMMPS runs
``pair gran/hooke/history`` with ``gamma = eta / m*``, ``newton off`` (faster than on here),
``fix nve/sphere`` and ``fix deform xy erate remap v``; granmix its default symplectic Euler.

States. 4000: ``shared/bench/shear-le-4000.data``, already sheared to steady state at these
parameters, so each engine runs ``--warmup`` untimed steps (compilation, first lists) and is then
timed. 32000: that state tiled 2x2x2 (``granmix.setup.lammps_data.replicate``, shear profile
continued across the copies). 500: ``benchmarks/data/shear-le-500.data``, made by LAMMPS (random
grains at phi = 0.2, compressed to 0.58, sheared 2 strain units; see ``_lammps_shear.small_state``).
Dense: ``benchmarks/data/shear-le-4000-phi0.585.data``, the shared state compressed affinely to
phi = 0.585 and sheared 1 strain unit by LAMMPS (``_lammps_shear.dense_state``). Missing files are
rebuilt.

Poly: a 2-5 mm mixture, 50/50 by volume, 4007 grains at the same phi, I and P (D43 = 3.5 mm),
granmix's mixture law (one k_n = 1e4 P D43, per-pair m* damping, dt = t_c / 50 of two small
grains, skin 0.1 d_min), LAMMPS ``pair granular`` with per-pair restitution and ``neighbor
multi`` + ``comm_modify mode multi`` (``_poly_shear``); state
``benchmarks/data/shear-le-poly-4000.data`` (rebuilt when missing). Its contact pressure and Z
are averaged over an untimed run after the timed ones, in both engines.

Rates are N x steps / wall of the fastest of ``--repeats`` timed runs (the machine is shared:
slower repeats are other people's load). Each 2-core row records the one-way core-to-core
latency just before and after it (``core_to_core=before/after ns``, ``core_latency.py``): on a
cloud VM the host may run the two vCPUs on one last-level cache or on two, and granmix's
2-thread rate follows that (benchmarks/results/SUMMARY.md). Z is counted the same way for
both engines from the final state (``granmix.campaign.bench.contact_number``). After the
headline ratios (each engine's best round) comes one line per 2-core round, its own ratio beside
its latencies. The polydisperse ratios come just before the last line, as ``ratio
granmix/lammps poly cores=1: <float>`` (and cores=2). The last line reads ``ratio
granmix/lammps N=4000 cores=2: <float>``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from datetime import UTC, datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _lammps_env import lammps_status  # noqa: E402
from _lammps_shear import base_commands, dense_state, run_job, small_state  # noqa: E402
from _poly_shear import (  # noqa: E402
    PolyShearLE,
    lammps_commands,
    lammps_sample_run,
    make_poly_simulation,
    poly_state,
    sample_granmix,
)
from granmix.campaign.bench import (  # noqa: E402
    ShearLE,
    contact_number,
    load_state,
    machine_info,
    make_simulation,
    results_table,
    shared_state_path,
    time_engine,
)
from granmix.campaign.bench.latency import latency_text, one_way_latency_ns  # noqa: E402
from granmix.setup.lammps_data import read_lammps_data, write_lammps_data  # noqa: E402

DATA = HERE / "data"
RESULTS = HERE / "results"
SKIN_D = 0.1  # Verlet skin / d for both engines
POLY = PolyShearLE()
POLY_SAMPLE_STEPS = 10_000  # untimed steps over which P and Z are averaged (poly)
POLY_NEWTON = "off"  # LAMMPS poly: not slower than newton on at 1 rank here (SUMMARY.md)


def state_file(case: str, problem: ShearLE, tmp: Path) -> Path:
    """Data file of a case, building it if missing (see the module docstring)."""
    if case == "4000":
        return shared_state_path()
    if case == "32000":
        path = tmp / "shear-le-32000.data"
        write_lammps_data(path, load_state(32000, problem))
        return path
    if case == "500":
        path = DATA / "shear-le-500.data"
        if not path.exists():
            DATA.mkdir(exist_ok=True)
            small_state(problem, path, 500)
        return path
    if case == "poly":
        path = DATA / "shear-le-poly-4000.data"
        if not path.exists():
            poly_state(POLY, path)
        return path
    if case == "dense":
        path = DATA / "shear-le-4000-phi0.585.data"
        if not path.exists():
            DATA.mkdir(exist_ok=True)
            dense_state(problem, shared_state_path(), path, 0.585, ranks=1,
                        skin=SKIN_D * problem.diameter)
        return path
    raise SystemExit(f"unknown case {case!r}")


def time_lammps(path: Path, problem: ShearLE, *, ranks: int, steps: int, repeats: int,
                warmup: int, tmp: Path, omp_threads: int = 0, budget_s: float = 1e9,
                commands: list[str] | None = None, sample: dict | None = None) -> dict:
    """LAMMPS on shear-LE from ``path``: ``warmup`` untimed steps then ``repeats`` x ``steps``
    (``timer timeout budget_s`` ends them early, on every rank at once). ``commands``: another
    set-up (default: ``base_commands`` of ``problem``); ``sample``: an untimed run after the
    timed ones whose ``Pmean`` and ``Zmean`` are reported
    (:func:`_poly_shear.lammps_sample_run`)."""
    final = tmp / f"lammps-final-{ranks}-{omp_threads}.data"
    timeout = [f"timer timeout {int(math.ceil(budget_s))} every 100"]
    runs = [{"label": "warmup", "steps": warmup}] + [
        {"label": f"timed{k}", "steps": steps, "pre": timeout if k == 0 else []}
        for k in range(repeats)] + ([sample] if sample else [])
    if commands is None:
        commands = base_commands(problem, path, skin=SKIN_D * problem.diameter, newton="off")
    res = run_job(commands, runs, ranks=ranks, omp_threads=omp_threads,
                  report=("Z",),
                  after=["timer timeout off", f"write_data {final} nocoeff"])
    n = res["natoms"]
    timed = [(t, k) for t, k in res["loop_s"][1:1 + repeats] if k > 0]
    data = read_lammps_data(final)
    out = {
        "engine": "lammps" + ("-omp" if omp_threads else ""), "n": n, "ranks": ranks,
        "threads": omp_threads or ranks, "steps": [k for _, k in timed],
        "wall_s": [t for t, _ in timed], "rate": max(n * k / t for t, k in timed),
        "phi": data.volume_fraction,
        "Z": contact_number(data.position, data.radius, data.lo, data.hi, data.tilt[0]),
        "Z_engine": res["runs"][-1]["Z"], "breakdown_percent": res["breakdown"],
        "neighbor_builds": res["neighbor_builds"][1:1 + repeats], "setup_s": res["setup_s"],
    }
    if sample:
        last = res["runs"][-1]
        out.update(P_mean=last["Pmean"], Z_mean=last["Zmean"], sample_steps=last["steps"])
    return out


def case_simulation(case: str, data, problem: ShearLE, threads: int):
    """(granmix Simulation of a case's state ``data``, its Verlet skin [m]), as timed here."""
    if case == "poly":
        return make_poly_simulation(data, POLY, threads=threads), POLY.skin
    skin = SKIN_D * problem.diameter
    return make_simulation(data, problem, threads=threads, skin=skin), skin


def time_case(case: str, path: Path, data, problem: ShearLE, *, cores: int, tmp: Path,
              timing: dict) -> tuple[dict, dict]:
    """(granmix, LAMMPS) results of one case on ``cores`` threads / MPI ranks. On two or more
    cores each result also carries ``core_to_core_ns``, the one-way core-to-core latency
    measured just before and just after it (``granmix.campaign.bench.latency``: on a cloud VM
    it says whether the host ran the two vCPUs on one last-level cache)."""
    if case != "poly":
        g = time_engine(data, problem, threads=cores, skin=SKIN_D * problem.diameter, **timing)
        commands, sample = None, None
    else:
        g = time_engine(data, POLY, threads=cores, skin=POLY.skin, make=make_poly_simulation,
                        **timing)
        g.update(sample_granmix(data, POLY, steps=POLY_SAMPLE_STEPS))
        commands = lammps_commands(POLY, path, newton=POLY_NEWTON)
        sample = lammps_sample_run(POLY_SAMPLE_STEPS)
    before = one_way_latency_ns() if cores >= 2 else None
    lmp = time_lammps(path, problem, ranks=cores, tmp=tmp, commands=commands, sample=sample,
                      **timing)
    if cores >= 2:
        lmp["core_to_core_ns"] = [before, one_way_latency_ns()]
    return g, lmp


def main(argv=None) -> float:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true", help="N = 4000 and poly only")
    parser.add_argument("--steps", type=int, default=None,
                        help="timed steps per repeat (default: 2e7 / N, at least 1000)")
    parser.add_argument("--repeats", type=int, default=6, help="timed repeats per round")
    parser.add_argument("--rounds", type=int, default=2,
                        help="rounds of (granmix, LAMMPS) x (1, 2 cores); the best repeat counts")
    parser.add_argument("--budget", type=float, default=None,
                        help="seconds per engine, core count and round (default 25, full 40)")
    parser.add_argument("--warmup", type=int, default=1000)
    parser.add_argument("--cases", nargs="*", default=None,
                        help="subset of 500 4000 32000 dense poly (default: all; --quick: "
                             "4000 poly)")
    parser.add_argument("--omp", action="store_true", help="also LAMMPS with 2 OpenMP threads")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    ok, why = lammps_status()
    if not ok:
        raise SystemExit(f"LAMMPS unavailable: {why}")
    problem = ShearLE()
    cases = args.cases or (["4000", "poly"] if args.quick
                           else ["500", "4000", "32000", "dense", "poly"])
    machine = machine_info()
    print(f"# {why}; {machine['cpu']}, {machine['cores']} cores, load {machine['loadavg']}",
          flush=True)
    results = []
    with tempfile.TemporaryDirectory(prefix="granmix-vs-lammps-") as tmp:
        tmp = Path(tmp)
        for case in cases:
            path = state_file(case, problem, tmp)
            data = read_lammps_data(path)
            steps = args.steps or max(1000, int(2e7 // len(data) // 1000 * 1000))
            budget = args.budget or (25.0 if args.quick else 40.0)
            timing = {"steps": steps, "repeats": args.repeats, "warmup": args.warmup,
                      "budget_s": budget}
            for rnd in range(args.rounds):
                for cores in (1, 2):
                    g, lmp = time_case(case, path, data, problem, cores=cores, tmp=tmp,
                                       timing=timing)
                    for r in (g, lmp):
                        r.update(case=case, cores=cores, round=rnd)
                        results.append(r)
                        print(_line(r), flush=True)
            if args.omp and case != "poly":
                r = time_lammps(path, problem, ranks=1, omp_threads=2, tmp=tmp, **timing)
                r.update(case=case, cores=2, round=0)
                results.append(r)
                print(_line(r), flush=True)
    ratios = _ratios(results)
    machine["loadavg_end"] = machine_info()["loadavg"]
    _save(args.out, args.quick, problem, machine, why, results, ratios)
    from rich.console import Console

    best = {}
    for r in results:  # the table shows each engine's fastest round
        key = (r["engine"], r["case"], r["cores"])
        if key not in best or r["rate"] > best[key]["rate"]:
            best[key] = r
    Console(width=120).print(results_table(list(best.values())))
    for (case, cores), ratio in sorted(ratios.items()):
        print(f"ratio granmix/lammps case={case} cores={cores}: {ratio:.3f}")
    print(f"# load average at the end: {machine['loadavg_end']}")
    for line in _round_ratios(results):
        print(line)
    if "poly" in cases:
        for line in _poly_summary(results, ratios):
            print(line)
    ratio = ratios.get(("4000", 2), float("nan"))
    print(f"ratio granmix/lammps N=4000 cores=2: {ratio:.3f}")
    return ratio


def _line(r: dict) -> str:
    extra = ""
    if r["engine"] == "granmix":
        extra = " ".join(f"{k}={100 * r[k]:.0f}%" for k in
                         ("forces_fraction", "integrate_fraction", "neighbour_fraction",
                          "other_fraction") if k in r)
        extra += f" mem={r['bytes_per_particle']:.0f}B/particle rebuilds={r['rebuilds']}"
    else:
        extra = " ".join(f"{k}={v:.0f}%" for k, v in r["breakdown_percent"].items())
        extra += f" nbuilds={r['neighbor_builds']}"
    if "P_mean" in r:
        extra += f" P_contact={r['P_mean']:.1f}Pa Z_mean={r['Z_mean']:.3f}"
    if "core_to_core_ns" in r:
        extra += f" core_to_core={latency_text(r['core_to_core_ns'])}ns"
    return (f"{r['engine']:<10} case={r['case']:<5} N={r['n']:<6} cores={r['cores']} "
            f"round={r.get('round', 0)} "
            f"rate={r['rate']:.3e} particle-steps/s Z={r['Z']:.2f} {extra}")


def _poly_summary(results: list[dict], ratios: dict) -> list[str]:
    """The poly case's check (mean contact pressure and Z of both engines, each averaged over
    every sampling run) and its two ratio lines."""
    lines = []
    for engine in ("granmix", "lammps"):
        rows = [r for r in results if r["case"] == "poly" and r["engine"] == engine]
        if rows:
            p = sum(r["P_mean"] for r in rows) / len(rows)
            z = sum(r["Z_mean"] for r in rows) / len(rows)
            lines.append(f"# poly {engine}: contact pressure {p:.1f} Pa, Z {z:.3f} "
                         f"(mean of {len(rows)} sampling runs of {rows[0]['sample_steps']} steps)")
    return lines + [f"ratio granmix/lammps poly cores={cores}: "
                    f"{ratios.get(('poly', cores), float('nan')):.3f}" for cores in (1, 2)]


def _round_ratios(results: list[dict]) -> list[str]:
    """One line per 2-core round: its own granmix/LAMMPS ratio beside the core-to-core latencies
    around each engine's row, so that a ratio of two rows timed with the vCPUs on one cache is
    not mistaken for one of rows timed across two (the headline ratios take each engine's best
    round, whatever its latency)."""
    rows = {(r["engine"], r["case"], r["round"]): r for r in results
            if r["cores"] >= 2 and "core_to_core_ns" in r}
    lines = []
    for (engine, case, rnd), g in rows.items():
        lmp = rows.get(("lammps", case, rnd))
        if engine == "granmix" and lmp is not None:
            lines.append(f"# 2 cores case={case} round={rnd}: granmix/lammps "
                         f"{g['rate'] / lmp['rate']:.3f} (core-to-core before/after ns: granmix "
                         f"{latency_text(g['core_to_core_ns'])}, lammps "
                         f"{latency_text(lmp['core_to_core_ns'])})")
    return lines


def _ratios(results: list[dict]) -> dict:
    best = {}
    for r in results:
        if r["engine"] in ("granmix", "lammps"):
            key = (r["engine"], r["case"], r["cores"])
            best[key] = max(best.get(key, 0.0), r["rate"])
    return {(case, cores): rate / best[("lammps", case, cores)]
            for (engine, case, cores), rate in best.items()
            if engine == "granmix" and ("lammps", case, cores) in best}


def _save(out: Path, quick: bool, problem, machine, version, results, ratios):
    from dataclasses import asdict

    out.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(UTC)
    name = f"vs_lammps-{stamp:%Y%m%d-%H%M}{'-quick' if quick else ''}"
    doc = {"benchmark": "shear-LE vs LAMMPS", "date": stamp.isoformat(timespec="seconds"),
           "lammps": version, "machine": machine,
           "problem": {**asdict(problem), "dt": problem.dt, "shear_rate": problem.shear_rate,
                       "skin_over_d": SKIN_D},
           "poly_problem": {**asdict(POLY), "counts": POLY.counts, "D43": POLY.d43,
                            "k_n": POLY.k_n, "dt": POLY.dt, "shear_rate": POLY.shear_rate,
                            "skin": POLY.skin, "lammps_newton": POLY_NEWTON,
                            "sample_steps": POLY_SAMPLE_STEPS},
           "results": results,
           "ratios": {f"case={c} cores={k}": v for (c, k), v in sorted(ratios.items())}}
    (out / f"{name}.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    lines = [f"# {doc['benchmark']} {doc['date']} {version}",
             f"# machine: {machine}"] + [_line(r) for r in results] + [
        f"ratio granmix/lammps case={c} cores={k}: {v:.3f}" for (c, k), v in
        sorted(ratios.items())] + [f"# load average at the end: {machine['loadavg_end']}"] + (
        _round_ratios(results))
    (out / f"{name}.txt").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
