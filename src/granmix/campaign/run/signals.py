"""Stopping a run cleanly on SIGINT / SIGTERM (docs/protocol.md#checkpoints): the signal only
marks the run, which writes a checkpoint at its next safe point and raises
:class:`RunInterrupted`."""

from __future__ import annotations

import signal
import threading

from granmix.core.errors import GranmixError


class RunInterrupted(GranmixError):
    """The run stopped on SIGINT/SIGTERM after writing a checkpoint; ``exit_code`` is
    128 + the signal number (130 for SIGINT, 143 for SIGTERM), the shell's convention."""

    def __init__(self, signum: int, message: str):
        super().__init__(message)
        self.signum = signum
        self.exit_code = 128 + signum


class StopSignals:
    """While active, SIGINT and SIGTERM only set :attr:`signum` (the run checks it at its next
    safe point, writes a checkpoint and stops); a second signal stops at once
    (KeyboardInterrupt). Only in the main thread (elsewhere Python allows no handlers):
    there it is a no-op. Previous handlers come back on exit."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self, enabled: bool = True):
        self.enabled = enabled and threading.current_thread() is threading.main_thread()
        self.signum: int | None = None
        self._previous: dict = {}

    def _handle(self, signum, _frame):
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum

    def __enter__(self) -> StopSignals:
        if self.enabled:
            for s in self.SIGNALS:
                self._previous[s] = signal.signal(s, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for s, handler in self._previous.items():
            signal.signal(s, handler)
        self._previous.clear()
