"""A two-sweep campaign folder and its report, shared by the report tests (built once)."""

import json
import sys
from pathlib import Path

import pytest

from granmix.cli.app import main
from granmix.materials import Mixture, Phase
from granmix.rheology.fits import fit_rheology

sys.path.insert(0, str(Path(__file__).parent))
from report_sweeps import write_sweep  # noqa: E402

MONO_PHASES = [{"diameter_mm": 5.0, "density": 1050.0, "friction": 0.53, "restitution": 0.6,
                "fraction": 1.0}]
BI_PHASES = [{"diameter_mm": d, "density": 1050.0, "friction": 0.53, "restitution": 0.6,
              "fraction": 0.5} for d in (2.0, 5.0)]


@pytest.fixture(scope="session")
def two_sweeps(tmp_path_factory):
    """(campaign folder, {label: results table}); run I_03 of the mono sweep is not steady."""
    root = tmp_path_factory.mktemp("campaign")
    mono = Mixture.monodisperse()
    bi = Mixture((Phase(2e-3), Phase(5e-3)), (0.5, 0.5))
    t_mono = write_sweep(root / "mono", MONO_PHASES, mono, "mono 5 mm", seed=1,
                         unsteady=("I_03",))
    t_bi = write_sweep(root / "bi", BI_PHASES, bi, "bidisperse 2-5 mm", seed=2,
                       profiles=False)
    (root / "mono" / "fit.json").write_text(json.dumps(fit_rheology(t_mono)))
    (root / "bi" / "fit.json").write_text(json.dumps(fit_rheology(t_bi)))
    return root, {"mono 5 mm": t_mono, "bidisperse 2-5 mm": t_bi}


@pytest.fixture(scope="session")
def report(two_sweeps, tmp_path_factory):
    """(report.html written by granmix report on both sweeps, {label: results table})."""
    root, tables = two_sweeps
    out = tmp_path_factory.mktemp("report") / "report.html"
    assert main(["report", str(root / "mono"), str(root / "bi"), "--out", str(out)]) == 0
    return out, tables
