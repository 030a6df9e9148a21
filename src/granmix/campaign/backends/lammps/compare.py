"""What the engine-agreement checks compare (tests/campaign/test_lammps_*.py).

:func:`snapshot_schema` is the layout of a snapshots.h5 file without its values (file attribute
names, dataset dtypes and trailing shapes, group attribute names), so two engines' files can be
compared for "same schema"; :func:`summary` coarse-grains a run folder with granmix's defaults;
:func:`pooled` combines per-seed bulk measures into a mean and its standard error.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def snapshot_schema(path) -> tuple[set, dict]:
    """(file attribute names, {dataset path without the snapshot index: {(dtype, shape[1:])},
    group path + "/": {attribute names}})."""
    import h5py

    out: dict = {}
    with h5py.File(path, "r") as fh:
        attrs = set(fh.attrs)

        def visit(name, obj):
            key = name.split("/", 2)[-1] if "/" in name else ""
            if isinstance(obj, h5py.Dataset):
                out.setdefault(key, set()).add((str(obj.dtype), obj.shape[1:]))
            else:
                out.setdefault(key + "/", set()).update(obj.attrs)

        fh["snapshots"].visititems(visit)
    return attrs, out


def summary(out) -> dict:
    """Coarse-grain the run folder ``out`` (granmix cg defaults); its summary.json content."""
    from granmix.rheology.measures import coarse_grain_run

    coarse_grain_run(out)
    return json.loads((Path(out) / "summary.json").read_text())


def pooled(summaries: list[dict], key: str) -> tuple[float, float]:
    """Seed mean of a summary measure and its standard error (independent seeds: the per-run
    standard errors combined)."""
    values = np.array([s[key]["value"] for s in summaries])
    errors = np.array([s[key]["stderr"] for s in summaries])
    return float(values.mean()), float(np.sqrt(np.sum(errors**2)) / len(values))
