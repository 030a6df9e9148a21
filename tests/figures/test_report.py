"""granmix report: one self-contained HTML file whose tables hold the sweeps' numbers, with
every figure embedded and the runs' warnings; bad folders refused in one line, nothing written."""

import json
from html.parser import HTMLParser

import numpy as np
import pytest

from granmix.cli.app import main
from granmix.figures import FIGURES


class Tables(HTMLParser):
    """Every table by id: rows of (text, data-value) per cell; and every img src."""

    def __init__(self):
        super().__init__()
        self.tables, self.images, self._id, self._row, self._cell = {}, [], None, None, None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self._id = a.get("id")
            self.tables.setdefault(self._id, [])
        elif tag == "tr" and self._id is not None:
            self._row = []
        elif tag == "td" and self._row is not None:
            self._cell = ["", a.get("data-value")]
        elif tag == "img":
            self.images.append(a.get("src", ""))

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[0] += data

    def handle_endtag(self, tag):
        if tag == "td" and self._cell is not None:
            self._row.append(tuple(self._cell))
            self._cell = None
        elif tag == "tr" and self._row is not None:
            if self._row:
                self.tables[self._id].append(self._row)
            self._row = None
        elif tag == "table":
            self._id = None


def test_report_tables_hold_the_sweeps_numbers(report):
    out, tables = report
    page = Tables()
    page.feed(out.read_text())
    for k, table in enumerate(tables.values()):
        rows = page.tables[f"results-{k}"]
        assert [r[0][0] for r in rows] == list(table["job"])
        # columns: run, I, mu, phi, ...: data-value is the number at full precision
        for col, name in ((1, "I"), (2, "mu"), (3, "phi")):
            np.testing.assert_allclose([float(r[col][1]) for r in rows], table[name],
                                       rtol=1e-15)
        # the shown text carries the standard error beside the value
        assert "\u00b1" in rows[0][2][0]
    assert sorted(p.name for p in out.parent.iterdir()) == ["report.html"]  # nothing beside


def test_report_shows_each_phase_share(report, two_sweeps):
    out, _ = report
    root, _ = two_sweeps
    page = Tables()
    page.feed(out.read_text())
    rows = page.tables["phases-1"]  # the bidisperse sweep
    run = json.loads((root / "bi" / "runs" / "I_02" / "summary.json").read_text())
    shown = [r for r in rows if r[0][0] == "I_02"]
    assert [float(r[2][1]) for r in shown] == [p["concentration"] for p in run["phases"]]
    assert "phases-0" not in page.tables  # one phase: no shares


def test_report_shows_fits_beside_the_paper_and_the_warnings(report, two_sweeps):
    out, _ = report
    root, _ = two_sweeps
    page = Tables()
    text = out.read_text()
    page.feed(text)
    fit = json.loads((root / "mono" / "fit.json").read_text())
    params = {r[0][0]: r for r in page.tables["params-0"]}
    for name in ("mu1", "mu2", "I0", "phic", "a", "gamma"):
        assert float(params[name][1][1]) == pytest.approx(fit[name]["value"], rel=1e-15)
        assert float(params[name][2][1]) == pytest.approx(fit[name]["ci95"][0], rel=1e-15)
    assert float(params["mu1"][4][1]) == pytest.approx(0.4607)  # the paper's eq. (10)
    assert "I_03: not steady" in text
    assert "I_00" in text and "profiles of each run" in text


def test_report_is_self_contained_with_every_figure(report):
    out, _ = report
    text = out.read_text()
    page = Tables()
    page.feed(text)
    assert all(src.startswith("data:image/png;base64,") for src in page.images)
    for name in FIGURES:
        assert f'data-figure="{name}"' in text
    assert 'data-figure="profiles' in text  # the runs with profiles.nc
    for needle in ("http://", "https://", "<link", "src=\"/", "@import"):
        assert needle not in text


def test_report_refuses_bad_folders_in_one_line(tmp_path, capsys):
    not_sweep = tmp_path / "plain"
    not_sweep.mkdir()
    (not_sweep / "notes.txt").write_text("x")
    empty = tmp_path / "empty"
    (empty / "runs" / "I_00").mkdir(parents=True)
    (empty / "sweep.json").write_text(json.dumps({"sweep": {"label": "x"}}))
    (empty / "runs" / "I_00" / "config.json").write_text("{}")  # started, never finished
    for folder, words in ((not_sweep, "a sweep folder"), (empty, "at least one finished run"),
                          (tmp_path / "missing", "an existing sweep folder")):
        out = tmp_path / "r.html"
        assert main(["report", str(folder), "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and words in err[0] and err[0].startswith("error: DIR")
        assert not out.exists()


def test_report_refuses_a_calibration_file_it_cannot_use(two_sweeps, tmp_path, capsys):
    root, _ = two_sweeps
    bad = tmp_path / "coefficients.toml"
    bad.write_text('version = "0.0-not-a-calibration"\n')
    out = tmp_path / "r.html"
    assert main(["report", str(root / "mono"), "--coefficients", str(bad), "--out",
                 str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error:")
    assert not out.exists()
