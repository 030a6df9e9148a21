"""One shear-cell experiment from a RunConfig: build, compact, ramp, reach steady state, sample.

Protocol (SPEC.md section 4; every number is a config field):

1. **Build** the cell (:mod:`granmix.campaign.cell`): rough frozen-grain plates, a loose random
   bed between them, the top plate as a rigid group with a pressure servo.
2. **Compact** under P with the shear off for ``protocol.compaction_time`` t_p
   (t_p = D43 sqrt(rho_s / P)). The servo is the damped rigid-body law
   ``M dv_y/dt = F_y + P A - c v_y`` with ``c = P A / v_c`` and ``v_c = 0.5 sqrt(P / rho_s)``:
   the plate approaches the loose bed at most at v_c, slow enough that no impact overlaps the
   grains by more than ~0.4 % of d (v_c sqrt(m / k_n) / d = 0.5 / sqrt(kappa) for k_n =
   kappa P d), and the mean force on it equals P A whenever its mean velocity vanishes (steady
   state), whatever c: over a window, <F_y> / (P A) - 1 = <v_y> / v_c.
3. **Ramp** the plate's x velocity linearly from 0 to V over ``ramp_strain``.
4. **Transient**: shear in chunks of a tenth of ``steady_window_strain``, recording the chunk
   mean of the plate's shear force, the plate gap and the bed's mean x velocity; steady once
   :func:`granmix.rheology.steady_state.steady_start` passes on the last 10 chunks (or after
   ``max_transient_strain``: then run.json says ``"steady": false``).
5. **Sample** a snapshot every interval (strain or time) over the window (strain or time).

V comes from ``state.top_speed`` or from the target inertial number:
V = I H sqrt(P / rho_s) / D43 with H the plate gap after compaction.
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from granmix import __version__
from granmix.campaign.bulk_cell import build_bulk_cell
from granmix.campaign.cell import build_cell
from granmix.campaign.progress import RunProgress
from granmix.config.run import RunConfig, inertial_time
from granmix.core.errors import GranmixError, InputError
from granmix.rheology.steady_state import steady_start
from granmix.snapshots import SnapshotWriter
from granmix.snapshots.atomic import atomic_write_json, ensure_writable_dir

STEADY_CHUNKS = 10  # chunks per steady window (the criterion's sample count)


def _versions() -> dict:
    import numba

    return {"granmix": __version__, "numpy": np.__version__, "numba": numba.__version__,
            "python": platform.python_version()}


class ShearRun:
    """The protocol's state machine around one cell (see the module docstring).

    A cell (plane-shear :class:`~granmix.campaign.cell.Cell` or Lees-Edwards
    :class:`~granmix.campaign.bulk_cell.BulkCell`) provides ``simulation``, ``gap()`` (plate gap or
    box height [m]), ``set_drive(V)`` (velocity difference across the gap [m/s]),
    ``run_chunk(n)`` -> ``{"normal_stress", "shear_stress"}`` chunk means [Pa],
    ``steady_series()`` (what must stop drifting besides the gap), ``start_shear()`` and
    ``snapshot_frame(frame)``.
    """

    def __init__(self, cfg: RunConfig, cell, progress: RunProgress):
        self.cfg, self.cell, self.progress = cfg, cell, progress
        self.P = cfg.state.pressure
        self.t_p = inertial_time(cell.D43, cell.rho_s, self.P)
        self.V = 0.0
        self.gap = cell.gap()
        self.history: list[dict] = []
        self.strain = 0.0

    @property
    def sim(self):
        return self.cell.simulation

    # ------------------------------------------------------------------ helpers
    def steps_for_time(self, t: float) -> int:
        return max(1, int(round(t / self.sim.dt)))

    def shear_rate(self) -> float:
        return self.V / self.gap if self.gap > 0 else 0.0

    def steps_for_strain(self, strain: float) -> int:
        rate = self.shear_rate()
        if rate <= 0:
            raise InputError("top_speed", self.V, "> 0 m/s for a strain-based interval")
        return self.steps_for_time(strain / rate)

    def _chunk(self, n_steps: int, phase: str) -> dict:
        """Run n_steps; return the chunk-mean stresses on the cell's boundary [Pa]."""
        stress = self.cell.run_chunk(n_steps)
        self.gap = self.cell.gap()
        self.strain += self.shear_rate() * n_steps * self.sim.dt
        self.progress.update(phase, self.strain, stress["normal_stress"] / self.P - 1.0,
                             self.sim)
        return stress

    # ------------------------------------------------------------------ phases
    def compact(self) -> None:
        total = self.steps_for_time(self.cfg.protocol.compaction_time * self.t_p)
        n_chunks = 20
        for _ in range(n_chunks):
            self._chunk(max(1, total // n_chunks), "compaction")

    def drive_speed(self) -> float:
        """V [m/s]: given, or from the target I = V/H D43 / sqrt(P/rho_s) with H the gap."""
        s = self.cfg.state
        if s.top_speed is not None:
            return s.top_speed
        return s.inertial_number * self.gap * math.sqrt(self.P / self.cell.rho_s) / self.cell.D43

    def ramp(self, V: float) -> None:
        self.strain = 0.0
        n = 10
        ramp = self.cfg.protocol.ramp_strain
        for k in range(1, n + 1):
            self.V = V * k / n
            self.cell.set_drive(self.V)
            if ramp > 0:
                self._chunk(self.steps_for_strain(ramp / n), "ramp")

    def transient(self) -> tuple[bool, float]:
        """Shear until steady; returns (steady, strain at the steady start)."""
        p = self.cfg.protocol
        chunk = p.steady_window_strain / STEADY_CHUNKS
        start = self.strain
        while self.strain - start < p.max_transient_strain:
            stress = self._chunk(self.steps_for_strain(chunk), "transient")
            self.history.append({"gap": self.gap, **self.cell.steady_series(stress)})
            if len(self.history) >= STEADY_CHUNKS:
                last = self.history[-STEADY_CHUNKS:]
                series = {k: np.array([h[k] for h in last]) for k in last[0]}
                gap = series.pop("gap")
                # The gap must settle ten times tighter than the rest: the pressure error of
                # the sampling window is <v_y> / v_c, i.e. the gap's drift (see cell.servo).
                rest_ok = steady_start(series, STEADY_CHUNKS, p.steady_rel_tol) is not None
                gap_ok = steady_start({"gap": gap}, STEADY_CHUNKS,
                                      p.steady_rel_tol / 10) is not None
                if rest_ok and gap_ok:
                    return True, self.strain
        return False, self.strain

    def sample(self, writer: SnapshotWriter) -> dict:
        s = self.cfg.sampling
        if s.interval_strain is not None:
            every = self.steps_for_strain(s.interval_strain)
        else:
            every = self.steps_for_time(s.interval_time)
        window_steps = (self.steps_for_strain(s.window_strain) if s.window_strain is not None
                        else self.steps_for_time(s.window_time))
        n_snap = max(2, int(round(window_steps / every)))
        stresses = []
        writer.write(self.cell.snapshot_frame(self.sim.frame()))
        for _ in range(n_snap - 1):
            stresses.append(self._chunk(every, "sampling"))
            writer.write(self.cell.snapshot_frame(self.sim.frame()))
        normal = float(np.mean([x["normal_stress"] for x in stresses]))
        shear = float(np.mean([x["shear_stress"] for x in stresses]))
        return {"n_snapshots": n_snap, "plate_normal_stress": normal,
                "pressure_error": abs(normal - self.P) / self.P,
                # Shear stress / normal stress on the top plate (None without plates).
                "plate_friction": shear / normal if math.isfinite(shear) and normal else None,
                "sampling_strain": (n_snap - 1) * every * self.sim.dt * self.shear_rate()}


def _check_output(out: Path, force: bool) -> None:
    run_json = out / "run.json"
    if run_json.exists() and not force:
        try:
            done = json.loads(run_json.read_text()).get("complete", False)
        except (OSError, ValueError):
            done = False
        if done:
            raise InputError("--out", str(out), "a folder without a complete run "
                                                "(use --force to overwrite)")


def run_experiment(cfg: RunConfig, out, *, label: str = "", threads: int | None = None,
                   force: bool = False, resume: bool = False, quiet: bool = False) -> dict:
    """Run one experiment into ``out`` (snapshots.h5, run.json); returns run.json's content."""
    out = ensure_writable_dir(Path(out))
    _check_output(out, force)
    if resume:
        raise InputError("--resume", True, "not available yet: checkpoints are issue 8")
    wall0 = time.monotonic()
    cell = (build_bulk_cell(cfg, threads=threads) if cfg.cell.kind == "lees_edwards"
            else build_cell(cfg, threads=threads))
    progress = RunProgress(quiet=quiet)
    run = ShearRun(cfg, cell, progress)
    snapshots = out / "snapshots.h5"
    if snapshots.exists():
        snapshots.unlink()
    (out / "run.json").unlink(missing_ok=True)
    with progress:
        run.compact()
        cell.start_shear()
        V = run.drive_speed()
        run.ramp(V)
        steady, steady_strain = run.transient()
        steady_time = run.sim.time
        steps0, t0 = run.sim.step_count, time.monotonic()
        with SnapshotWriter(snapshots, cell.snapshot_attrs(cfg), mode="w") as writer:
            sampled = run.sample(writer)
        speed = cell.n_free * (run.sim.step_count - steps0) / max(time.monotonic() - t0, 1e-9)
    info = {
        "complete": True,
        "label": label,
        "config": cfg.resolved(),
        "versions": _versions(),
        "seed": cfg.seed,
        "wall_time": time.monotonic() - wall0,
        "steady": steady,
        "steady_time": steady_time,
        "steady_strain": steady_strain,
        "top_speed": V,
        "target_inertial_number": cfg.state.inertial_number,
        "pressure": run.P,
        "gap": run.gap,
        "D43": cell.D43,
        "rho_s": cell.rho_s,
        "k_n": cell.simulation.law.k_n,
        "dt": run.sim.dt,
        "t_c": run.sim.t_c,
        "n_particles": cell.n_free,
        "n_wall_particles": cell.n_frozen,
        "geometry": cfg.cell.kind,
        "mean_contact_number": run.sim.mean_contact_number(),
        "particle_steps_per_second": speed,
        **sampled,
    }
    if not math.isfinite(info["pressure_error"]):
        raise GranmixError("run: the top plate lost contact with the bed during sampling")
    atomic_write_json(out / "run.json", info)
    return info
