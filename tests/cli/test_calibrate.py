"""`granmix calibrate` writes a versioned calibration file; `predict --coefficients` uses it
exactly and refuses a malformed or wrong-version file naming the field."""

from __future__ import annotations

import json
import tomllib

import pytest
import tomli_w

from granmix.cli.app import main
from granmix.materials import Mixture, Phase
from granmix.rheology.calibration import calibrate
from granmix.rheology.calibration_file import SCHEMA_VERSION, load_laws
from granmix.rheology.model import mixture_params
from granmix.rheology.synthetic_campaign import PAPER_DESIGN, synthetic_campaign


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campaign")
    table = synthetic_campaign(11)
    table.to_parquet(folder / "campaign.parquet")
    assert main(["calibrate", str(folder), "--quiet"]) == 0
    return folder, table


def _predict_json(capsys, *args):
    capsys.readouterr()
    assert main(["predict", *args, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_predict_uses_the_calibration_exactly(campaign, capsys):
    folder, table = campaign
    path = folder / "coefficients.toml"
    doc = tomllib.loads(path.read_text())
    assert doc["schema_version"] == SCHEMA_VERSION
    laws = calibrate(table).laws()
    assert load_laws(path).monodisperse == laws.monodisperse  # floats survive the TOML
    assert load_laws(path).friction == laws.friction
    phases = ["--phase", "d=5mm,mu=0.25,frac=0.5", "--phase", "d=2mm,mu=0.53,frac=0.5"]
    out = _predict_json(capsys, *phases, "--I", "0.01", "--coefficients", str(path))
    mix = Mixture((Phase(name="0", diameter=5e-3, friction=0.25),
                   Phase(name="1", diameter=2e-3, friction=0.53)), (0.5, 0.5))
    expected = mixture_params(mix, laws=laws).as_dict()
    assert out["params"] == pytest.approx(expected, rel=1e-12)
    assert out["coefficients"] == str(path)
    paper = _predict_json(capsys, *phases, "--I", "0.01")
    assert "coefficients" not in paper
    assert paper["params"]["mu1"] != pytest.approx(out["params"]["mu1"], rel=1e-6)


def _refused(capsys, path, *phase):
    capsys.readouterr()
    rc = main(["predict", "--phase", *(phase or ("d=5mm",)), "--coefficients", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2
    assert len(err) == 1, err
    return err[0]


def _edited(campaign, tmp_path, edit):
    doc = tomllib.loads((campaign[0] / "coefficients.toml").read_text())
    edit(doc)
    path = tmp_path / "edited.toml"
    path.write_text(tomli_w.dumps(doc))
    return path


def test_wrong_version_and_malformed_files_are_refused_naming_the_field(campaign, tmp_path,
                                                                         capsys):
    path = _edited(campaign, tmp_path, lambda d: d.update(schema_version=99))
    assert "schema_version: got 99" in _refused(capsys, path)

    def bad_value(d):
        d["monodisperse"]["coefficients"]["mu1"]["value"] = "0.46"
    path = _edited(campaign, tmp_path, bad_value)
    assert "monodisperse.coefficients.mu1.value: got '0.46'" in _refused(capsys, path)

    def no_k(d):
        del d["friction_law"]["coefficients"]["mu1_k"]
    path = _edited(campaign, tmp_path, no_k)
    assert "friction_law.coefficients.mu1_k.value: got 'missing'" in _refused(capsys, path)

    path = tmp_path / "not.toml"
    path.write_text("schema_version = [")
    assert "not TOML" in _refused(capsys, path)


def test_volume_weighting_is_refused_with_a_number_weighted_calibration(campaign, capsys):
    path = campaign[0] / "coefficients.toml"
    line = _refused(capsys, path, "d=5mm,frac=0.5", "--phase", "d=2mm,frac=0.5",
                    "--psd-weighting", "volume")
    assert "--psd-weighting" in line and "number" in line


def test_a_law_the_calibration_lacks_is_refused_not_filled_from_the_paper(tmp_path, capsys):
    design = tuple(d for d in PAPER_DESIGN if d[0] in ("d 5 mm", "d 2 mm", "rho 500"))
    synthetic_campaign(2, design=design).to_parquet(tmp_path / "campaign.parquet")
    assert main(["calibrate", str(tmp_path), "--out", str(tmp_path / "c.toml"), "-q"]) == 0
    line = _refused(capsys, tmp_path / "c.toml", "d=5mm,frac=0.5", "--phase", "d=2mm,frac=0.5")
    assert "coefficients.size_corrections" in line
    line = _refused(capsys, tmp_path / "c.toml", "d=5mm,mu=0.3")
    assert "coefficients.friction_law" in line
    capsys.readouterr()
    assert main(["predict", "--phase", "d=3mm", "--coefficients", str(tmp_path / "c.toml")]) == 0


def test_calibrate_refuses_a_folder_without_a_campaign_table(tmp_path, capsys):
    assert main(["calibrate", str(tmp_path)]) == 2
    assert "campaign.parquet" in capsys.readouterr().err


def test_flow_takes_the_laws_of_a_calibration_file(campaign, capsys):
    """`granmix flow --coefficients` evaluates the calibrated laws for the mixture: its law_mu1
    is the calibration's (not the paper's) for the same grains."""
    folder, table = campaign
    path = folder / "coefficients.toml"
    capsys.readouterr()
    assert main(["flow", "plane", "--speed", "0.2", "--height", "20", "--points", "201",
                 "--phase", "d=5mm", "--coefficients", str(path), "--json"]) == 0
    calibrated = json.loads(capsys.readouterr().out)
    mix = Mixture.monodisperse(Phase(diameter=5e-3))
    want = mixture_params(mix, laws=calibrate(table).laws()).mu1
    assert calibrated["law_mu1"] == pytest.approx(want, rel=1e-12)
    assert main(["flow", "plane", "--speed", "0.2", "--height", "20", "--points", "201",
                 "--phase", "d=5mm", "--json"]) == 0
    paper = json.loads(capsys.readouterr().out)
    assert paper["law_mu1"] != pytest.approx(want, rel=1e-6)
