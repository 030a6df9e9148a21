"""Running one experiment on the numba engine (docs/protocol.md): :mod:`.experiment` (the run
into a folder, with checkpoints and signals), :mod:`.checkpoint` (the checkpoint files),
:mod:`.resume` (continuing from them), :mod:`.signals` (a clean stop on SIGINT / SIGTERM),
:mod:`.record` (run.json, the same keys for both engines)."""

from granmix.campaign.run.experiment import RunHooks, run_experiment
from granmix.campaign.run.signals import RunInterrupted

__all__ = ["RunHooks", "RunInterrupted", "run_experiment"]
