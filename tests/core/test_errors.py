"""granmix's errors survive pickling (how a pool worker's error reaches its parent): the class,
the message and the attributes come back, for every error class that takes other arguments."""

from __future__ import annotations

import pickle

import pytest

from granmix.campaign.run.signals import RunInterrupted
from granmix.core.errors import GranmixError, InputError
from granmix.snapshots.errors import OutputPathError, SnapshotFormatError


@pytest.mark.parametrize("error", [
    InputError("cell.bed_height", 2.0, ">= 4 D43"),
    OutputPathError("/no/such/folder/run.json", "cannot write"),
    SnapshotFormatError("/tmp/x.h5", "no frames"),
    RunInterrupted(15, "SIGTERM: checkpoint written"),
    GranmixError("sweep: these runs failed"),
], ids=lambda e: type(e).__name__)
def test_error_round_trips_through_pickle(error):
    back = pickle.loads(pickle.dumps(error))
    assert type(back) is type(error)
    assert str(back) == str(error)
    assert back.__dict__ == error.__dict__
    if isinstance(error, InputError):
        assert (back.field, back.value, back.allowed) == (error.field, error.value, error.allowed)
