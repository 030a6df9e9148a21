"""The README's tour, run as written: every command of its table, in its order, in one folder.

The commands come from README.md itself, so a changed option or a new row cannot drift from what
works. Only the sizes are the test's: the example config is shrunk after ``run --example`` wrote
it (a 4 x 4 x 6 D43 cell, short windows), and the sweep config the tour assumes (``s.toml``) is
that config in a small Lees-Edwards box with five inertial numbers; the folder the tour's
``campaign`` row names (``campaigns/paper``, relative to the working folder) holds that one sweep.
The whole tour (a few minutes of DEM) runs in the slow suite; the default suite runs the rows
that need no DEM as written and checks that every option the other rows use is one their
sub-command offers. ``granmix demo`` runs as written in the slow suite.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli_w

README = Path(__file__).resolve().parents[2] / "README.md"
CLI = [sys.executable, "-c", "import sys; from granmix.cli.app import main; "
       "sys.exit(main(sys.argv[1:]))"]
# What the test prepares or runs elsewhere, by sub-command: a new tour row must be added here.
KNOWN = {"predict", "run", "cg", "sweep", "fit", "export", "export-rheology", "figures",
         "campaign", "calibrate", "report", "flow", "demo", "--version"}


def tour_commands() -> list[str]:
    """The first-column commands of the README's tour table, optional [..] parts dropped."""
    text = README.read_text()
    table = text[text.index("## A short tour"):]
    table = table[: table.index("\n\n", table.index("|---"))]
    commands = re.findall(r"^\| `(granmix [^`]+)` \|", table, flags=re.MULTILINE)
    return [re.sub(r"\s*\[[^\]]*\]", "", c).strip() for c in commands]


def _shrink_run_config(path: Path) -> None:
    cfg = tomllib.loads(path.read_text())
    cfg["cell"].update(length_x=4.0, length_z=4.0, bed_height=6.0)
    cfg["protocol"].update(compaction_time=10.0, steady_window_strain=0.5,
                           max_transient_strain=2.0)
    cfg["sampling"].update(window_strain=2.0)
    path.write_text(tomli_w.dumps(cfg))
    # Six points in a 6^3 D43 box, 2 strain each: enough that a point or two flagged (pressure
    # error > 1 %: measured 1.1 % at I = 0.15 once) leaves mu(I) and phi(I) determined.
    sweep = dict(cfg, cell={"kind": "lees_edwards", "length_x": 6.0, "length_z": 6.0,
                            "bed_height": 6.0},
                 state={"pressure": 2000.0},
                 sweep={"inertial_numbers": [0.02, 0.03, 0.05, 0.08, 0.12, 0.2],
                        "label": "tour"})
    (path.parent / "s.toml").write_text(tomli_w.dumps(sweep))
    campaign = path.parent / "campaigns" / "paper"
    campaign.mkdir(parents=True)
    (campaign / "mono_5mm.toml").write_text(tomli_w.dumps(sweep))


def _run(command: str, cwd: Path) -> subprocess.CompletedProcess:
    words = shlex.split(command)
    out_file = None
    if ">" in words:  # the tour's one shell redirection: `... > c.toml`
        k = words.index(">")
        words, out_file = words[:k], cwd / words[k + 1]
    r = subprocess.run([*CLI, *words[1:]], cwd=cwd, capture_output=True, text=True, timeout=2400)
    assert r.returncode == 0, f"`{command}` exited {r.returncode}: {r.stderr[-2000:]}"
    if out_file is not None:
        out_file.write_text(r.stdout)
    return r


def test_the_tour_table_lists_only_commands_this_test_knows():
    commands = tour_commands()
    assert len(commands) >= 8
    assert {shlex.split(c)[1] for c in commands} <= KNOWN


NO_DEM = {"predict", "flow", "--version"}


def test_tour_rows_without_dem_run_and_every_option_exists(tmp_path):
    ran = set()
    for command in tour_commands():
        words = shlex.split(command)
        sub = words[1]
        if sub in NO_DEM or (sub == "run" and "--example" in words):
            _run(command, tmp_path)
            ran.add(sub)
            continue
        r = subprocess.run([*CLI, sub, "--help"], capture_output=True, text=True, timeout=120,
                           env={**os.environ, "COLUMNS": "200"})
        assert r.returncode == 0, r.stderr
        for option in (w.split("=")[0] for w in words[2:] if w.startswith("--")):
            assert option in r.stdout, f"`{command}`: {option} is not an option of {sub}"
    assert NO_DEM | {"run"} <= ran
    assert (tmp_path / "c.toml").read_text().startswith("# granmix run config")


@pytest.mark.slow
def test_every_tour_command_runs_as_written(tmp_path):
    ran = []
    for command in tour_commands():
        sub = shlex.split(command)[1]
        if sub == "demo":
            continue  # test_the_demo_runs_as_written (slow)
        r = _run(command, tmp_path)
        ran.append(sub)
        if sub == "run" and "--example" in command:
            _shrink_run_config(tmp_path / "c.toml")
        if sub == "predict":
            assert "mu1 =" in r.stdout and "0.01" in r.stdout
    assert KNOWN - {"demo"} <= set(ran)
    assert (tmp_path / "r" / "summary.json").is_file()
    assert (tmp_path / "d" / "fit.json").is_file()
    assert any((tmp_path / "d").rglob("*.png"))
    assert (tmp_path / "c" / "coefficients.toml").is_file()
    assert (tmp_path / "report.html").is_file()
    assert any((tmp_path / "r").rglob("*.vtp")) or any((tmp_path / "r").rglob("*.vtk"))


@pytest.mark.slow
def test_the_demo_runs_as_written(tmp_path):
    (command,) = [c for c in tour_commands() if shlex.split(c)[1] == "demo"]
    _run(command, tmp_path)
    assert (tmp_path / "granmix-demo" / "fit.json").is_file()
