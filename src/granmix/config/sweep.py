"""A sweep config: one run config plus a ``[sweep]`` table of state points.

Example::

    [sweep]
    inertial_numbers = [0.003, 0.01, 0.03, 0.1, 0.3]   # or top_speeds = [...] [m/s]
    # or: log_range = { start = 0.003, stop = 0.5, num = 8 }  (inertial numbers)
    label = "mono-5mm"                                   # names the mixture in tables/figures
    chain = true          # each point starts from its neighbour's steady state (no compaction)
    chains = 2            # with chain: the points dealt into 2 chains that run side by side
    replicas = 2          # or one per point: independent realisations (seeds seed, seed+1, ...)

    [mixture] ... [cell] ... [state] pressure = 2000.0 ... (as a run config, without the drive)
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from granmix.config.errors import format_validation_error
from granmix.config.mixture import ConfigFileError, read_toml
from granmix.config.run import RunConfig, job_identity


class LogRange(BaseModel):
    model_config = ConfigDict(extra="forbid")

    start: float = Field(gt=0.0, description="first value")
    stop: float = Field(gt=0.0, description="last value")
    num: int = Field(ge=1, le=1000, description="number of values")


#: Widest ratio of drives between neighbours of a chain that the sweep accepts without a note.
#: Measured (docs/protocol.md#chained-sweeps): steps of 2.5x and 4.3x down relaxed within the
#: steady-state test and agreed with independent runs; steps of 6.5x (a 2-5 mm mixture, I = 0.196
#: -> 0.03: mu drifted for 32 strain) and 7.7-8x (one size: over-compaction, 30 strain instead
#: of 4; mu 4 % high) did not.
WIDE_CHAIN_STEP = 5.0


class SweepSpec(BaseModel):
    """The state points of a sweep: inertial numbers or top-plate speeds."""

    model_config = ConfigDict(extra="forbid")

    inertial_numbers: list[float] | None = Field(None, description="target I values [-]")
    top_speeds: list[float] | None = Field(None, description="top-plate speeds [m/s]")
    log_range: LogRange | None = Field(None, description="log-spaced inertial numbers")
    label: str = Field("", description="name of the mixture in tables and figures")
    window_strains: list[float] | None = Field(None, description=(
        "sampling window of each state point [strain], in the order of the points (log_range: "
        "ascending I); replaces sampling.window_strain point by point"))
    replicas: int | list[int] = Field(1, description=(
        "independent realisations of each state point [-]: realisation k starts from its own "
        "packing, seed + k; one number for every point or one per point, in the order of the "
        "points (log_range: ascending I); tables keep a row per run, the calibration one per "
        "state point (docs/calibration.md#replicas)"))
    chain: bool = Field(False, description=(
        "start each state point from the final (steady) state of its neighbour instead of a "
        "freshly compacted packing, from the highest inertial number (top speed) down; the "
        "first point runs as an independent one (docs/protocol.md#chained-sweeps)"))
    chains: int = Field(1, ge=1, le=100, description=(
        "with chain: the number of chains, run side by side on as many workers [-]: the "
        "points, from the highest drive down, are dealt in turn to chains 1, 2, ..., chains, "
        "each headed by an independent run (docs/protocol.md#chained-sweeps)"))

    @model_validator(mode="after")
    def _one_source(self):
        given = [x is not None for x in (self.inertial_numbers, self.top_speeds,
                                         self.log_range)]
        if sum(given) != 1:
            raise ValueError("give exactly one of inertial_numbers, top_speeds or log_range")
        for name in ("inertial_numbers", "top_speeds", "window_strains"):
            vals = getattr(self, name)
            if vals is not None and (not vals or any(not (v > 0) for v in vals)):
                raise ValueError(f"{name} must be a non-empty list of numbers > 0")
        return self

    @field_validator("replicas", mode="before")
    @classmethod
    def _replica_range(cls, value):
        counts = value if isinstance(value, list) else [value]
        if not counts or any(isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 100
                             for n in counts):
            raise ValueError("must be an integer from 1 to 100, or a non-empty list of them "
                             "(one per state point)")
        return value

    def drive(self) -> tuple[Literal["inertial_number", "top_speed"], list[float]]:
        """(state key, values) of the sweep, in the given order."""
        if self.top_speeds is not None:
            return "top_speed", list(self.top_speeds)
        if self.log_range is not None:
            r = self.log_range
            return "inertial_number", np.geomspace(r.start, r.stop, r.num).tolist()
        return "inertial_number", list(self.inertial_numbers)

    def chain_groups(self) -> list[list[int]]:
        """Indices of the points of each chain, in chain order: the highest drive first, then
        down (docs/protocol.md#chained-sweeps: the dilated state at the higher I compacts
        quickly under the pressure servo at the next lower one). The points in descending
        order are dealt in turn to the ``chains`` chains, so every chain is headed by one of
        the highest drives, where the start from compaction is cheapest, and the chains share
        the expensive low drives."""
        _, values = self.drive()
        order = sorted(range(len(values)), key=lambda k: -values[k])
        return [order[c::self.chains] for c in range(min(self.chains, len(order)))]

    def widest_chain_step(self) -> tuple[float, float] | None:
        """(higher, lower) drive of the widest step between neighbours of a chain, by ratio
        (of steps whose ratios agree to three decimals, the lowest: low drives relax slowest);
        None without ``chain`` or without a step."""
        if not self.chain:
            return None
        _, values = self.drive()
        steps = [(values[a], values[b]) for group in self.chain_groups()
                 for a, b in zip(group[:-1], group[1:], strict=True)]
        return max(steps, key=lambda hl: (round(hl[0] / hl[1], 3), -hl[1]), default=None)

    def chain_step_note(self) -> str | None:
        """One line for the sweep's log when a chain steps down by more than WIDE_CHAIN_STEP."""
        step = self.widest_chain_step()
        if step is None or step[0] / step[1] <= WIDE_CHAIN_STEP:
            return None
        key, _ = self.drive()
        name = "I" if key == "inertial_number" else "V"
        return (f"chain steps of up to {step[0] / step[1]:.1f}x between neighbours ({name} "
                f"{step[0]:.4g} -> {step[1]:.4g}): a chained start that far below its neighbour "
                f"can relax over tens of strain; fewer chains or closer points keep the steps "
                f"under {WIDE_CHAIN_STEP:g}x (docs/protocol.md#chained-sweeps)")

    def replica_counts(self, n_points: int) -> list[int]:
        """Realisations of each of the ``n_points`` state points, in their order."""
        if isinstance(self.replicas, int):
            return [self.replicas] * n_points
        return list(self.replicas)


def _point_tag(key: str, value: float) -> str:
    """The state point's part of a job name: ``I0.1`` (inertial number) or ``V0.5`` (speed)."""
    return f"{'I' if key == 'inertial_number' else 'V'}{value:.4g}"


def _config_hash(resolved: dict, start: str | None = None) -> str:
    """Short hash of what a job computes: the checkpoint cadence does not change the result;
    a chained job's start (its neighbour's job name, "" for the chain's first) does."""
    physics = {k: v for k, v in job_identity(resolved).items() if k != "checkpoint"}
    if start is not None:
        physics["chained_from"] = start
    return hashlib.sha256(json.dumps(physics, sort_keys=True).encode()).hexdigest()[:10]


class SweepConfig(BaseModel):
    """A sweep: the run config of every point (``base``) and the points (``sweep``)."""

    model_config = ConfigDict(extra="forbid")

    sweep: SweepSpec
    base: dict

    @classmethod
    def from_dict(cls, data: dict, source: str = "config") -> SweepConfig:
        data = dict(data)
        if not isinstance(data.get("sweep"), dict):
            raise ConfigFileError(Path(source), [
                f"{source}: sweep: missing [sweep] table (a sweep config is a run config plus "
                "[sweep] with inertial_numbers, top_speeds or log_range; use granmix run for "
                "a single run)"])
        try:
            spec = SweepSpec.model_validate(data.pop("sweep", None))
        except ValidationError as exc:
            lines = [ln.replace(f"{source}: ", f"{source}: sweep.", 1)
                     for ln in format_validation_error(exc, source, SweepSpec)]
            raise ConfigFileError(Path(source), lines) from None
        sweep = cls(sweep=spec, base=data)
        points = sweep._point_jobs(source)  # every point valid now
        key, values = spec.drive()
        if spec.chain:
            backend = points[0][1].engine.backend
            problem = ("needs at least 2 state points (there is 1): give more, or set "
                       "chain = false" if len(values) < 2 else
                       f"is for the numba engine only (engine.backend = {backend!r} writes no "
                       "final state to start from): set chain = false or engine.backend = "
                       "'numba'" if backend != "numba" else None)
            if problem:
                raise ConfigFileError(Path(source), [f"{source}: sweep.chain: {problem}"])
            if spec.chains > len(values):
                raise ConfigFileError(Path(source), [
                    f"{source}: sweep.chains: {spec.chains} chains for {len(values)} state "
                    f"points: give at most {len(values)}"])
            if max(spec.replica_counts(len(values))) > 1:
                raise ConfigFileError(Path(source), [
                    f"{source}: sweep.replicas: must be 1 in a chained sweep (a chain is one "
                    "realisation): set chain = false, or run one sweep per seed"])
        elif spec.chains != 1:
            raise ConfigFileError(Path(source), [
                f"{source}: sweep.chains: {spec.chains} without chain = true: set chain = true, "
                "or leave chains out (independent points all run side by side anyway)"])
        names = [name for name, _ in points]
        for k, name in enumerate(names):
            if name in names[:k]:
                field = "log_range" if spec.log_range is not None else f"{key}s"
                raise ConfigFileError(Path(source), [
                    f"{source}: sweep.{field}: {values[k]:g} appears twice (points "
                    f"{names.index(name)} and {k} are the same job {name}); give each state "
                    "point once"])
        return sweep

    def _point_jobs(self, source: str) -> list[tuple[str, RunConfig]]:
        """(job name, RunConfig) of each state point's first realisation, in the points' order."""
        key, values = self.sweep.drive()
        windows = self.sweep.window_strains or [None] * len(values)
        counts = self.sweep.replica_counts(len(values))
        for field, given in (("window_strains", windows), ("replicas", counts)):
            if len(given) != len(values):
                raise ConfigFileError(Path(source), [
                    f"{source}: sweep.{field}: {len(given)} values for {len(values)} "
                    "state points: give one per point"])
        cfgs = []
        for v, window in zip(values, windows, strict=True):
            data = json.loads(json.dumps(self.base))
            state = {kk: vv for kk, vv in data.get("state", {}).items()
                     if kk not in ("inertial_number", "top_speed")}
            state[key] = float(v)
            data["state"] = state
            if window is not None:
                data["sampling"] = {**data.get("sampling", {}), "window_strain": float(window)}
            try:
                cfg = RunConfig.model_validate(data)
            except ValidationError as exc:
                raise ConfigFileError(Path(source),
                                      format_validation_error(exc, source, RunConfig)) from None
            cfgs.append(cfg)
        names = [f"{_point_tag(key, v)}_{_config_hash(c.resolved())}"
                 for v, c in zip(values, cfgs, strict=True)]
        if self.sweep.chain:  # a job's start is part of what it computes: in its name
            for group in self.sweep.chain_groups():
                previous = ""
                for k in group:
                    names[k] = (f"{_point_tag(key, values[k])}_"
                                f"{_config_hash(cfgs[k].resolved(), previous)}")
                    previous = names[k]
        return list(zip(names, cfgs, strict=True))

    def run_configs(self, source: str = "config") -> list[tuple[str, RunConfig]]:
        """(job name, RunConfig) per run: each point's realisations in turn, in the sweep's order.

        The name is the state point and a hash of the resolved config (``I0.1_3f9a0c12de``):
        the same point of the same config has the same folder wherever it stands in the list,
        and any change of what the job computes gives a new folder (the checkpoint cadence
        is left out of the hash: it does not change the result). A further realisation of a
        point (``replicas``) runs with seed + k and says its seed in its name
        (``I0.1_s2_<hash>``); the first keeps the name it has without replicas.
        """
        points = self._point_jobs(source)
        key, values = self.sweep.drive()
        counts = self.sweep.replica_counts(len(points))
        jobs = []
        for (name, cfg), value, count in zip(points, values, counts, strict=True):
            jobs.append((name, cfg))
            tag = _point_tag(key, value)
            for k in range(1, count):
                replica = cfg.model_copy(update={"seed": cfg.seed + k})
                jobs.append((f"{tag}_s{replica.seed}_{_config_hash(replica.resolved())}",
                             replica))
        return jobs

    def chain_starts(self) -> dict[str, str | None]:
        """Job name -> the job it starts from (None: from compaction), chain by chain in chain
        order; empty for a sweep without ``chain``."""
        if not self.sweep.chain:
            return {}
        jobs = self.run_configs()
        starts = {}
        for group in self.sweep.chain_groups():
            order = [jobs[k][0] for k in group]
            starts.update({name: (order[i - 1] if i else None) for i, name in enumerate(order)})
        return starts


def load_sweep_config(path: str | Path) -> SweepConfig:
    """Read and validate a sweep config file."""
    path = Path(path)
    return SweepConfig.from_dict(read_toml(path), str(path))
