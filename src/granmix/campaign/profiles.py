"""Campaign profiles: ``paper`` runs every sweep config as shipped, ``reduced`` runs the
reproduction subset in the Lees-Edwards box (``REDUCED_*`` below), ``quick`` shrinks every one
the same way (docs/campaign.md, "Profiles"):

- state points: at most ``QUICK_POINTS`` of the sweep's inertial numbers or top speeds, evenly
  spaced by rank in the sorted list, the first and last kept (a ``log_range`` keeps its range
  with ``num`` at most ``QUICK_POINTS``);
- box: ``cell.length_x`` and ``cell.length_z`` at most ``QUICK_LENGTH`` D43, ``cell.bed_height``
  at most ``QUICK_BED`` D43;
- sampling window: ``sampling.window_strain`` at most ``QUICK_WINDOW_STRAIN``
  (``window_time`` at most ``QUICK_WINDOW_TIME`` s), and ``protocol.max_transient_strain`` at
  most ``QUICK_TRANSIENT_STRAIN``.

Values already below the caps are kept, so a small config is unchanged. The changes made are
returned beside the new config, and the campaign writes them into every run's folder.
"""

from __future__ import annotations

import copy

import numpy as np

from granmix.config.sweep import SweepConfig
from granmix.core.errors import InputError

PROFILES = ("paper", "quick", "reduced")
QUICK_POINTS = 6
QUICK_LENGTH = 6.0  # [D43]
QUICK_BED = 10.0  # [D43]
QUICK_WINDOW_STRAIN = 1.0
QUICK_WINDOW_TIME = 1.0  # [s]
QUICK_TRANSIENT_STRAIN = 3.0

_CAPS = (("cell", "length_x", QUICK_LENGTH), ("cell", "length_z", QUICK_LENGTH),
         ("cell", "bed_height", QUICK_BED),
         ("sampling", "window_strain", QUICK_WINDOW_STRAIN),
         ("sampling", "window_time", QUICK_WINDOW_TIME),
         ("protocol", "max_transient_strain", QUICK_TRANSIENT_STRAIN))


def _fewer(values: list[float]) -> list[float]:
    values = sorted(values)
    if len(values) <= QUICK_POINTS:
        return values
    keep = np.unique(np.round(np.linspace(0, len(values) - 1, QUICK_POINTS)).astype(int))
    return [values[k] for k in keep]


def apply_profile(sweep: SweepConfig, profile: str) -> tuple[SweepConfig, dict]:
    """(the sweep under ``profile``, {changed field: [old, new]})."""
    if profile not in PROFILES:
        raise InputError("--profile", profile, " or ".join(PROFILES))
    if profile == "paper":
        return sweep, {}
    if profile == "reduced":
        return _reduced(sweep)
    spec = sweep.sweep.model_dump()
    base = copy.deepcopy(sweep.base)
    changes: dict[str, list] = {}
    for key in ("inertial_numbers", "top_speeds"):
        if spec.get(key):
            new = _fewer(spec[key])
            if new != sorted(spec[key]):
                changes[f"sweep.{key}"] = [spec[key], new]
            spec[key] = new
    if spec.get("log_range") and spec["log_range"]["num"] > QUICK_POINTS:
        changes["sweep.log_range.num"] = [spec["log_range"]["num"], QUICK_POINTS]
        spec["log_range"]["num"] = QUICK_POINTS
    resolved = sweep.run_configs()[0][1].resolved()  # every default filled in
    for section, key, cap in _CAPS:
        old = resolved[section][key]
        if old is None or old <= cap:
            continue
        base.setdefault(section, {})[key] = cap
        changes[f"{section}.{key}"] = [old, cap]
    spec = {k: v for k, v in spec.items() if v is not None}
    return SweepConfig.from_dict({"sweep": spec, **base}, "quick profile"), changes


# The reduced reproduction campaign: the paper's sets that test its friction law, density
# collapse, mixture rules and size corrections, in the Lees-Edwards box (docs/campaign.md,
# "Profiles"; the wall cells are docs/cells.md's).
REDUCED_SWEEPS = (
    "1c_friction_0.09", "1c_friction_0.25", "1a_density_1050", "1c_friction_0.8",
    "1a_density_500", "1a_density_2500", "1b_diameter_2mm",
    "1d_density_500-2500", "1d_density_1050-2500",
    "1e_friction_0.09-0.53", "1e_friction_0.25-0.8",
    "2a_bidisperse_2-5mm", "2a_bidisperse_3-5mm", "2a_bidisperse_1.75-5mm",
    "2b_tridisperse_5-3-2mm",
)
REDUCED_I = {"start": 3e-3, "stop": 0.5, "num": 6}
REDUCED_BOX = 7.0  # [D43] cube side, one size (~380 grains)
REDUCED_BOX_SIZES = 6.0  # [D43] cube side, size mixtures (~700 grains for 2-5 mm)
REDUCED_PROTOCOL = {"compaction_time": 30.0, "ramp_strain": 0.2, "steady_window_strain": 1.0,
                    "steady_rel_tol": 0.05, "max_transient_strain": 3.0}
# A fixed window: sampling to a target error measures every snapshot while running, and on
# 60 snapshots of 567 grains its blocking test rarely converges, so every run ran to the cap.
REDUCED_SAMPLING = {"interval_strain": 0.05, "window_strain": 1.0}
# One size (~380 grains): 3 strain, 60 frames. With 20 frames the point-to-point scatter of phi
# about a smooth law was 1.5-2.5x the block-averaged errors the points reported (too few frames
# to estimate them), and the one-size sets are the cheap ones.
REDUCED_WINDOW_ONE_SIZE = 3.0  # [strain]
# ... and 12 strain at I >= 0.1, where a strain costs the fewest steps (steps per strain ~ 1/I)
# and phi fluctuates most: with 3 strain its block errors there were up to 0.005, the size of
# the tolerance the calibrated laws are judged by.
REDUCED_HIGH_I = 0.1
REDUCED_WINDOW_HIGH_I = 12.0  # [strain]
# ... in four realisations (seeds 1-4) there: with 12 strain the four mu_p = 0.53 sets'
# phi at I = 0.18 still scattered with a standard deviation of 0.0024 against block errors of
# 0.0006-0.0016 (the packing of a 380-grain box is one realisation), and over 22 pairs of
# realisations chi2/dof of their differences was 2.0 (phi), 1.5 (mu): the spread between
# packings, not the block error, sets the error of such a point, and two draws of it estimate
# that spread poorly. The calibration averages the realisations and widens the error by their
# disagreement (docs/calibration.md#replicas).
REDUCED_REPLICAS_HIGH_I = 4


def profile_includes(profile: str, stem: str) -> bool:
    """Whether the sweep config ``stem`` belongs to ``profile`` (all do but for ``reduced``)."""
    return profile != "reduced" or stem in REDUCED_SWEEPS


def _reduced(sweep: SweepConfig) -> tuple[SweepConfig, dict]:
    first = sweep.run_configs()[0][1]
    resolved = first.resolved()
    # One size or several: the mixture's own test (equal diameters within its tolerance).
    one_size = first.mixture.to_mixture().is_single_size
    side = REDUCED_BOX if one_size else REDUCED_BOX_SIZES
    cell = {"kind": "lees_edwards", "length_x": side, "length_z": side, "bed_height": side}
    sampling = dict(REDUCED_SAMPLING)
    if one_size:
        sampling["window_strain"] = REDUCED_WINDOW_ONE_SIZE
    base = {**copy.deepcopy(sweep.base), "cell": cell, "protocol": dict(REDUCED_PROTOCOL),
            "sampling": sampling}
    spec = {"log_range": dict(REDUCED_I)}
    if one_size:
        points = np.geomspace(REDUCED_I["start"], REDUCED_I["stop"], REDUCED_I["num"])
        high = points >= REDUCED_HIGH_I
        spec["window_strains"] = [REDUCED_WINDOW_HIGH_I if h else REDUCED_WINDOW_ONE_SIZE
                                  for h in high]
        spec["replicas"] = [REDUCED_REPLICAS_HIGH_I if h else 1 for h in high]
    changes = {"sweep": [sweep.sweep.model_dump(exclude_none=True), dict(spec)],
               "cell": [resolved["cell"], cell], "protocol": [resolved["protocol"],
               REDUCED_PROTOCOL], "sampling": [resolved["sampling"], sampling]}
    if sweep.sweep.label:
        spec["label"] = sweep.sweep.label
    return SweepConfig.from_dict({"sweep": spec, **base}, "reduced profile"), changes
