"""Continuing a run from its checkpoints (docs/protocol.md#checkpoints): the newest usable one
is loaded into the protocol and the engine, and the snapshot file is cut back to what it
counted."""

from __future__ import annotations

import warnings
from pathlib import Path

import h5py

from granmix.campaign.run.checkpoint import (
    CheckpointFormatError,
    discard_temporaries,
    newest_valid_checkpoint,
)
from granmix.config.run import job_identity
from granmix.core.errors import InputError
from granmix.snapshots import OutputPathError, SnapshotWriter, open_snapshots


def comparable_config(config: dict) -> dict:
    """A resolved run config without what may change on resume (checkpoint cadence, threads)
    and as jobs are identified (:func:`granmix.config.run.job_identity`)."""
    config = job_identity(config)
    config.pop("checkpoint", None)
    config.get("engine", {}).pop("threads", None)
    return config


def resume_run(run, config: dict, folder, snapshots, threads: int | None) -> int:
    """Load the newest usable checkpoint of ``folder`` into ``run`` (a
    :class:`granmix.protocol.ProtocolRun` of the resolved ``config``); returns its
    sequence number.

    Usable: intact, of this config (the checkpoint cadence and thread count may change),
    loadable into this version's engine, and matching the snapshot file, which is then cut
    back to the snapshots the checkpoint counted. Each one refused is warned about and the
    previous one tried.
    """
    mine = comparable_config(config)

    def accept(ckpt):
        theirs = comparable_config(ckpt.config)
        if theirs != mine:
            keys = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
            raise InputError("--resume", str(ckpt.path), f"a checkpoint of this config "
                                                         f"(differs in {keys})")
        protocol = dict(ckpt.protocol)
        try:
            run.driver.restore_simulation(ckpt.engine, protocol.pop("servo_phase"),
                                        threads or int(ckpt.engine["threads"]))
            run.load_progress(protocol)
        except (KeyError, ValueError) as exc:  # written by another version of granmix
            raise CheckpointFormatError(ckpt.path, f"does not fit this run ({exc!r}; written "
                                                   f"by granmix {ckpt.version})") from None
        truncate_snapshots(snapshots, int(protocol["n_written"]))  # last: changes the file

    discard_temporaries(folder)
    ckpt = newest_valid_checkpoint(folder, accept)
    saved = int(ckpt.engine["threads"])
    if threads is not None and threads != saved:
        warnings.warn(f"resuming with {threads} threads, the checkpoint ran with {saved}: the "
                      "continuation is not bit-identical to an uninterrupted run",
                      RuntimeWarning, stacklevel=3)
    run.restarts += 1
    return ckpt.sequence


# ---------------------------------------------------------------------- snapshots on resume
def truncate_snapshots(path, n_keep: int) -> None:
    """Leave exactly the snapshots 0 .. n_keep-1 in ``path`` (those a checkpoint counted):
    unfinished or damaged groups are dropped (:class:`SnapshotWriter` in mode ``"a"``), and so
    are complete snapshots written after the checkpoint, which the resumed run writes again.

    Raises
    ------
    InputError
        The file lacks some of the first ``n_keep`` snapshots (the checkpoint does not match it).
    """
    path = Path(path)
    if n_keep == 0:
        path.unlink(missing_ok=True)
        return
    if not path.exists():
        raise InputError("--resume", str(path), f"the snapshot file with the {n_keep} "
                                                "snapshots the checkpoint counted (missing)")
    SnapshotWriter(path, None, mode="a").close()  # repairs damage, drops unfinished groups
    with open_snapshots(path) as reader:
        indices = reader.indices.tolist()
    if indices[:n_keep] != list(range(n_keep)):
        raise InputError("--resume", str(path), f"snapshots 0..{n_keep - 1} as the checkpoint "
                                                f"counted; found {len(indices)}")
    extra = indices[n_keep:]
    if extra:
        try:
            with h5py.File(path, "a") as fh:
                for index in extra:
                    # layout of granmix.snapshots.hdf5: /snapshots/NNNNNN
                    del fh[f"snapshots/{index:06d}"]
        except (OSError, RuntimeError) as exc:
            raise OutputPathError(path, f"cannot drop the snapshots after the checkpoint: "
                                        f"{str(exc).splitlines()[0]}") from None
