"""chaosmeas.analysis.report: the evidence panels show what the analysis used, the HTML carries
verdict, reasons and warnings, and nothing half-written is ever left in place."""

from __future__ import annotations

import base64
import json
import math
import re

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse, report
from chaosmeas.analysis.report import PANELS, format_summary, summary_dict, write_json, write_report
from chaosmeas.datasets.reference_systems import henon
from chaosmeas.errors import InputError
from chaosmeas.io import read_series

RATE = 1000.0


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """A real 2000-sample Hénon series through the real reader and pipeline."""
    x = henon(2000, seed=3)[:, 0]
    path = tmp_path_factory.mktemp("data") / "henon.csv"
    t = np.arange(x.size) / RATE
    path.write_text("t [s],x [um]\n" + "".join(f"{a:.6f},{b:.17g}\n" for a, b in zip(t, x)))
    series = read_series(path)
    analysis = analyse(series.values, series.sampling_rate, AnalysisConfig(max_dim=6))
    return series, analysis


def numbers(value):
    if isinstance(value, dict):
        for v in value.values():
            yield from numbers(v)
    elif isinstance(value, list):
        for v in value:
            yield from numbers(v)
    elif isinstance(value, (int, float)) and not isinstance(value, bool):
        yield value


def test_report_folder_holds_summary_panels_and_html(case, tmp_path):
    series, analysis = case
    out = write_report(analysis, series, tmp_path / "report")
    names = {p.name for p in out.iterdir() if not p.name.startswith(".")}
    assert names == {"summary.json", "report.html", *(name for name, _ in PANELS)}
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(summary_dict(analysis, series)))
    assert all(math.isfinite(v) for v in numbers(summary))
    assert summary["source"]["unit"] == "um"
    html = (out / "report.html").read_text()
    assert f"verdict: {summary['verdict']}" in html
    for text in summary["reasons"] + summary["warnings"]:
        assert report.html.escape(text) in html
    # self-contained: every panel embedded byte for byte, no external references
    embedded = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    assert [base64.b64decode(e) for e in embedded] == [
        (out / name).read_bytes() for name, _ in PANELS
    ]
    assert not re.search(r'(src|href)="(?!data:)', html)


def test_panels_show_what_the_analysis_used(case):
    series, analysis = case
    T = analysis.delay.samples
    ax = report._plot_pseudo_state(analysis, series).axes[0]
    xy = ax.lines[0].get_xydata()
    np.testing.assert_array_equal(xy[:, 0], series.values[:-T])
    np.testing.assert_array_equal(xy[:, 1], series.values[T:])
    ax = report._plot_autocorrelation(analysis, series).axes[0]
    marked = [line.get_xdata()[0] for line in ax.lines if "T =" in str(line.get_label())]
    assert marked == [pytest.approx(T / RATE)]
    ax = report._plot_phase_plane(analysis, series).axes[0]
    z, dz = ax.lines[0].get_xydata().T
    np.testing.assert_array_equal(z, series.values)
    central = (series.values[2:] - series.values[:-2]) * RATE / 2
    np.testing.assert_allclose(dz[1:-1], central)
    region = analysis.dimension.scaling_region
    if region is not None:
        ax = report._plot_local_slopes(analysis, series).axes[0]
        (shade,) = [p for p in ax.patches if p.get_label() == "scaling region"]
        x0, x1 = shade.get_x(), shade.get_x() + shade.get_width()
        assert (x0, x1) == (pytest.approx(np.log10(region[0])), pytest.approx(np.log10(region[1])))
    ax = report._plot_correlation_integral(analysis, series).axes[0]
    assert len([line for line in ax.lines if line.get_label().startswith("m =")]) == len(
        analysis.correlation.dimensions
    )


def test_interrupted_report_leaves_nothing(case, tmp_path, monkeypatch):
    series, analysis = case
    calls = []

    def failing_save(figure, path):
        calls.append(path.name)
        if len(calls) == 4:
            raise RuntimeError("disk full")
        return original(figure, path)

    original = report._save_figure
    monkeypatch.setattr(report, "_save_figure", failing_save)
    with pytest.raises(RuntimeError, match="disk full"):
        write_report(analysis, series, tmp_path / "new")
    assert not (tmp_path / "new").exists()
    assert list(tmp_path.iterdir()) == []  # no staging folder left behind


def test_interrupted_rerun_keeps_the_previous_report(case, tmp_path, monkeypatch):
    series, analysis = case
    out = write_report(analysis, series, tmp_path / "rep", plots=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    def broken_html(*_):
        raise KeyboardInterrupt

    monkeypatch.setattr(report, "_html", broken_html)
    with pytest.raises(KeyboardInterrupt):
        write_report(analysis, series, out, plots=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]


def test_rerun_replaces_a_report_but_never_a_foreign_folder(case, tmp_path):
    series, analysis = case
    out = write_report(analysis, series, tmp_path / "rep", plots=False)
    (out / "stale.png").write_bytes(b"old")
    write_report(analysis, series, out, plots=False)
    assert not (out / "stale.png").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]
    foreign = tmp_path / "thesis"
    foreign.mkdir()
    (foreign / "chapter1.tex").write_text("precious")
    with pytest.raises(InputError, match="other files"):
        write_report(analysis, series, foreign)
    assert [p.name for p in foreign.iterdir()] == ["chapter1.tex"]
    (tmp_path / "afile").write_text("x")
    with pytest.raises(InputError, match="is a file"):
        write_report(analysis, series, tmp_path / "afile")


def test_without_plots_no_images(case, tmp_path):
    series, analysis = case
    out = write_report(analysis, series, tmp_path / "rep", plots=False)
    assert not list(out.glob("*.png"))
    assert "data:image/png" not in (out / "report.html").read_text()


def test_write_json_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "result.json"
    write_json({"verdict": "regular", "x": np.float64(1.5), "n": np.int64(3)}, path)
    assert json.loads(path.read_text()) == {"verdict": "regular", "x": 1.5, "n": 3}
    before = path.read_bytes()

    def failing_replace(*_):
        raise OSError("interrupted")

    monkeypatch.setattr(report.os, "replace", failing_replace)
    with pytest.raises(OSError):
        write_json({"verdict": "chaotic"}, path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


def test_summary_line_states_verdict_dimension_delay_and_size(case):
    series, analysis = case
    data = analysis.to_dict()
    text = format_summary(analysis, series)
    assert text.splitlines()[0] == f"henon.csv: {data['verdict']}"
    value = data["correlation_dimension"]["value"]
    if value is not None:
        assert f"D2 = {value:.3g}" in text
    T = data["delay"]["samples"]
    assert f"delay T = {T} sample" in text
    assert f"{T / RATE * 1e3:.4g} ms" in text
    assert f"N = {len(series)} samples at {RATE:g} Hz" in text
    assert re.search(r"time taken \d+\.\d\d s", text)
