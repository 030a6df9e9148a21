"""``granmix export-rheology FIT.json --format json|csv``: the laws a continuum solver reads
back give the fitted curves; undetermined parameters and unfitted laws are marked."""

import csv
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from granmix.cli.app import main
from granmix.rheology.model import mu_of_I, phi_of_I
from granmix.rheology.solver_export import CSV_COLUMNS

sys.path.insert(0, str(Path(__file__).parents[1] / "figures"))
from synthetic_sweeps import MONO, sweep  # noqa: E402


@pytest.fixture
def fitted(tmp_path):
    sweep(MONO, "mono", n=10, I_range=(0.003, 0.6), seed=8).to_parquet(
        tmp_path / "results.parquet")
    assert main(["fit", str(tmp_path)]) == 0
    return tmp_path / "fit.json"


def test_json_and_csv_give_back_the_fitted_curves(fitted):
    fit = json.loads(fitted.read_text())
    assert main(["export-rheology", str(fitted), "--format", "json"]) == 0
    assert main(["export-rheology", str(fitted), "--format", "csv"]) == 0
    doc = json.loads((fitted.parent / "rheology.json").read_text())
    assert doc["format"] == "granmix-rheology" and doc["version"] == 1
    assert doc["valid_I_range"] == fit["I_range"]
    with open(fitted.parent / "rheology.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == CSV_COLUMNS and len(rows) == 6
    from_csv = {r["parameter"]: float(r["value"]) for r in rows}
    from_json = {k: v["value"] for law in doc["laws"].values()
                 for k, v in law["parameters"].items()}
    assert from_csv == from_json  # repr() of the doubles: exact
    I = np.geomspace(*doc["valid_I_range"], 7)
    p = from_csv
    np.testing.assert_array_equal(mu_of_I(I, p["mu1"], p["mu2"], p["I0"]),
                                  mu_of_I(I, *(fit[k]["value"] for k in ("mu1", "mu2", "I0"))))
    np.testing.assert_array_equal(phi_of_I(I, p["phic"], p["a"], p["gamma"]),
                                  phi_of_I(I, *(fit[k]["value"] for k in ("phic", "a",
                                                                          "gamma"))))
    assert {r["determined"] for r in rows} <= {"true", "false"}


def test_a_law_that_was_not_fitted_is_left_out_and_said(tmp_path):
    fit = {"mu1": None, "mu2": None, "I0": None,
           "phic": {"value": 0.6, "ci95": [0.59, 0.61], "determined": True},
           "a": {"value": 0.3, "ci95": [-0.1, 0.7], "determined": False},
           "gamma": {"value": 1.0, "ci95": [0.5, 1.5], "determined": True},
           "not_determined": ["a"], "notes": ["mu(I) not fitted: ..."], "I_range": [0.01, 0.1]}
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(fit))
    assert main(["export-rheology", str(path), "--out", str(tmp_path / "r.json")]) == 0
    doc = json.loads((tmp_path / "r.json").read_text())
    assert list(doc["laws"]) == ["phi_of_I"] and doc["not_determined"] == ["a"]
    assert doc["laws"]["phi_of_I"]["parameters"]["a"]["determined"] is False


def test_bad_rheology_exports_are_one_line(tmp_path, capsys):
    (tmp_path / "x.json").write_bytes(b"\x89PNG\r\n\x1a\n\x00")
    assert main(["export-rheology", str(tmp_path / "x.json")]) == 2
    assert main(["export-rheology", str(tmp_path / "x.json"), "--format", "xml"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "FIT.json" in err[0] and "--format: got 'xml'" in err[1]
