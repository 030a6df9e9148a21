"""Which jobs of a sweep (or a campaign) may start now (docs/protocol.md#chained-sweeps).

Jobs of an independent sweep may all start at once. A job of a chained sweep starts from the
final state of the job before it in the chain, so it is released only once that one is
complete: a chain is one sequential list of jobs, while different chains (the sweeps of a
campaign) still run side by side on the pool. When a job fails for good, the rest of its
chain cannot run and is reported with it.
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable


class JobQueue:
    """The jobs still to run and what each waits for.

    Parameters
    ----------
    todo : the jobs to run, in submission order
    after : job -> the job it starts from (absent or None: it waits for nothing)
    complete : the jobs already complete
    """

    def __init__(self, todo: Iterable[Hashable], after: dict, complete: Iterable[Hashable]):
        self.waiting = list(todo)
        self.after = dict(after)
        self.complete = set(complete)

    def ready(self) -> list:
        """The waiting jobs free to start now (removed from ``waiting``), in order."""
        free = [j for j in self.waiting
                if self.after.get(j) is None or self.after[j] in self.complete]
        self.waiting = [j for j in self.waiting if j not in free]
        return free

    def finished(self, job) -> None:
        self.complete.add(job)

    def failed(self, job) -> list:
        """The waiting jobs that start, directly or down the chain, from ``job``, which failed
        for good: removed from ``waiting`` and returned."""
        blocked, frontier = [], {job}
        while True:
            more = [j for j in self.waiting if self.after.get(j) in frontier]
            if not more:
                return blocked
            blocked += more
            frontier = set(more)
            self.waiting = [j for j in self.waiting if j not in frontier]
