"""The demo's tables say where a result is doubtful: an undetermined fit parameter and a run's
warnings are printed beside the numbers, not only in fit.json and results.csv."""

from __future__ import annotations

import pandas as pd
from rich.console import Console

from granmix.campaign.demo import measured_table, summary_table


def _text(table) -> str:
    console = Console(record=True, width=200)
    console.print(table)
    return console.export_text()


def test_undetermined_parameter_is_marked():
    fit = {"mu1": {"value": 0.37, "ci95": [0.36, 0.38], "determined": True},
           "I0": {"value": 2.0, "ci95": [None, None], "determined": False}}
    lines = {line.split()[1]: line for line in _text(summary_table(fit)).splitlines()
             if line.strip().startswith(("│ mu1", "│ I0", "| mu1", "| I0"))}
    assert "not determined" in lines["I0"]
    assert "not determined" not in lines["mu1"]


def test_run_warnings_are_printed_beside_their_row():
    results = pd.DataFrame({
        "I": [0.01, 0.5], "I_stderr": [1e-4, 1e-2], "mu": [0.38, 0.6],
        "mu_stderr": [0.005, 0.02], "phi": [0.59, 0.5], "phi_stderr": [0.001, 0.003],
        "Theta": [1e-4, 0.05], "warnings": ["", "not steady"]})
    rows = [line for line in _text(measured_table(results)).splitlines() if "0.01" in line
            or "0.5 " in line]
    assert any("not steady" in r and "0.6" in r for r in rows)
    assert not any("not steady" in r and "0.38" in r for r in rows)
