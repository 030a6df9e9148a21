"""Stopping a sweep cleanly on SIGINT / SIGTERM (docs/batch.md, "Interrupting a sweep").

The sweep's parent process owns the signals; its workers ignore them. On the first SIGINT or
SIGTERM (sent to the parent alone, or to the whole process group as a batch scheduler or a
terminal's Ctrl-C does) the parent writes a *stop request*, the file ``OUT/.stop`` holding the
signal number. Every running job polls it at its safe points (between engine segments, at most
``SEGMENT_STEPS`` steps apart), writes a checkpoint there and returns; jobs not yet started
return at once. The parent then waits for the workers to exit, writes the results table and
exits with 128 + the signal number (130, 143). A file rather than a signal forwarded to the
workers: it reaches Dask workers on other machines (a shared file system is needed anyway for
the job folders), and a job never sees the same stop twice (a second signal to a run means
"stop at once, no checkpoint"). A second signal to the parent stops at once: the workers are
killed; every checkpoint written before is intact (checkpoints are written atomically).
"""

from __future__ import annotations

import ctypes
import json
import os
import signal
import sys
from pathlib import Path

from granmix.campaign.run.signals import StopSignals
from granmix.core.errors import GranmixError

STOP_FILE = ".stop"
_PR_SET_PDEATHSIG = 1  # linux/prctl.h
SIGNALS = StopSignals.SIGNALS


class StopRequest:
    """The stop-request file of a sweep folder (see the module docstring)."""

    def __init__(self, path):
        self.path = Path(path)

    def request(self, signum: int) -> None:
        tmp = self.path.with_name(f"{self.path.name}.{os.getpid()}.tmp")
        tmp.write_text(json.dumps({"signal": int(signum)}))
        os.replace(tmp, self.path)

    def __call__(self) -> int | None:
        """The signal number asked for, or None (cheap: one stat while no stop is asked)."""
        try:
            return int(json.loads(self.path.read_text())["signal"])
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def clear(self) -> None:
        self.path.unlink(missing_ok=True)


def die_with_parent() -> bool:
    """Ask the kernel to SIGKILL this process when its parent dies (Linux ``prctl``
    PR_SET_PDEATHSIG); returns whether it could. A worker that ignores SIGTERM would otherwise
    outlive a parent killed alone (``kill PID``, the OOM killer, SIGKILL) and run its job to the
    end unwatched; killed, its job resumes from its last checkpoint."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        ok = libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False
    if ok and os.getppid() == 1:  # the parent died before the request: follow it now
        os.kill(os.getpid(), signal.SIGKILL)
    return ok


def ignore_stop_signals() -> None:
    """Worker initializer: SIGINT and SIGTERM are the parent's to handle (a group Ctrl-C or a
    scheduler's SIGTERM reaches the workers too); they stop through the stop request. The
    worker dies with its parent (:func:`die_with_parent`)."""
    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    die_with_parent()


# The parent's handlers are a run's: the first SIGINT / SIGTERM sets ``signum``, a second one
# raises KeyboardInterrupt (stop at once); previous handlers come back on exit.
ParentSignals = StopSignals


class SweepInterrupted(GranmixError):
    """The sweep stopped on a signal; ``exit_code`` is 128 + its number (130, 143). The message
    lists what each unfinished job saved; the CLI adds the command that resumes as last line."""

    def __init__(self, signum: int, message: str, *, at_once: bool = False):
        super().__init__(message)
        self.signum, self.at_once = signum, at_once
        self.exit_code = 128 + signum
