"""Scatter and mean offset of each (geometry, size mixture) group about the paper's cubics.

    python mixture_offsets.py [--include-unsteady]     (from this folder)

granmix fit --collapse-with groups the points as mono / poly; this splits poly into its mixtures
and adds the mean ln residual (the group's offset from the cubic: exp(mean) - 1 is its typical
relative departure) beside rms ln and the 5 % / 15 % fractions (docs/collapse.md#scatter), so
that a polydisperse group's offset can be read against the monodisperse one of its geometry.
Then, per geometry and size mixture, the offset from the monodisperse points of the same
geometry where their local I overlap: mean ln residual of the mixture minus that of the mono
points, both over the shared I range (a group on the same master curve as mono gives ~0); the
second-seed gravity sweeps against each other, and 5 mm seed 2 against seed 1.
"""
import sys
from pathlib import Path

import numpy as np

from granmix.rheology.collapse import collapse_points, ln_residuals, scatter_stats

HERE = Path(__file__).resolve().parent
FOLDERS = {  # folder -> size mixture
    HERE.parents[2] / "validation/results/mono_5mm_lees_edwards": "mono 5 mm",
    HERE / "lees_edwards_bi_2-5mm": "bi 2-5 mm",
    HERE / "lees_edwards_tri_2-3-5mm": "tri 2-3-5 mm",
    HERE / "gravity_mono_5mm_small": "mono 5 mm",
    HERE / "gravity_bi_2-5mm_small": "bi 2-5 mm",
    HERE / "gravity_tri_2-3-5mm_small": "tri 2-3-5 mm",
    HERE / "slope60_mono_5mm_small": "mono 5 mm",
    HERE / "slope60_bi_2-5mm_small": "bi 2-5 mm",
    HERE / "slope60_tri_2-3-5mm_small": "tri 2-3-5 mm",
    HERE / "gravity_mono_5mm_small_seed2": "mono 5 mm, seed 2",
    HERE / "gravity_bi_2-5mm_small_seed2": "bi 2-5 mm, seed 2",
}
# The points each group is compared with (default: the 5 mm points of seed 1): the second
# packings against each other, and the 5 mm one against the first (the seed-to-seed scatter).
REFERENCE = {"mono 5 mm": None, "mono 5 mm, seed 2": "mono 5 mm",
             "bi 2-5 mm, seed 2": "mono 5 mm, seed 2"}
LAWS = (("kim_kamrin", "34"), ("modified", "35"))


def _points(folder: Path, include_flagged: bool):
    pts = collapse_points([folder])
    if not include_flagged:
        pts = pts[~pts["flagged"].fillna(False).astype(bool)]
    return pts


def _residuals(pts, law: str) -> np.ndarray:
    return ln_residuals(pts["I"], pts["mu"], pts["Theta"], pts["phi"], law=law)


def offsets_from_mono(groups: dict) -> None:
    """groups: (geometry, mixture) -> points; prints each mixture's offset from mono."""
    print("geometry      mixture            against            shared I         n ref  n mix  "
          "eq. 34 offset  eq. 35 offset")
    for (geometry, mixture), pts in groups.items():
        reference = REFERENCE.get(mixture, "mono 5 mm")
        mono = groups.get((geometry, reference))
        if reference is None or mono is None or not len(pts) or not len(mono):
            continue
        lo, hi = max(pts["I"].min(), mono["I"].min()), min(pts["I"].max(), mono["I"].max())
        a, b = pts[pts["I"].between(lo, hi)], mono[mono["I"].between(lo, hi)]
        if not len(a) or not len(b):
            print(f"{geometry:13s} {mixture:18s} {reference:18s} no shared I range")
            continue
        d = [np.mean(_residuals(a, law)) - np.mean(_residuals(b, law)) for law, _ in LAWS]
        print(f"{geometry:13s} {mixture:18s} {reference:18s} {lo:.1e}-{hi:.1e} {len(b):6d} "
              f"{len(a):6d} {d[0]:+14.3f} {d[1]:+14.3f}")


def main(include_flagged: bool) -> None:
    print("geometry      mixture            eq.   n   mean ln  rms ln  in 5 %  in 15 %")
    groups = {}
    for folder, mixture in FOLDERS.items():
        if not folder.is_dir():
            continue
        pts = _points(folder, include_flagged)
        if len(pts):
            groups[(pts["geometry"].iloc[0], mixture)] = pts
        for law, eq in LAWS:
            r = _residuals(pts, law)
            s = scatter_stats(r)
            geometry = pts["geometry"].iloc[0] if len(pts) else "-"
            mean = f"{np.mean(r):+8.3f}" if len(r) else "       -"
            rms = f"{s['rms_ln']:7.3f}" if len(r) else "      -"
            w5 = f"{s['within_5pct']:6.0%}" if len(r) else "     -"
            w15 = f"{s['within_15pct']:7.0%}" if len(r) else "      -"
            print(f"{geometry:13s} {mixture:18s} {eq:3s} {s['n']:3d} {mean} {rms} {w5} {w15}")
    print()
    offsets_from_mono(groups)


if __name__ == "__main__":
    main("--include-unsteady" in sys.argv[1:])
