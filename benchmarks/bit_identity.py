"""Are two run folders the same run, bit for bit? (a check of a refactoring, on one machine)

    python benchmarks/bit_identity.py OLD_RUN NEW_RUN

Compares every array of ``snapshots.h5`` exactly (``np.array_equal``: same shape, dtype and
values; NaN equal to NaN) and every entry of ``run.json`` except the wall-clock ones, and
prints one line per array or entry that differs (the largest |difference| for numbers), a
summary per kind, and a last line ``bit-identical: yes`` or ``bit-identical: no``.

Bit identity holds only between two runs on the same machine, with the same numba thread
(chunk) count: another processor may fuse or vectorise differently. So this is a script to
run around a change, not a stored reference in the test suite.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import h5py
import numpy as np

#: run.json entries that measure the machine, not the run.
WALL_CLOCK = {"wall_time", "particle_steps_per_second"}


def snapshot_arrays(path: Path) -> dict[str, np.ndarray]:
    """Every dataset of an HDF5 file by its path."""
    arrays: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: arrays.__setitem__(name, obj[()])
                     if isinstance(obj, h5py.Dataset) else None)
    return arrays


def flat_entries(data, prefix: str = "") -> dict[str, object]:
    """run.json flattened to ``a.b[3].c`` keys."""
    out: dict[str, object] = {}
    if isinstance(data, dict):
        for key, value in data.items():
            out.update(flat_entries(value, f"{prefix}{key}."))
    elif isinstance(data, list):
        for k, value in enumerate(data):
            out.update(flat_entries(value, f"{prefix[:-1]}[{k}]."))
    else:
        out[prefix[:-1]] = data
    return out


def max_abs_diff(a: np.ndarray, b: np.ndarray) -> float:
    """Largest |a - b| of two numeric arrays of one shape (inf where only one is finite)."""
    if a.shape != b.shape or a.dtype.kind not in "biuf" or b.dtype.kind not in "biuf":
        return math.nan
    if a.size == 0:
        return 0.0
    a, b = a.astype(np.float64), b.astype(np.float64)
    both_nan = np.isnan(a) & np.isnan(b)
    with np.errstate(invalid="ignore"):
        d = np.where(both_nan, 0.0, np.abs(a - b))
    return float(np.nanmax(np.where(np.isnan(d), np.inf, d)))


def same(a, b) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    return a.shape == b.shape and a.dtype == b.dtype and bool(
        np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))


def compare(old: Path, new: Path) -> bool:
    """Print the differences of two run folders; True when there are none."""
    identical = True
    a, b = snapshot_arrays(old / "snapshots.h5"), snapshot_arrays(new / "snapshots.h5")
    for name in sorted(set(a) ^ set(b)):
        print(f"array {name}: only in {'old' if name in a else 'new'}")
        identical = False
    common = sorted(set(a) & set(b))
    worst: dict[str, float] = {}
    differing = 0
    for name in common:
        if not same(a[name], b[name]):
            differing += 1
            d = max_abs_diff(a[name], b[name])
            print(f"array {name}: differs, max |diff| = {d:.3g}")
            leaf = name.rsplit("/", 1)[-1]
            worst[leaf] = max(worst.get(leaf, 0.0), d)
    identical &= differing == 0
    print(f"snapshots: {len(common)} arrays compared, {differing} differ"
          + "".join(f"; {k} max |diff| {v:.3g}" for k, v in sorted(worst.items())))
    ja = flat_entries(json.loads((old / "run.json").read_text()))
    jb = flat_entries(json.loads((new / "run.json").read_text()))
    keys = sorted((set(ja) | set(jb)) - WALL_CLOCK)
    bad = 0
    for key in keys:
        if key not in ja or key not in jb:
            print(f"run.json {key}: only in {'old' if key in ja else 'new'}")
            bad += 1
        elif ja[key] != jb[key] and not (ja[key] != ja[key] and jb[key] != jb[key]):  # NaN
            print(f"run.json {key}: {ja[key]!r} != {jb[key]!r}")
            bad += 1
    identical &= bad == 0
    print(f"run.json: {len(keys)} entries compared (not {', '.join(sorted(WALL_CLOCK))}), "
          f"{bad} differ")
    return identical


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("old", type=Path, help="run folder of the old code")
    parser.add_argument("new", type=Path, help="run folder of the new code")
    args = parser.parse_args(argv)
    ok = compare(args.old, args.new)
    print(f"bit-identical: {'yes' if ok else 'no'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
