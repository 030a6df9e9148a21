"""Bad input to the batch commands ends in one line naming the problem (exit 2), never a
traceback: a binary file as config, fractions that do not sum to 1, --phase with --mixture, a
sweep config without [sweep], a state point given twice."""

import pytest
import tomli_w

from granmix.cli.app import main

PNG = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"


def _run(args, capsys):
    code = main(args)
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


@pytest.mark.parametrize("command", ["run", "sweep"])
def test_a_binary_file_as_config_is_one_line(tmp_path, capsys, command):
    bad = tmp_path / "photo.toml"
    bad.write_bytes(PNG)
    code, err = _run([command, str(bad), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and len(err) == 1, err
    assert "not a text file, so not a TOML config" in err[0] and str(bad) in err[0]


def test_fractions_not_summing_to_one_name_the_normalise_key(tmp_path, capsys):
    cfg = {"mixture": {"phase": [{"diameter_mm": 2.0, "fraction": 0.5},
                                 {"diameter_mm": 5.0, "fraction": 0.4}]},
           "state": {"inertial_number": 0.1}}
    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(cfg))
    code, err = _run(["run", str(path), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and len(err) == 1, err
    assert "normalise = true" in err[0] and "sum is 0.9" in err[0]


def test_phase_together_with_mixture_says_both(tmp_path, capsys):
    mix = tmp_path / "m.toml"
    mix.write_text(tomli_w.dumps({"phase": [{"diameter_mm": 5.0, "fraction": 1.0}]}))
    code, err = _run(["predict", "--mixture", str(mix), "--phase",
                      "d=5mm,rho=1050,mu=0.53,e=0.6,frac=1"], capsys)
    assert code == 2 and len(err) == 1, err
    assert "got 'both'" in err[0] and "not both" in err[0] and "None" not in err[0]


def test_a_sweep_config_without_sweep_table_and_a_repeated_point(tmp_path, capsys):
    run_cfg = tmp_path / "run.toml"
    run_cfg.write_text(tomli_w.dumps({"state": {"inertial_number": 0.1}}))
    code, err = _run(["sweep", str(run_cfg), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and len(err) == 1, err
    assert "missing [sweep] table" in err[0] and "valid dictionary" not in err[0]
    twice = tmp_path / "twice.toml"
    twice.write_text(tomli_w.dumps({"sweep": {"inertial_numbers": [0.1, 0.1]}}))
    code, err = _run(["sweep", str(twice), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and len(err) == 1 and "0.1 appears twice" in err[0], err
    assert not (tmp_path / "o").exists()  # refused before anything was written
