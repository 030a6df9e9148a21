"""Progress of runs and sweeps: a live line on a terminal, plain lines otherwise, and log files.

- :class:`LogFile`: ``run.log`` / ``sweep.log``, one time-stamped line per event (phases,
  chunks, the steady test, warnings, timings), appended and flushed line by line so that a
  killed process leaves every line it logged.
- :class:`RunProgress`: one run's phase, strain, pressure error, speed and ETA; a live line when
  the console is a terminal, a plain line at most every ``PLAIN_INTERVAL`` seconds (and at each
  phase change) when it is not (batch jobs, ``| tee``).
- :class:`SweepProgress`: jobs done / running / left with an ETA, the same way.

The run's ETA is an upper bound: it assumes the transient lasts ``max_transient_strain``
(it usually ends sooner, when the steady test passes); rates are the run's own steps per second.
"""

from __future__ import annotations

import time
from datetime import UTC, datetime
from pathlib import Path

from rich.console import Console
from rich.live import Live
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.text import Text

PLAIN_INTERVAL = 10.0  # [s] between two plain progress lines of a run
COMPACTION_CHUNKS = 20  # chunks of the compaction phase (the protocol's, for the ETA)


def _clock(seconds: float | None) -> str:
    if seconds is None or seconds != seconds or seconds == float("inf"):
        return "?"
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else (f"{m}m{s:02d}s" if m else f"{s}s")


class LogFile:
    """Append time-stamped lines to ``path`` (None: a no-op)."""

    def __init__(self, path):
        self.path = None if path is None else Path(path)

    def __call__(self, message: str) -> None:
        if self.path is None:
            return
        stamp = datetime.now(UTC).strftime("%Y-%m-%dT%H:%M:%SZ")
        try:
            with open(self.path, "a", encoding="utf-8") as fh:
                fh.write(f"{stamp} {message}\n")
        except OSError:
            pass  # a log line must never stop a run; the outputs report write errors


class RunProgress:
    """Progress of one run. ``quiet=True`` prints nothing (the log is still written).

    Parameters
    ----------
    log : path of ``run.log``, or None
    plan : the run's resolved config (dict), for the ETA; None: no ETA
    """

    def __init__(self, quiet: bool = False, console: Console | None = None, *, log=None,
                 plan: dict | None = None):
        self.quiet = quiet
        self.console = console or Console(stderr=True)
        self.log = LogFile(log)
        self.plan = plan or {}
        self._live: Live | None = None
        self._t = self._t_plain = self._t0 = time.monotonic()
        self._steps, self._strain, self._sampling_from = 0, 0.0, 0.0
        self._phase = None
        self._compaction_chunks = 0
        self._first = True

    def __enter__(self) -> RunProgress:
        self.log(f"run started ({self.plan.get('cell', {}).get('kind', '?')} cell, "
                 f"seed {self.plan.get('seed', '?')})")
        if not self.quiet and self.console.is_terminal:
            self._live = Live(Text("starting"), console=self.console, refresh_per_second=4,
                              transient=True)
            self._live.__enter__()
        return self

    def __exit__(self, exc_type, *rest) -> None:
        if self._live is not None:
            self._live.__exit__(exc_type, *rest)
            self._live = None
        wall = time.monotonic() - self._t0
        if exc_type is None:
            self.log(f"run finished after {wall:.1f} s (this session)")
        else:
            self.log(f"run stopped ({exc_type.__name__}) after {wall:.1f} s (this session)")

    def note(self, message: str) -> None:
        """A line for the log (and, unless quiet, the console): steady test, warnings."""
        self.log(message)
        if not self.quiet:
            self.console.print(message, highlight=False, markup=False, soft_wrap=True)

    def eta(self, phase: str, strain: float, rate_steps: float, chunk_steps: int,
            chunk_strain: float) -> float | None:
        """Upper bound of the remaining wall time [s] (see the module docstring)."""
        p, s = self.plan.get("protocol") or {}, self.plan.get("sampling") or {}
        if not p or rate_steps <= 0:
            return None
        window = s.get("window_strain")
        if window is None or phase == "compaction":
            if phase != "compaction":
                return None
            left = (COMPACTION_CHUNKS - self._compaction_chunks) * chunk_steps
            return left / rate_steps  # of compaction only: the shear rate is not known yet
        total = p.get("ramp_strain", 0.0) + p.get("max_transient_strain", 0.0) + window
        if phase == "sampling":
            total = strain + max(window - (strain - self._sampling_from), 0.0)
        if chunk_strain <= 0:
            return None
        return max(total - strain, 0.0) * chunk_steps / chunk_strain / rate_steps

    def update(self, phase: str, strain: float, pressure_error: float, sim) -> None:
        """After each chunk of the protocol (``strain`` counts from the start of the ramp)."""
        now = time.monotonic()
        n_free = int((~sim.frozen).sum())
        steps = sim.step_count - self._steps
        rate_steps = steps / max(now - self._t, 1e-9)
        chunk_strain = strain - self._strain
        self._t, self._steps, self._strain = now, sim.step_count, strain
        if self._first:  # the first chunk's rate includes compiling (and a resume's offset)
            self._first, rate_steps = False, 0.0
            self.log(f"kernels ready, first chunk done after {now - self._t0:.1f} s")
        new_phase = phase != self._phase
        if new_phase:
            if phase == "sampling":
                self._sampling_from = strain
            self.log(f"phase {phase} from step {sim.step_count} (strain {strain:.4g})")
            self._phase = phase
        if phase == "compaction":
            self._compaction_chunks += 1
        eta = self.eta(phase, strain, rate_steps, steps, chunk_strain)
        line = (f"{phase:<10} strain {strain:7.3f}  P error {pressure_error:+7.2%}  "
                f"t {sim.time:.4g} s  {n_free * rate_steps:.3g} p-steps/s  "
                f"ETA <= {_clock(eta)}")
        self.log(f"chunk: step {sim.step_count} {line}")
        if self._live is not None:
            self._live.update(Text(line))
        elif not self.quiet and (new_phase or now - self._t_plain >= PLAIN_INTERVAL):
            self._t_plain = now
            self.console.print(line, highlight=False, markup=False, soft_wrap=True)


def kernels_cached() -> bool:
    """Whether numba's on-disk cache holds compiled granmix kernels (index files ``*.nbi``):
    in ``NUMBA_CACHE_DIR`` when set (numba then uses it alone), else beside the sources."""
    import os

    import granmix

    root = os.environ.get("NUMBA_CACHE_DIR")
    where = Path(root) if root else Path(granmix.__file__).parent
    return where.is_dir() and next(where.rglob("*.nbi"), None) is not None


def compile_notice(log=None, console: Console | None = None, quiet: bool = False) -> None:
    """Say so when the first run will spend a minute compiling (nothing when cached)."""
    if kernels_cached():
        return
    LogFile(log)("compiling kernels (first run only)")
    if not quiet:
        (console or Console(stderr=True)).print(
            "compiling kernels (first run only; about a minute) ...", highlight=False)


def _fmt(value, spec: str) -> str:
    """``value`` formatted with ``spec``, or "?" when it is missing or not a number."""
    try:
        return format(float(value), spec)
    except (TypeError, ValueError):
        return "?"


def log_run_summary(log_path, info: dict, warnings: list[str]) -> None:
    """The end of ``run.log``: steady test, pressure error, timings, and every warning."""
    log = LogFile(log_path)
    steady = ("steady state reached" if info.get("steady")
              else "NOT steady: max_transient_strain reached before the steady test passed")
    log(f"steady test: {steady} (strain {_fmt(info.get('steady_strain'), '.4g')})")
    log(f"sampled {info.get('n_snapshots')} snapshots; pressure error "
        f"{_fmt(info.get('pressure_error'), '.3%')}; wall time "
        f"{_fmt(info.get('wall_time'), '.1f')} s; "
        f"{_fmt(info.get('particle_steps_per_second'), '.3g')} particle-steps/s")
    for w in warnings:
        log(f"warning: {w}")


class SweepProgress:
    """Jobs done / running / left of a sweep, with an ETA from the mean job time."""

    def __init__(self, total: int, done: int, slots: int, *, quiet: bool = False,
                 console: Console | None = None, log=None):
        self.total, self.done0, self.slots = total, done, max(1, slots)
        self.quiet = quiet
        self.console = console or Console(stderr=True)
        self.log = LogFile(log)
        self._bar: Progress | None = None
        self._task = None
        self._t0 = time.monotonic()
        self._last = None

    def __enter__(self) -> SweepProgress:
        if not self.quiet and self.console.is_terminal:
            self._bar = Progress(TextColumn("[bold]sweep[/] {task.description}"), BarColumn(),
                                 TextColumn("{task.completed}/{task.total} done"),
                                 TimeElapsedColumn(), console=self.console)
            self._bar.__enter__()
            self._task = self._bar.add_task("starting", total=self.total,
                                            completed=self.done0)
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)
            self._bar = None

    def note(self, message: str) -> None:
        """A line for sweep.log and (unless quiet) the console."""
        self.log(message)
        if self.quiet:
            return
        if self._bar is not None:
            self._bar.console.print(message, highlight=False, markup=False, soft_wrap=True)
        else:
            self.console.print(message, highlight=False, markup=False, soft_wrap=True)

    def update(self, done: int, running: int, left: int) -> None:
        finished_here = done - self.done0
        elapsed = time.monotonic() - self._t0
        # jobs finished per second in this session, all slots together
        eta = elapsed * left / finished_here if finished_here > 0 else None
        text = f"{running} running, {left} left, ETA {_clock(eta) if left else '0s'}"
        if self._bar is not None:
            self._bar.update(self._task, completed=done, description=text)
        elif (done, running, left) != self._last and not self.quiet:
            self.console.print(f"sweep: {done}/{self.total} done, {text}", highlight=False,
                               soft_wrap=True)
        self._last = (done, running, left)
