"""granmix fit's collapse table, granmix figures --collapse (paper Fig. 9) and --nonlocal, on
synthetic run folders that follow the paper's modified scaling (eq. 35) and mu(I) exactly."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from granmix.cli.app import main
from granmix.figures.collapse import plot_collapse
from granmix.rheology.collapse import collapse_points
from granmix.rheology.model import MODIFIED_CUBIC, mu_of_I, phi_of_I
from granmix.rheology.scaling_fits import cubic

MU_LAW = (0.38, 0.64, 0.28)
PHI_LAW = (0.59, 0.35, 0.9)
D43, RHO_S = 0.005, 1050.0
MONO = {"mixture": {"phase": [{"diameter_mm": 5.0, "fraction": 1.0}]}}
BI = {"mixture": {"phase": [{"diameter_mm": 2.0, "fraction": 0.5},
                            {"diameter_mm": 5.0, "fraction": 0.5}]}}


def on_the_laws(I):
    """mu, phi from the laws; Theta such that mu Theta^(1/6) / phi^2 = eq. (35) exactly."""
    mu, phi = mu_of_I(I, *MU_LAW), phi_of_I(I, *PHI_LAW)
    Theta = (np.exp(cubic(np.log(I), MODIFIED_CUBIC)) * phi**2 / mu) ** 6
    return mu, phi, Theta


def entry(v):
    return {"value": float(v), "stderr": 0.01 * abs(float(v))}


def write_run(folder, info, summary):
    folder.mkdir(parents=True)
    (folder / "run.json").write_text(json.dumps({"complete": True, "steady": True,
                                                 "pressure_error": 0.001, **info}))
    (folder / "summary.json").write_text(json.dumps({"D43": D43, "rho_s": RHO_S, **summary}))


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    root = tmp_path_factory.mktemp("geometries")
    shear = root / "shear"
    I = np.geomspace(3e-3, 0.5, 8)
    mu, phi, Theta = on_the_laws(I)
    rows = []
    for k in range(I.size):
        values = {"I": I[k], "mu": mu[k], "phi": phi[k], "Theta": Theta[k]}
        write_run(shear / "runs" / f"le_{k}", {"config": MONO, "target_inertial_number": I[k]},
                  {"mode": "lees_edwards", **{n: entry(v) for n, v in values.items()}})
        rows.append({"job": f"le_{k}", **values,
                     **{f"{n}_stderr": 0.01 * v for n, v in values.items()}})
    pd.DataFrame(rows).to_csv(shear / "results.csv", index=False)

    gravity = root / "gravity"
    y = np.linspace(0.02, 0.08, 10)
    P = 2000.0 + 0.6 * RHO_S * 9.81 * (0.1 - y)
    I = np.geomspace(0.3, 2e-3, y.size)
    mu, phi, Theta = on_the_laws(I)
    rate = I * np.sqrt(P / RHO_S) / D43
    local = {"y": list(y)}
    for n, v in {"I": I, "mu": mu, "phi": phi, "Theta": Theta, "P": P, "gammadot": rate}.items():
        local[n] = {"value": list(v), "stderr": list(0.01 * v)}
    write_run(gravity / "runs" / "g1", {"config": BI, "label": "bi gravity"},
              {"mode": "gravity", "local": local, "y_analysed": [0.02, 0.08],
               "wall_exclusion": 0.015})
    return shear, gravity


def test_fit_reports_the_scatter_of_each_geometry(folders, capsys):
    shear, gravity = folders
    assert main(["fit", str(shear), "--collapse-with", str(gravity)]) == 0
    out = capsys.readouterr().out
    assert "collapse: scatter about the paper's cubics" in out
    rows = json.loads((shear / "fit.json").read_text())["collapse"]["rows"]
    got = {(r["geometry"], r["dispersity"], r["law"]): r for r in rows}
    for geometry, n in (("simple_shear", 8), ("gravity", 10)):
        exact = got[(geometry, "all", "modified")]
        assert exact["n"] == n
        assert exact["rms_ln"] == pytest.approx(0.0, abs=1e-12)
        assert exact["within_5pct"] == 1.0
    assert got[("gravity", "poly", "modified")]["n"] == 10
    assert ("gravity", "mono", "modified") not in got
    assert got[("slope", "all", "modified")]["n"] == 0
    # eq. (34) misses points made on eq. (35): a real, non-zero scatter
    assert got[("simple_shear", "all", "kim_kamrin")]["rms_ln"] > 0.1


def test_figures_collapse_draws_fig9(folders, tmp_path, capsys):
    shear, gravity = folders
    out = tmp_path / "fig"
    assert main(["figures", str(shear), str(gravity), "--collapse", "--out", str(out)]) == 0
    assert (out / "collapse_fig9.png").stat().st_size > 10_000
    fig = plot_collapse(collapse_points([shear, gravity]))
    assert len(fig.axes) == 2
    for ax in fig.axes:
        assert ax.get_xscale() == "log"
        labels = [line.get_label() for line in ax.get_lines()]
        assert "simple shear, monodisperse" in labels
        assert "shear with gravity, polydisperse" in labels
        assert any(lab.startswith("paper, eq.") for lab in labels)


def test_figures_nonlocal_draws_each_gravity_run(folders, tmp_path, capsys):
    shear, gravity = folders
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({"mu1": {"value": MU_LAW[0]}, "mu2": {"value": MU_LAW[1]},
                               "I0": {"value": MU_LAW[2]}, "mu_column": "mu"}))
    out = tmp_path / "nl"
    assert main(["figures", str(gravity), "--nonlocal", str(fit), "--out", str(out)]) == 0
    assert (out / "nonlocal_g1.png").stat().st_size > 10_000
    capsys.readouterr()
    assert main(["figures", str(shear), "--nonlocal", str(fit), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "gravity run" in err and "Traceback" not in err
