"""Sweep folders laid out as ``granmix sweep`` writes them, with synthetic numbers (the paper's
laws plus noise, synthetic_sweeps.py) and real coarse-grained profiles of random two-phase
frames between walls: for the report tests, which check what the report shows of given files."""

import json
import sys
from pathlib import Path

import numpy as np

from granmix.cg.pipeline import write_netcdf
from granmix.core.frame import Box, Contacts, Frame, Particles
from granmix.rheology.measures import coarse_grain_frames

sys.path.insert(0, str(Path(__file__).parent))
from synthetic_sweeps import sweep  # noqa: E402


def sheared_frame(seed: int, d=(0.004, 0.006), n=240, V=0.2) -> Frame:
    """Random two-phase grains between two frozen layers, velocities ~ linear shear profile."""
    rng = np.random.default_rng(seed)
    L = np.array([0.05, 0.1, 0.05])
    pos = rng.uniform(0, 1, (n, 3)) * L
    frozen = np.zeros(n, bool)
    frozen[:20] = True
    pos[:10, 1] = 0.002
    pos[10:20, 1] = L[1] - 0.002
    phase = rng.integers(0, 2, n)
    radius = 0.5 * np.asarray(d)[phase]
    mass = 1050.0 * 4.0 / 3.0 * np.pi * radius**3
    vel = rng.normal(scale=0.01, size=(n, 3))
    vel[:, 0] += V * pos[:, 1] / L[1]
    parts = Particles(np.arange(n), phase, radius, mass, pos, vel, np.zeros((n, 3)), frozen)
    i = rng.integers(0, n, 300)
    j = (i + 1 + rng.integers(0, n - 1, 300)) % n
    keep = ~(frozen[i] & frozen[j])
    i, j = i[keep], j[keep]
    b = (pos[j] - pos[i]) * 0.1
    f = -200.0 * b + rng.normal(scale=0.05, size=b.shape)
    contacts = Contacts(i, j, f, b, pos[i] + 0.5 * b)
    walls = {"bottom_y": np.array(0.002), "top_y": np.array(L[1] - 0.002)}
    return Frame(0.0, Box((0, 0, 0), L, (True, False, True)), parts, contacts, walls)


def write_sweep(folder: Path, mixture_phases: list[dict], mixture, label: str, *, n=8,
                seed=0, unsteady=(), profiles: bool = True) -> "object":
    """A sweep folder with ``n`` finished runs (the first with profiles.nc when ``profiles``);
    returns its results table."""
    folder.mkdir(parents=True)
    table = sweep(mixture, label, n=n, I_range=(0.005, 0.5), seed=seed)
    table.insert(0, "job", [f"I_{k:02d}" for k in range(n)])
    table["P"] = 2000.0 * (1 + 0.001 * np.arange(n))
    table["P_stderr"] = 5.0
    table["pressure_error"] = 0.002
    table["steady"] = [f"I_{k:02d}" not in unsteady for k in range(n)]
    config = {"mixture": {"phase": mixture_phases},
              "cell": {"kind": "plane_shear", "length_x": 10.0, "length_z": 10.0,
                       "bed_height": 20.0, "gravity": "none"},
              "engine": {"backend": "numba"}}
    (folder / "sweep.json").write_text(json.dumps(
        {**config, "sweep": {"label": label, "inertial_numbers": list(table["I"])}}))
    runs = folder / "runs"
    for k, row in table.iterrows():
        run = runs / row["job"]
        run.mkdir(parents=True)
        (run / "run.json").write_text(json.dumps({
            "complete": True, "label": label, "config": config, "wall_time": 10.0 + k,
            "versions": {"granmix": "0.1.0", "numpy": "2", "numba": "0.6", "python": "3.11"},
            "steady": bool(row["steady"]), "pressure": 2000.0, "top_speed": 0.2,
            "pressure_error": 0.002, "n_snapshots": 40, "n_particles": 240,
            "n_wall_particles": 20, "dt": 1e-5}))
        summary = {"mode": "simple_shear", "n_frames": 40}
        for c in ("I", "mu", "phi", "Theta", "P"):
            summary[c] = {"value": float(row[c]), "stderr": float(row[f"{c}_stderr"]),
                          "block_converged": True}
        if len(mixture_phases) > 1:  # a mixture: each phase's shares (docs/phases.md)
            conc = np.array([p["fraction"] for p in mixture_phases]) * (1 + 0.01 * k)
            conc /= conc.sum()
            summary["phases"] = [{"phase": p, "concentration": float(c),
                                  "pressure_share": float(c), "shear_stress_share": float(c),
                                  "velocity_x": 0.1, "T": 1e-4} for p, c in enumerate(conc)]
        (run / "summary.json").write_text(json.dumps(summary))
    if profiles:
        frames = [sheared_frame(s) for s in range(3)]
        ds, _ = coarse_grain_frames(frames, {"D43": 0.005, "rho_s": 1050.0,
                                             "geometry": "plane_shear", "gravity": (0, 0, 0)},
                                    n_bins=20, wall_exclusion=1.0)
        write_netcdf(ds, runs / table["job"][0] / "profiles.nc")
    table.to_csv(folder / "results.csv", index=False)
    (folder / "sweep_status.json").write_text(json.dumps({"complete": n, "failed": {}}))
    return table
