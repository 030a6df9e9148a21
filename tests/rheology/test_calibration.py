"""calibrate() re-derives known laws from synthetic campaigns drawn from them with noise."""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest

from granmix.rheology.calibration import calibrate, scaling_law
from granmix.rheology.calibration_laws import columns
from granmix.rheology.calibration_table import classify, reference_values
from granmix.rheology.synthetic_campaign import (
    PAPER_DESIGN,
    synthetic_campaign,
    truth_coefficients,
)

TRIALS = 100  # seeds 0..99; 44 coefficients: a 95 % interval misses ~5 of 100
MIN_COVERAGE = 0.90


def _coverage(trials: int):
    truth = truth_coefficients()
    hits: dict[tuple[str, str], int] = defaultdict(int)
    p_values = defaultdict(list)
    for seed in range(trials):
        table = synthetic_campaign(seed)
        cal = calibrate(table, sweep_fits=False)  # the per-sweep fits add no coefficient
        assert cal.missing() == {}
        coeffs = cal.coefficients()
        # The Theta column obeys one scaling exactly: the Kim-Kamrin cubic is checked on a
        # campaign whose Theta follows eq. 34 instead of eq. 35.
        kk_table = synthetic_campaign(seed, theta_law="kim_kamrin")
        kk = scaling_law(columns(kk_table), classify(kk_table), 0.53).coefficients()
        coeffs["scaling"] = {**{k: v for k, v in coeffs["scaling"].items()
                                if k.startswith("modified")},
                             **{k: v for k, v in kk.items() if k.startswith("kim_kamrin")}}
        for law, entries in coeffs.items():
            for name, entry in entries.items():
                lo, hi = entry["ci95"]
                hits[(law, name)] += bool(lo <= truth[law][name] <= hi)
        for law, y in [(law, y) for law in ("density_collapse", "friction_mixing")
                       for y in ("mu", "phi")] + [("density_collapse", "mu_paired"),
                                                  ("density_collapse", "phi_paired")]:
            p_values[(law, y)].append(cal[law].tests[y]["all"]["p_value"])
    return {k: v / trials for k, v in hits.items()}, p_values


def test_every_coefficient_is_recovered_within_its_interval():
    coverage, p_values = _coverage(TRIALS)
    truth = truth_coefficients()
    assert set(coverage) == {(law, k) for law, d in truth.items() for k in d}
    print(f"\ncoverage of the 95 % intervals over {TRIALS} seeded trials (seeds 0-{TRIALS - 1})")
    for (law, name), c in sorted(coverage.items()):
        print(f"  {law:18s} {name:16s} {c:.2f}")
    low = {k: c for k, c in coverage.items() if c < MIN_COVERAGE}
    assert not low, f"coverage below {MIN_COVERAGE}: {low}"
    # The laws without coefficients are tests: when the data do follow them, a 5 % test
    # rejects in 5 % of trials (binomial sd 2.2 % over 100: 12 % is 3 sd above).
    for key, p in p_values.items():
        rate = float(np.mean(np.array(p) < 0.05))
        print(f"  {key[0]} {key[1]}: rejected at 5 % in {rate:.2f} of trials")
        assert rate <= 0.12, (key, rate)


def _shifted(table, family_labels, column, amount):
    out = table.copy()
    rows = out["sweep"].isin(family_labels)
    out.loc[rows, column] += amount
    return out


def test_collapse_and_mixing_tests_reject_data_off_the_law():
    """A stress ratio 0.02 above the monodisperse curve (about 2 standard errors per point)
    on the density sets, or on the friction mixtures, is rejected."""
    table = synthetic_campaign(7)
    good = calibrate(table)
    assert good["density_collapse"].tests["mu"]["all"]["p_value"] > 1e-3
    density = [s.label for s in classify(table)
               if s.family == "density_mixture" or (s.family == "monodisperse"
                                                     and s.density != 1050.0)]
    bad = calibrate(_shifted(table, density, "mu", 0.02))
    assert bad["density_collapse"].tests["mu"]["all"]["p_value"] < 1e-6
    assert bad["density_collapse"].tests["phi"]["all"]["p_value"] > 1e-3  # phi untouched
    # the paired test (against the reference sets' points) rejects it too, with less power:
    # each difference carries the reference point's error as well
    assert good["density_collapse"].tests["mu_paired"]["all"]["p_value"] > 1e-3
    assert bad["density_collapse"].tests["mu_paired"]["all"]["p_value"] < 1e-4
    assert bad["density_collapse"].tests["phi_paired"]["all"]["p_value"] > 1e-3
    mixtures = [s.label for s in classify(table) if s.family == "friction_mixture"]
    bad = calibrate(_shifted(table, mixtures, "phi", 0.004))
    assert good["friction_mixing"].tests["phi"]["all"]["p_value"] > 1e-3
    assert bad["friction_mixing"].tests["phi"]["all"]["p_value"] < 1e-6
    # ... and each mixture's own fit moves phic by exactly the shift (phi + c: phic + c), the
    # rule (fitted on the monodisperse sweeps) not at all, and z by shift / its error
    for label in mixtures:
        ok, off = (c["friction_mixing"].per_sweep[label]["phic"] for c in (good, bad))
        assert off["measured"] - ok["measured"] == pytest.approx(0.004, abs=1e-7)
        assert off["law"] == pytest.approx(ok["law"], abs=1e-12)
        total = (off["measured"] - off["law"]) / off["z"]
        assert off["z"] - ok["z"] == pytest.approx(0.004 / total, rel=1e-3)
        assert abs(ok["z"]) < 3


def test_the_paired_collapse_test_cancels_a_misfit_common_to_every_set():
    """phi of every one-size set at the reference friction (reference and density sets alike)
    0.009 (6 standard errors) above the law at two adjacent inertial numbers, the way eq. 9's
    form misses granmix's phi at I = 0.18: at equal I the paired differences do not change at
    all, so neither does the test; the same bump on the density sets alone is rejected."""
    table = synthetic_campaign(11)
    sets = classify(table)
    one_size = [s.label for s in sets if s.friction == 0.53 and s.family in
                ("monodisperse", "density_mixture")]
    density = [s.label for s in sets if s.label in one_size and s.density != 1050.0]
    I = np.sort(table["I"].unique())
    at = table["I"].isin(I[6:8])
    common = table.copy()
    common.loc[at & common["sweep"].isin(one_size), "phi"] += 0.009
    alone = table.copy()
    alone.loc[at & alone["sweep"].isin(density), "phi"] += 0.009
    p_none, p_common, p_alone = (
        calibrate(t, sweep_fits=False)["density_collapse"].tests["phi_paired"]["all"]["p_value"]
        for t in (table, common, alone))
    assert p_common == pytest.approx(p_none, rel=1e-6)
    assert p_alone < 1e-6


def test_laws_the_campaign_cannot_calibrate_say_what_is_missing():
    keep = ("d 5 mm", "d 2 mm", "mu_p 0.25", "rho 500")  # two frictions, no mixtures
    design = tuple(d for d in PAPER_DESIGN if d[0] in keep)
    table = synthetic_campaign(3, design=design)
    cal = calibrate(table)
    assert cal["monodisperse"].calibrated
    assert set(cal["monodisperse"].sweeps) == {"d 5 mm", "d 2 mm"}
    assert cal["density_collapse"].status == "tested"
    missing = cal.missing()
    assert set(missing) == {"friction_law", "friction_mixing", "size_corrections"}
    assert ">= 3 particle frictions (have 2: 0.25, 0.53)" in missing["friction_law"]
    assert "friction mixtures" in missing["friction_mixing"]
    assert "size mixtures" in missing["size_corrections"]
    laws = cal.laws()
    assert laws.friction is None and laws.size_corrections is None
    truth = truth_coefficients()["monodisperse"]
    for k, entry in cal.coefficients()["monodisperse"].items():
        assert entry["ci95"][0] < truth[k] < entry["ci95"][1] or \
            abs(entry["value"] - truth[k]) < 4 * entry["stderr"]


def test_reference_friction_and_density_are_the_most_common():
    cal_sweeps = classify(synthetic_campaign(0))
    assert reference_values(cal_sweeps) == (0.53, 1050.0)
    families = {s.label: s.family for s in cal_sweeps}
    assert families["rho 500-2500"] == "density_mixture"
    assert families["mu_p 0.09-0.53"] == "friction_mixture"
    assert families["5-3-2 mm"] == "size_mixture"
    assert families["mu_p 0.8"] == "monodisperse"


def test_table_without_a_descriptor_is_refused_naming_it():
    from granmix.core.errors import InputError

    table = synthetic_campaign(0).drop(columns=["delta"])
    with pytest.raises(InputError, match="no column 'delta'"):
        calibrate(table)


def test_runs_without_a_measurement_are_left_out_and_unsteady_ones_flagged():
    table = synthetic_campaign(4)
    table["job"] = [f"{k:02d}" for k in range(len(table))]
    table["steady"] = True
    table.loc[3, "mu"] = np.nan  # a run whose coarse graining gave no mu
    table.loc[7, "steady"] = False
    cal = calibrate(table)
    assert cal.dropped_runs == ["rho 500/03"]
    assert cal.unsteady_runs == ["rho 500/07"]
    assert cal.n_runs == len(table) - 1
    assert cal.missing() == {}
