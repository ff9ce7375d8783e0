"""report.html in a real browser: headless Chromium renders it at 1280 and 800 CSS px.

Checked in the rendered page, as a reader would meet it: every image loaded and decoded
(naturalWidth > 0, no error event), nothing overflows horizontally (scrollWidth <= window
width), no console error or uncaught exception, the verdict card and the numbers table are
in the DOM, and each panel is shown at no less than its design size (96 CSS px per inch of
the matplotlib figure, so tick labels keep their size in points) at 1280 px.

The page itself has no script. A copy of it gets a probe: a script in <head> that records
error events and console.error calls, and one run at the load event that writes the
measurements into a <pre id="probe"> which ``--dump-dom`` returns. The full-page
screenshot of the untouched page is kept as a test artefact under pytest's tmp_path (the
path is printed; ``pytest -s`` shows it).

Chromium comes from the system (``.ci/run`` installs Debian's ``chromium`` with apt-get);
no browser is downloaded by any tool. Without a chromium binary the test is skipped.
"""

from __future__ import annotations

import html
import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse, figures
from chaosmeas.analysis.report import write_report
from chaosmeas.io import read_series

BROWSER = next(
    (b for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None
)
pytestmark = pytest.mark.skipif(
    BROWSER is None,
    reason="no chromium binary on PATH: install Debian's chromium (apt-get install -y "
    "chromium; .ci/run does it) to run the browser test",
)

WIDTHS = (1280, 800)
TIMEOUT = 120  # seconds per browser run: a loaded 2-core machine starts chromium slowly

_HEAD_PROBE = """<script>
window.__errors = [];
window.addEventListener("error", function (e) {
  var what = e.message || (e.target && e.target.outerHTML || "").slice(0, 80);
  window.__errors.push("error: " + what);
}, true);
window.addEventListener("unhandledrejection", function (e) {
  window.__errors.push("unhandled rejection: " + e.reason);
});
var __consoleError = console.error;
console.error = function () {
  window.__errors.push("console.error: " + Array.prototype.join.call(arguments, " "));
  __consoleError.apply(console, arguments);
};
</script>"""

_BODY_PROBE = """<script>
window.addEventListener("load", function () {
  var images = Array.prototype.slice.call(document.images);
  var out = {
    scrollWidth: document.documentElement.scrollWidth,
    scrollHeight: document.documentElement.scrollHeight,
    innerWidth: window.innerWidth,
    images: images.map(function (i) {
      return {complete: i.complete, natural: i.naturalWidth, shown: i.clientWidth,
              attribute: Number(i.getAttribute("width")), alt: i.alt};
    }),
    errors: window.__errors,
    verdict: (document.getElementById("verdict") || {}).textContent || null,
    numbers: document.querySelectorAll("#numbers tr").length
  };
  var pre = document.createElement("pre");
  pre.id = "probe";
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>"""


def _chromium(args: list[str], profile: Path) -> subprocess.CompletedProcess:
    command = [
        BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--no-first-run", "--disable-background-networking", "--disable-component-update",
        "--disable-sync", f"--user-data-dir={profile}", "--hide-scrollbars", *args,
    ]  # fmt: skip
    return subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT)


def measure(page: Path, width: int) -> dict:
    """Render a probed copy of ``page`` at ``width`` CSS px; the probe's measurements."""
    text = page.read_text(encoding="utf-8")
    probed = page.with_name(f".probed-{width}-{page.name}")
    probed.write_text(
        text.replace("</head>", _HEAD_PROBE + "</head>", 1).replace(
            "</body>", _BODY_PROBE + "</body>", 1
        ),
        encoding="utf-8",
    )
    with tempfile.TemporaryDirectory() as profile:
        result = _chromium(
            [f"--window-size={width},900", "--virtual-time-budget=10000", "--dump-dom",
             probed.as_uri()], Path(profile),
        )  # fmt: skip
    probed.unlink()
    found = re.search(r'<pre id="probe">(.*?)</pre>', result.stdout, re.S)
    assert found, f"the probe did not report (exit {result.returncode}):\n{result.stderr[-2000:]}"
    return json.loads(html.unescape(found.group(1)))


def screenshot(page: Path, width: int, height: int, path: Path) -> Path:
    with tempfile.TemporaryDirectory() as profile:
        result = _chromium(
            [f"--window-size={width},{height}", f"--screenshot={path}", page.as_uri()],
            Path(profile),
        )
    assert path.exists() and path.stat().st_size > 0, result.stderr[-2000:]
    return path


@pytest.fixture(scope="module")
def page(tmp_path_factory) -> Path:
    """report.html of a real analysis through the real reader: a noisy sine in µm with
    instrument metadata (a regular verdict; cheap to analyse, ten panels to decode)."""
    folder = tmp_path_factory.mktemp("browser")
    rate = 1000.0
    t = np.arange(3000) / rate
    x = np.sin(2 * np.pi * 31.0 * t) * 60.0 + np.random.default_rng(1).normal(0, 1.0, t.size)
    path = folder / "beam.csv"
    path.write_text(
        "# instrument: laser vibrometer (test)\ntime_s,displacement_um\n"
        + "".join(f"{a:.4f},{b:.5f}\n" for a, b in zip(t, x))
    )
    series = read_series(path)
    analysis = analyse(series.values, series.sampling_rate, AnalysisConfig(max_dim=5))
    return write_report(analysis, series, folder / "report") / "report.html"


@pytest.mark.parametrize("width", WIDTHS)
def test_report_renders_in_chromium(page: Path, width: int, tmp_path: Path):
    probe = measure(page, width)
    assert probe["innerWidth"] == width
    assert probe["scrollWidth"] <= width, f"horizontal overflow: {probe['scrollWidth']} px"
    assert not probe["errors"], probe["errors"]
    images = probe["images"]
    assert len(images) == len(re.findall(r"<img ", page.read_text()))
    assert images and all(i["complete"] and i["natural"] > 0 for i in images), images
    if width == 1280:
        # at design size (width attribute = inches * 96) or larger: tick labels not shrunk
        assert all(i["shown"] >= i["attribute"] - 1 for i in images), images
        assert all(i["attribute"] == round(i["natural"] * 96 / figures.DPI) for i in images), images
    assert probe["verdict"] and probe["verdict"].startswith("regular")
    assert probe["numbers"] >= 10
    shot = screenshot(page, width, probe["scrollHeight"], tmp_path / f"report_{width}.png")
    print(f"screenshot at {width} px: {shot}")


def test_the_probe_sees_what_it_checks(tmp_path: Path):
    """Negative control: a broken image, a console error and a too-wide block are caught."""
    bad = tmp_path / "bad.html"
    bad.write_text(
        '<!DOCTYPE html><html><head><meta charset="utf-8"></head><body>'
        '<img alt="x" src="data:image/png;base64,iVBORw0KGgoAAAA">'
        '<div style="width:2000px">wide</div><script>console.error("boom")</script>'
        '<section id="verdict">x</section></body></html>'
    )
    probe = measure(bad, 800)
    assert probe["scrollWidth"] > 800
    assert probe["images"][0]["natural"] == 0
    assert any("boom" in e for e in probe["errors"])
    assert any(e.startswith("error:") for e in probe["errors"])  # the image's error event
