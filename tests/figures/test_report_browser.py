"""The report in a real headless browser (Chromium): no console or script errors, every figure
decodes, the tables sort on a click, and a screenshot is saved (to $GRANMIX_SCREENSHOT_DIR when
set). Skipped, with the reason, where no Chromium is installed
(Debian: apt-get install chromium)."""

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
         "--disable-extensions", "--allow-file-access-from-files"]

# Installed before the report's own script: collects script errors, console.error calls and
# failed resources, then, after load, checks every image and clicks one column header.
HARNESS = """<script>
window.__errors = [];
window.addEventListener('error', function (e) {
  __errors.push(e.message || ('resource failed: ' + (e.target && e.target.alt))); }, true);
var __ce = console.error;
console.error = function () { __errors.push([].slice.call(arguments).join(' '));
  __ce.apply(console, arguments); };
window.addEventListener('load', function () {
  var imgs = [].slice.call(document.images);
  var t = document.getElementById('results-0');
  t.tHead.rows[0].cells[2].click();
  var mu = [].map.call(t.tBodies[0].rows, function (r) {
    return Number(r.cells[2].getAttribute('data-value')); });
  var pre = document.createElement('pre');
  pre.id = 'harness';
  pre.textContent = JSON.stringify({errors: __errors, n_images: imgs.length,
    broken: imgs.filter(function (i) { return !(i.complete && i.naturalWidth > 0); })
               .map(function (i) { return i.alt; }),
    mu_after_click: mu, header_class: t.tHead.rows[0].cells[2].className});
  document.body.appendChild(pre);
});
</script>"""


def _browser():
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no Chromium here (apt-get install chromium): the browser check did not run")


def _run(browser, *args, timeout=180):
    return subprocess.run([browser, *FLAGS, *args], capture_output=True, text=True,
                          timeout=timeout)


def test_report_renders_in_a_headless_browser(report, tmp_path):
    browser = _browser()
    out, tables = report
    text = out.read_text()
    page = tmp_path / "harness.html"
    page.write_text(text.replace("<head>", "<head>" + HARNESS, 1))
    r = _run(browser, "--enable-logging=stderr", "--v=0", "--virtual-time-budget=20000",
             "--dump-dom", page.as_uri())
    m = re.search(r'<pre id="harness">(.*?)</pre>', r.stdout, re.S)
    assert m, f"the page did not finish loading: {r.stderr[-2000:]}"
    result = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert result["errors"] == []
    assert "Uncaught" not in r.stderr
    # every figure the page holds was decoded (how many depends on what the fits determined)
    assert result["n_images"] == text.count("<img ") and result["n_images"] > 0
    assert result["broken"] == []
    # the click sorted the first results table by mu, ascending
    mu = np.array(result["mu_after_click"])
    np.testing.assert_allclose(mu, np.sort(tables["mono 5 mm"]["mu"].to_numpy()), rtol=1e-15)
    assert "sorted-asc" in result["header_class"]

    shot = tmp_path / "report.png"
    r = _run(browser, "--hide-scrollbars", "--window-size=1400,1800",
             f"--screenshot={shot}", out.as_uri())
    assert shot.is_file() and shot.stat().st_size > 20_000, r.stderr[-2000:]
    keep = os.environ.get("GRANMIX_SCREENSHOT_DIR")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(shot, Path(keep) / "report_screenshot.png")
