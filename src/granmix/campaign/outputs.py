"""The files a run writes into its folder, and ``--force``: replacing them all, never a part.

A run folder holds ``run.json`` (the completion marker, written last), ``snapshots.h5``,
``checkpoints/``, ``run.log`` and, after coarse graining, ``profiles.nc`` and ``summary.json``;
exports go to ``vtk/`` and ``dump/``. ``granmix run --force`` first moves every one of them
that exists into a hidden folder ``.replaced-<random>`` inside the run folder (renames within
one file system are atomic; ``run.json`` goes first, so from the first rename on the folder is
an unfinished run, never a complete one with parts of two runs), then deletes that folder
and starts the new run. A crash in between leaves the hidden folder, which the next
``--force`` removes; nothing of the old run is ever read with the new one.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

#: Outputs of a run, the completion marker first (see the module docstring).
RUN_OUTPUTS = ("run.json", "summary.json", "profiles.nc", "snapshots.h5", "checkpoints",
               "run.log", "vtk", "dump")
TRASH_PREFIX = ".replaced-"


def discard_run_outputs(out) -> list[str]:
    """Remove every output of an earlier run in ``out`` (see the module docstring); returns
    the names removed. Other files (a config kept there, notes) are left alone."""
    out = Path(out)
    if not out.is_dir():
        return []
    for old in out.glob(f"{TRASH_PREFIX}*"):  # of a replacement that crashed
        shutil.rmtree(old, ignore_errors=True)
    present = [name for name in RUN_OUTPUTS if (out / name).exists()]
    if not present:
        return []
    trash = Path(tempfile.mkdtemp(prefix=TRASH_PREFIX, dir=out))
    for name in present:
        (out / name).rename(trash / name)
    shutil.rmtree(trash, ignore_errors=True)
    return present
