"""`granmix predict`: table, JSON schema, TOML input, one-line errors (run as a real process)."""

import json
import subprocess
import sys

import pytest

from granmix.cli.app import main

GRANMIX = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
           "sys.exit(main(sys.argv[1:]))"]


def run(*args):
    return subprocess.run([*GRANMIX, *args], capture_output=True, text=True, timeout=120)


def test_json_schema_and_values():
    r = run("predict", "--phase", "d=5mm,rho=1050,mu=0.53,frac=0.5",
            "--phase", "d=2mm,frac=0.5", "--I", "0.001", "--I", "0.05", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert set(out) == {"mixture", "params", "points", "warnings"}
    assert out["warnings"] == []  # inside the range the laws were fitted on
    assert set(out["mixture"]) == {"D43", "rho_s", "mu_p", "delta", "S"}
    assert set(out["params"]) == {"mu1", "mu2", "I0", "phic", "a", "gamma"}
    assert [p["I"] for p in out["points"]] == [0.001, 0.05]
    assert out["mixture"]["D43"] == pytest.approx(3.5e-3)  # SI units
    assert out["points"][1]["phi"] == pytest.approx(0.6286, abs=1e-4)


def test_table_output_and_version(capsys):
    assert main(["predict", "--phase", "d=5mm", "--I", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "mu1 = 0.4607" in out and "0.01" in out
    assert main(["--version"]) == 0
    assert "granmix" in capsys.readouterr().out


def test_mixture_file(tmp_path):
    f = tmp_path / "mix.toml"
    f.write_text('[[phase]]\ndiameter_mm = 5\nfraction = 0.5\n'
                 '[[phase]]\ndiameter_mm = 2\nfraction = 0.5\n')
    r = run("predict", "--mixture", str(f), "--I", "0.05", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["points"][0]["phi"] == pytest.approx(0.6286, abs=1e-4)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--phase", "d=-5mm"], "--phase[0].diameter"),
        (["--phase", "d=5mm,rho=0"], "density"),
        (["--phase", "d=5mm,e=1.5"], "restitution"),
        (["--phase", "d=5mm,frac=0.4"], "summing to 1"),
        (["--phase", "d=5furlongs"], "m, cm, mm or um"),
        (["--phase", "d=5"], "with its unit"),
        (["--phase", "d=5mm", "--I", "0.1", "fast"], "--I: got 'fast'"),
        (["--phase", "size=5mm"], "key=value"),
        (["--phase", "d=5mm", "--I", "-1"], "I: got -1.0"),
    ],
)
def test_bad_input_is_one_line_without_traceback(args, needle):
    r = run("predict", *args)
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and needle in lines[0] and "allowed" in lines[0]


def test_bad_mixture_file_names_file_and_field(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text('[[phase]]\ndiameter_mm = -2\nfraction = 1\ncolour = "red"\n')
    r = run("predict", "--mixture", str(f))
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "phase.0.diameter_mm" in r.stderr and "phase.0.colour" in r.stderr
    r = run("predict", "--mixture", str(tmp_path / "none.toml"))
    assert r.returncode == 2 and "cannot read" in r.stderr


@pytest.mark.parametrize("I_args", [["--I", "1e-3", "1e-2", "0.1"], ["--I", "1e-3,1e-2,0.1"],
                                    ["--I", "1e-3", "--I", "1e-2", "--I", "0.1"],
                                    ["--I", "1e-3", "1e-2,0.1"]])
def test_inertial_numbers_after_one_flag_or_as_a_list(I_args):
    """The forms --I's help names give the same three points, and options after the values
    still parse (--json)."""
    r = run("predict", "--phase", "d=5mm", *I_args, "--json")
    assert r.returncode == 0, r.stderr
    assert [p["I"] for p in json.loads(r.stdout)["points"]] == [1e-3, 1e-2, 0.1]


def test_outside_the_fitted_range_is_said():
    """I = 1e6 gives phi = -7596 by the laws: the point is printed, with a warning naming I and
    the fitted range; a friction outside 0.09-0.8 is named too."""
    r = run("predict", "--phase", "d=5mm,mu=0.05", "--I", "0.1", "1e6", "--json")
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    assert out["points"][1]["phi"] < 0
    assert any("I = 1e+06" in w and "4e-06 <= I <= 1" in w for w in out["warnings"])
    assert any("mu_p = 0.05" in w for w in out["warnings"])
    warned = [ln for ln in r.stderr.splitlines() if ln.startswith("warning:")]
    assert len(warned) == 2
