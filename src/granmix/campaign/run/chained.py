"""Starting a run from the final state of a neighbouring state point (a chained sweep,
docs/protocol.md#chained-sweeps).

The neighbour's ``final_state.h5`` (:func:`granmix.campaign.run.checkpoint.write_final_state`)
holds its engine state at the end of its sampling: grains with velocities and spins, the box
(Lees-Edwards height, offset and shear rate) or the plates (positions, velocity, the shear
servo's state) and every contact's tangential spring. The run loads it with the shear-phase
servo, restarts the clock at 0 and enters the protocol at the ramp
(:meth:`granmix.protocol.ProtocolRun.start_chained`), which takes the drive from the
neighbour's V to this point's; the transient and its steady-state test follow as in any run.
"""

from __future__ import annotations

from pathlib import Path

from granmix.campaign.run.checkpoint import CheckpointFormatError, read_checkpoint
from granmix.campaign.run.resume import comparable_config
from granmix.core.errors import InputError

#: What may differ between a run and the neighbour it starts from: the drive, and how long and
#: how often it samples (none of it is part of the state).
_FREE = {"state": ("inertial_number", "top_speed"), "sampling": None}


def _physics(config: dict) -> dict:
    out = comparable_config(config)
    for section, keys in _FREE.items():
        if keys is None:
            out.pop(section, None)
        else:
            out[section] = {k: v for k, v in out.get(section, {}).items() if k not in keys}
    return out


def start_from_neighbour(run, config: dict, state_file, threads: int | None) -> None:
    """Load ``state_file`` (a neighbour's final state) into ``run`` (a fresh
    :class:`granmix.protocol.ProtocolRun` of the resolved ``config``) and start it at the ramp.

    Raises
    ------
    InputError
        The file is missing or damaged, or holds a system of another config (another mixture,
        cell, pressure, contact law, seed: anything but the drive and the sampling).
    """
    path = Path(state_file)
    ckpt = read_checkpoint(path)
    mine, theirs = _physics(config), _physics(ckpt.config)
    if mine != theirs:
        keys = sorted(k for k in set(mine) | set(theirs) if mine.get(k) != theirs.get(k))
        raise InputError("sweep.chain", str(path), f"the final state of a run of this config "
                                                   f"but for its drive (differs in {keys})")
    dt = run.driver.dt  # of this config (restoring takes the file's)
    if float(ckpt.engine["dt"]) != dt:
        raise InputError("sweep.chain", str(path), f"a state of time step {dt!r} s (it has "
                                                   f"{ckpt.engine['dt']!r} s)")
    engine = dict(ckpt.engine)
    engine["time"], engine["step_count"] = 0.0, 0  # this run's clock starts here
    try:
        run.driver.restore_simulation(engine, "shear", threads or run.driver.simulation.threads)
        V_from = float(ckpt.protocol["V"])
    except (KeyError, ValueError) as exc:  # written by another version of granmix
        raise CheckpointFormatError(path, f"does not fit this run ({exc!r}; written by "
                                          f"granmix {ckpt.version})") from None
    run.start_chained(V_from)
