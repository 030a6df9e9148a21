"""The progress line of a run: phase, strain, pressure error and speed (rich)."""

from __future__ import annotations

import time

from rich.console import Console
from rich.live import Live
from rich.text import Text


class RunProgress:
    """A live status line; ``quiet=True`` makes every call a no-op."""

    def __init__(self, quiet: bool = False, console: Console | None = None):
        self.quiet = quiet
        self.console = console or Console(stderr=True)
        self._live: Live | None = None
        self._t = time.monotonic()
        self._steps = 0

    def __enter__(self) -> RunProgress:
        if not self.quiet:
            self._live = Live(Text("starting"), console=self.console, refresh_per_second=4,
                              transient=True)
            self._live.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self._live is not None:
            self._live.__exit__(*exc)
            self._live = None

    def update(self, phase: str, strain: float, pressure_error: float, sim) -> None:
        if self._live is None:
            return
        now = time.monotonic()
        n_free = int((~sim.frozen).sum())
        rate = n_free * (sim.step_count - self._steps) / max(now - self._t, 1e-9)
        self._t, self._steps = now, sim.step_count
        self._live.update(Text(
            f"{phase:<10} strain {strain:7.3f}  P error {pressure_error:+7.2%}  "
            f"t {sim.time:.4g} s  {rate:.3g} p-steps/s"))
