"""plane-shear side by side: granmix (1 and 2 numba threads) against LAMMPS (1 and 2 MPI ranks).

    .venv/bin/python benchmarks/vs_lammps_plane.py            # N = 4000 and 32000, ~5 minutes
    .venv/bin/python benchmarks/vs_lammps_plane.py --cases 4000

Problem: the plane-shear cell of ``_plane_bench.plane_bench_config``
(monodisperse 5 mm grains, default law: k_n = 1e4 P d, e = 0.6, mu_p = 0.53, dt = t_c / 50;
P = 2 kPa, I = 0.1, no gravity). State: about 4000 flow grains between two rough plates of two
frozen-grain layers (Lx = Lz = 14 D43, 18.4 D43 of bed), compacted and ramped by the numba
engine's own protocol (``plane_bench_cell``), so both engines start sheared and dense. 32000:
that state tiled 4 x 2 in x and z (``tiled_plane_cell``: plates tiled too).

Both engines run that same state with the same law, dt, skin (granmix's default 0.1 d_min),
servo (damped, shear-phase damping) and plate drive; granmix with its default symplectic Euler
and its rigid groups, LAMMPS with the backend's own input (``plane_lammps_commands``:
``pair granular`` with per-pair restitution, ``fix nve/sphere``, ``fix freeze`` bottom plate,
``fix rigid`` top plate with ``addforce`` + ``viscous``). Rates are N_flow x steps / wall of the
fastest of ``--repeats`` timed runs after ``--warmup`` untimed steps (compilation, first lists);
the plate grains are not counted in N. LAMMPS' time is its own ``Loop time`` (set-up excluded,
as granmix's warm-up). The machine is shared: the load average is recorded before and after.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from datetime import UTC, datetime
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from _lammps_env import lammps_status  # noqa: E402
from _lammps_shear import run_job  # noqa: E402
from _plane_bench import (  # noqa: E402
    plane_bench_cell,
    plane_bench_config,
    plane_lammps_commands,
    tiled_plane_cell,
    time_numba_plane,
)
from granmix.campaign.bench import machine_info  # noqa: E402
from vs_lammps import _ratios  # noqa: E402

RESULTS = HERE / "results"
TILES = {"4000": (1, 1), "32000": (4, 2)}


def time_lammps_plane(cfg, cell, *, ranks: int, steps: int, repeats: int, warmup: int,
                      tmp: Path) -> dict:
    folder = tmp / f"lmp-{len(cell.simulation.x)}-{ranks}"
    folder.mkdir()
    commands = plane_lammps_commands(cfg, cell, folder)
    runs = [{"label": "warmup", "steps": warmup}] + [
        {"label": f"timed{k}", "steps": steps} for k in range(repeats)]
    res = run_job(commands, runs, ranks=ranks, report=("granmix_Z",))
    n = cell.n_free
    timed = res["loop_s"][1:]
    return {"engine": "lammps", "n": n, "n_wall": cell.n_frozen, "threads": ranks,
            "steps": steps, "wall_s": [t for t, _ in timed],
            "rate": max(n * k / t for t, k in timed), "Z": res["runs"][-1]["granmix_Z"],
            "breakdown_percent": res["breakdown"], "neighbor_builds": res["neighbor_builds"]}


def _line(r: dict) -> str:
    extra = ""
    if r["engine"] == "lammps":
        extra = " " + " ".join(f"{k}={v:.0f}%" for k, v in r["breakdown_percent"].items())
    return (f"{r['engine']:<8} case={r['case']:<5} N={r['n']:<6} walls={r['n_wall']:<5} "
            f"cores={r['cores']} rate={r['rate']:.3e} particle-steps/s Z={r['Z']:.2f}{extra}")


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--cases", nargs="*", default=["4000", "32000"], choices=list(TILES))
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--warmup", type=int, default=500)
    parser.add_argument("--steps", type=int, default=None,
                        help="timed steps per repeat (default: 2e7 / N, at least 500)")
    parser.add_argument("--out", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    ok, why = lammps_status()
    if not ok:
        raise SystemExit(f"LAMMPS unavailable: {why}")
    machine = machine_info()
    print(f"# {why}; {machine['cpu']}, {machine['cores']} cores, load {machine['loadavg']}",
          flush=True)
    t0 = time.perf_counter()
    cfg = plane_bench_config()
    base, V = plane_bench_cell(cfg, threads=2)
    prep = time.perf_counter() - t0
    print(f"# state: {base.n_free} flow + {base.n_frozen} plate grains, V = {V:.3f} m/s, "
          f"made in {prep:.0f} s", flush=True)
    results = []
    with tempfile.TemporaryDirectory(prefix="granmix-vs-lammps-plane-") as tmp:
        tmp = Path(tmp)
        for case in args.cases:
            cell = tiled_plane_cell(base, V, *TILES[case])
            steps = args.steps or max(500, int(2e7 // cell.n_free // 100 * 100))
            timing = {"steps": steps, "repeats": args.repeats, "warmup": args.warmup}
            for cores in (1, 2):
                g = time_numba_plane(cell, V, threads=cores, **timing)
                lmp = time_lammps_plane(cfg, cell, ranks=cores, tmp=tmp, **timing)
                for r in (g, lmp):
                    r.update(case=case, cores=cores)
                    results.append(r)
                    print(_line(r), flush=True)
    ratios = _ratios(results)
    machine["loadavg_end"] = machine_info()["loadavg"]
    doc = {"benchmark": "plane-shear vs LAMMPS", "lammps": why, "machine": machine,
           "date": datetime.now(UTC).isoformat(timespec="seconds"),
           "problem": {"config": cfg.resolved(), "top_speed": V, "dt": base.simulation.dt,
                       "tiles": {c: TILES[c] for c in args.cases}, "state_seconds": prep},
           "results": results,
           "ratios": {f"case={c} cores={k}": v for (c, k), v in sorted(ratios.items())}}
    lines = [f"ratio granmix/lammps case={c} cores={k}: {v:.3f}"
             for (c, k), v in sorted(ratios.items())]
    print("\n".join(lines))
    print(f"# load average at the end: {machine['loadavg_end']}")
    args.out.mkdir(parents=True, exist_ok=True)
    name = f"plane-{datetime.now(UTC):%Y%m%d-%H%M}"
    (args.out / f"{name}.json").write_text(json.dumps(doc, indent=1, default=float) + "\n")
    (args.out / f"{name}.txt").write_text("\n".join(
        [f"# {doc['benchmark']} {doc['date']} {why}", f"# machine: {machine}",
         f"# state: {base.n_free} flow + {base.n_frozen} plate grains (4000 case; 32000: x8)"]
        + [_line(r) for r in results] + lines) + "\n")
    return doc


if __name__ == "__main__":
    main()
