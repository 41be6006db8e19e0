"""The HTML report in a real headless Chromium (Debian package ``chromium``, installed by
scripts/install-avr.sh): at 1280 px no horizontal overflow, every table and every figure
present and decoded.

A measuring script is appended to a copy of each report; ``chromium --dump-dom`` runs it
after the page's load event and the test reads its JSON back from the DOM.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess

import pytest
from reportruns import make_runs

from smarig.record import read_run
from smarig.report import write_report

pytestmark = pytest.mark.slow  # three simulated runs, their figures (and Chromium)

WIDTH = 1280
MEASURE = """<script>
window.addEventListener('load', function () {
  var doc = document.documentElement;
  var boxes = Array.from(document.querySelectorAll('table, img, pre, h1, h2, p, li'));
  var r = {
    innerWidth: window.innerWidth,
    scrollWidth: Math.max(doc.scrollWidth, document.body.scrollWidth),
    tables: document.querySelectorAll('table').length,
    images: document.images.length,
    decoded: Array.from(document.images).filter(function (i) {
      return i.complete && i.naturalWidth > 0; }).length,
    rightmost: Math.max.apply(null, boxes.map(function (b) {
      return Math.ceil(b.getBoundingClientRect().right); }).concat([0])),
    scrolled: Array.from(document.querySelectorAll('.scroll')).filter(function (s) {
      return s.scrollWidth > s.clientWidth; }).length
  };
  var pre = document.createElement('pre');
  pre.id = 'smarig-measure';
  pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>"""


def _chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no chromium: `bash scripts/install-avr.sh` installs Debian's package")


def _flags(profile) -> list[str]:
    flags = [
        "--headless",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        "--hide-scrollbars",
        f"--user-data-dir={profile}",
    ]
    if os.geteuid() == 0:
        flags.append("--no-sandbox")  # root: Chromium refuses its sandbox
    return flags


def measure(html_path, tmp_path) -> dict:
    page = tmp_path / f"{html_path.parent.name}-measured.html"
    page.write_text(html_path.read_text(encoding="utf-8").replace("</body>", MEASURE + "</body>"))
    p = subprocess.run(
        [
            _chromium(),
            *_flags(tmp_path / f"profile-{page.stem}"),
            f"--window-size={WIDTH},900",
            "--virtual-time-budget=10000",
            "--dump-dom",
            page.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    m = re.search(r'<pre id="smarig-measure">(.*?)</pre>', p.stdout, re.S)
    assert m, f"no measurement in the DOM (exit {p.returncode}): {p.stderr[-2000:]}"
    return json.loads(m.group(1).replace("&quot;", '"'))


@pytest.fixture(scope="module")
def reports(tmp_path_factory):
    _chromium()
    runs = make_runs(tmp_path_factory.mktemp("browser-runs"))
    return {k: write_report(read_run(p), p / "report.html") for k, p in runs.items()}


@pytest.mark.parametrize("name", ["binary", "prfc", "prdfc", "failed"])
def test_report_fits_1280_px_with_every_table_and_figure(reports, name, tmp_path):
    path = reports[name]
    html = path.read_text(encoding="utf-8")
    r = measure(path, tmp_path)
    assert r["innerWidth"] == WIDTH
    assert r["scrollWidth"] <= WIDTH, r  # no horizontal overflow of the page
    assert r["rightmost"] <= WIDTH, r
    assert r["scrolled"] == 0, r  # no table needs its own scroll bar at this width either
    assert r["tables"] == html.count("<table"), r
    assert r["images"] == html.count("<img") and r["decoded"] == r["images"], r
    # tables: run facts, cycles or tracking, phase resistances; figures: time series,
    # states, the resistance-displacement loop (a PRDFC run: only when the analysis
    # finds a heating cycle in it, which depends on the fragment's hold duties)
    from smarig.analysis.runs import analyze_run

    loop = 1
    if name == "prdfc":
        loop = 1 if analyze_run(read_run(path.parent)).get("cycles") else 0
    expected = {"binary": (3, 3), "prfc": (3, 3), "prdfc": (3, 2 + loop), "failed": (1, 0)}[name]
    assert (r["tables"], r["images"]) == expected, r


def test_screenshot_of_the_prfc_report(reports, tmp_path):
    shot = tmp_path / "report.png"
    p = subprocess.run(
        [
            _chromium(),
            *_flags(tmp_path / "profile-shot"),
            f"--window-size={WIDTH},1400",
            f"--screenshot={shot}",
            reports["prfc"].as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert shot.exists() and shot.stat().st_size > 20_000, p.stderr[-2000:]
    assert shot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
