"""chaosmeas.analysis.report: the evidence panels show what the analysis used, the HTML carries
verdict, reasons and warnings, and nothing half-written is ever left in place."""

from __future__ import annotations

import base64
import collections
import dataclasses
import json
import math
import re
import types
from dataclasses import replace
from html.parser import HTMLParser

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse, figures, report
from chaosmeas.analysis.format import prose, with_uncertainty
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
    # the Hénon case runs the surrogate test and fits a Lyapunov exponent: every panel draws,
    # the embedding-dimension one once the pipeline gives an ``embedding`` (Cao E1/E2)
    drawn = [p for p in PANELS if p.draw(analysis, series) is not None]
    assert {p.name for p in PANELS} - {p.name for p in drawn} <= (
        set() if getattr(analysis, "embedding", None) is not None else {"embedding_dimension.png"}
    )
    assert names == {"summary.json", "report.html", *(panel.name for panel in drawn)}
    summary = json.loads((out / "summary.json").read_text())
    assert summary == json.loads(json.dumps(summary_dict(analysis, series)))
    assert all(math.isfinite(v) for v in numbers(summary))
    assert summary["source"]["unit"] == "um"
    html = (out / "report.html").read_text()
    assert f'<p class="label" style="background:{report.COLOURS["chaotic"]}">chaotic</p>' in html
    for text in summary["reasons"] + summary["warnings"]:
        assert report.html.escape(prose(text, "um")) in html
    assert "+-" not in html and not re.search(r"\d um\b", html)
    assert 'id="numbers"' in html and 'id="verdict"' in html
    # self-contained: every panel embedded byte for byte, shown at 96 CSS px per inch (its
    # design size) from 150 dpi pixels; no external references, no script
    embedded = re.findall(r'width="(\d+)" height="(\d+)" src="data:image/png;base64,([^"]+)"', html)
    assert [base64.b64decode(e) for _, _, e in embedded] == [
        (out / panel.name).read_bytes() for panel in drawn
    ]
    for width, height, data in embedded:
        png = base64.b64decode(data)
        pixels = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
        assert (int(width), int(height)) == tuple(round(p * 96 / figures.DPI) for p in pixels)
    assert not re.search(r'(src|href)="(?!data:)', html)
    assert "<script" not in html


def test_decisive_panel_comes_first_and_sections_follow(case, tmp_path):
    series, analysis = case
    html = (write_report(analysis, series, tmp_path / "r") / "report.html").read_text()
    order = [html.index(s) for s in ('id="verdict"', 'id="local_slopes"', 'id="phase_plane"',
                                     'id="numbers"', 'id="surrogates"')]  # fmt: skip
    assert order == sorted(order)


def test_every_axis_carries_a_unit(case):
    series, analysis = case
    for panel in PANELS:
        figure = panel.draw(analysis, series)
        if figure is None:  # nothing to draw (tests/test_report_toolbox.py draws them)
            continue
        for ax in figure.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                assert label, f"{panel.name}: an axis without a label"
                assert re.search(r"\[.+\]|dimensionless|embedding dimension m|surrogates|in µm",
                                 label), f"{panel.name}: no unit in {label!r}"  # fmt: skip
                assert not re.search(r"\bum\b", label), label
    ax = figures.local_slopes_panel(analysis, series).axes[0]
    assert ax.get_xlabel() == "r [µm]" and ax.get_xscale() == "log"
    ax = figures.spectrum_panel(analysis, series).axes[0]
    assert ax.get_ylabel() == "power spectral density [µm²/Hz]"
    ax = figures.pseudo_state_panel(analysis, series).axes[0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("z(t) [µm]", "z(t + T) [µm]")


def test_panels_show_what_the_analysis_used(case):
    series, analysis = case
    T = analysis.delay.samples
    ax = figures.pseudo_state_panel(analysis, series).axes[0]
    xy = ax.lines[0].get_xydata()
    np.testing.assert_array_equal(xy[:, 0], series.values[:-T])
    np.testing.assert_array_equal(xy[:, 1], series.values[T:])
    ax = figures.autocorrelation_panel(analysis, series).axes[0]
    factor, unit = figures.time_scale(analysis.delay.acf.size / RATE)
    marked = [line.get_xdata()[0] for line in ax.lines if "T =" in str(line.get_label())]
    assert marked == [pytest.approx(T / RATE * factor)]
    assert ax.get_xlabel() == f"lag [{unit}]"
    ax = figures.phase_plane_panel(analysis, series).axes[0]
    z, dz = ax.lines[0].get_xydata().T
    np.testing.assert_array_equal(z, series.values)
    central = (series.values[2:] - series.values[:-2]) * RATE / 2
    np.testing.assert_allclose(dz[1:-1], central)
    d = analysis.dimension
    ax = figures.local_slopes_panel(analysis, series).axes[0]
    (shade,) = [p for p in ax.patches if p.get_label() == "scaling region"]
    x0, x1 = shade.get_x(), shade.get_x() + shade.get_width()
    assert (x0, x1) == (pytest.approx(d.scaling_region[0]), pytest.approx(d.scaling_region[1]))
    (band,) = [c for c in ax.collections if c.get_label() == "D2 ± 1σ"]
    y = band.get_paths()[0].vertices[:, 1]
    assert (y.min(), y.max()) == (
        pytest.approx(d.value - d.uncertainty),
        pytest.approx(d.value + d.uncertainty),
    )
    slopes = [line for line in ax.lines if line.get_label().startswith("m =")]
    assert len(slopes) == len(d.dimensions)
    np.testing.assert_allclose(slopes[-1].get_xdata(), np.exp(d.log_r))
    ax = figures.correlation_integral_panel(analysis, series).axes[0]
    assert len([line for line in ax.lines if line.get_label().startswith("m =")]) == len(
        analysis.correlation.dimensions
    )


def test_dimension_panel_has_the_error_bars(case):
    series, analysis = case
    ax = figures.dimension_panel(analysis, series).axes[0]
    (bars,) = ax.containers
    segments = bars.lines[2][0].get_segments()
    half = [(s[1][1] - s[0][1]) / 2 for s in segments]
    np.testing.assert_allclose(half, analysis.dimension.by_dimension_uncertainty)


def test_divergence_panel_draws_the_fit_behind_the_exponent(case):
    series, analysis = case
    estimate = analysis.lyapunov
    assert estimate.value is not None
    k, line = figures.fitted_line(estimate, RATE)
    start, stop = estimate.fit_range
    np.testing.assert_array_equal(k, np.arange(start, stop))
    # slope = the exponent per sample; the line is the least-squares fit to S(k) there
    slope, intercept = np.polyfit(k, estimate.divergence[start:stop], 1)
    np.testing.assert_allclose(np.diff(line), estimate.value / RATE)
    assert slope == pytest.approx(estimate.value / RATE, rel=1e-9)
    np.testing.assert_allclose(line, intercept + slope * k, rtol=1e-9, atol=1e-12)
    ax = figures.divergence_panel(analysis, series).axes[0]
    (fit,) = [line for line in ax.lines if str(line.get_label()).startswith("fit: λ1 =")]
    assert with_uncertainty(estimate.value, estimate.uncertainty, "1/s") in fit.get_label()


def test_surrogate_panel_shows_data_against_distribution(case):
    series, analysis = case
    test = analysis.surrogates
    ax = figures.surrogates_panel(analysis, series).axes[0]
    heights = [patch.get_height() for patch in ax.patches]
    assert sum(heights) == test.n
    (data,) = [line for line in ax.lines if str(line.get_label()).startswith("data")]
    assert data.get_xdata()[0] == pytest.approx(test.value)
    assert f"rank {test.rank} of {test.n + 1}" in ax.get_title()
    # no test, no panel: the table says why
    assert figures.surrogates_panel(replace(analysis, surrogates=None), series) is None


def test_surrogates_not_run_say_why(case):
    _, analysis = case
    lines = replace(analysis.spectrum, is_line_spectrum=True)
    text = report.surrogates_outcome(replace(analysis, surrogates=None, spectrum=lines))
    assert text.startswith("not run: not needed, because the spectrum consists of lines")
    never = replace(analysis.config, surrogates="never")
    text = report.surrogates_outcome(replace(analysis, surrogates=None, config=never))
    assert text.startswith("not run: switched off")
    assert (
        "None"
        not in dict(report.numbers_table(replace(analysis, surrogates=None)))["surrogate test"]
    )


def test_numbers_table_has_lines_lyapunov_delay_in_ms_and_the_file_metadata(beam_page):
    series, analysis, html = beam_page
    rows = dict(report.numbers_table(analysis, series))
    assert rows["unit of the signal"] == "µm"
    # 4000 samples in four Welch segments: 1 Hz bins, so whole hertz
    assert re.search(r"of the power in 2 lines at 32, 64 Hz", rows["spectral lines"])
    T = analysis.delay.samples
    assert rows["delay T"].startswith(f"{T} samples = {T:g} ms")
    assert "largest Lyapunov exponent λ1" in rows
    assert "<th>instrument</th><td>vibrometer 7</td>" in html
    assert "spectrum consists of lines" in html  # the card's sentence: a regular verdict
    # panels carry their name as id: the spectrum is shown, no surrogate panel (not run)
    assert 'id="spectrum"' in html and 'id="surrogates"' not in html


def test_fields_a_later_pipeline_adds_are_shown(case, tmp_path):
    """A noise level on the Analysis is marked on the decisive panel and listed in the
    table in words, as is a thinned embedding; an evidence table on the verdict is
    rendered."""
    series, analysis = case
    noise = dataclasses.replace(analysis.noise, sigma=0.02, uncertainty=0.001)
    extended = replace(analysis, noise=noise, stride=3)
    ax = figures.local_slopes_panel(extended, series).axes[0]
    (line,) = [line for line in ax.lines if line.get_label() == "noise level"]
    assert line.get_xdata()[0] == pytest.approx(0.02)
    rows = dict(report.numbers_table(extended, series))
    assert rows["noise level"].startswith("0.0200 ± 0.0010")
    assert "of the signal's standard deviation" in rows["noise level"]
    assert rows["delay vectors from"].startswith("one sample in 3")
    Evidence = collections.namedtuple("Evidence", "name supports strength value detail")
    verdict = types.SimpleNamespace(
        label="chaotic", reasons=analysis.verdict.reasons,
        evidence=(Evidence("plateau", "chaotic", "strong", 1.21, "m = 3..6"),),
    )  # fmt: skip
    out = write_report(replace(analysis, verdict=verdict), series, tmp_path / "r", plots=False)
    html = (out / "report.html").read_text()
    assert 'id="evidence"' in html
    assert "<th>plateau</th><td>chaotic</td><td>strong</td><td>1.21</td>" in html


def test_notebook_shows_the_card_and_the_decisive_panel(case):
    series, analysis = case
    fragment = report.notebook_html(analysis, series)
    assert 'id="verdict"' in fragment and fragment.count("<img") == 1
    assert 'id="local_slopes"' in fragment
    assert analysis._repr_html_().count("<img") == 1  # what Jupyter calls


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
    text = format_summary(analysis, series)
    assert text.splitlines()[0] == f"henon.csv: {analysis.verdict.label}"
    d = analysis.dimension
    assert f"D2 = {with_uncertainty(d.value, d.uncertainty)} from m = " in text
    assert "µm (a factor" in text  # the scaling region in the file's unit
    T = analysis.delay.samples
    assert f"delay T = {T} sample{'s' if T != 1 else ''} = {T:g} ms" in text
    assert f"N = {len(series)} samples at {RATE:g} Hz" in text
    assert "surrogates: linear Gaussian null rejected" in text
    assert "+-" not in text
    assert re.search(r"time taken \d+\.\d\d s", text)


# ----------------------------------------------------------------------------------------
# the page as a reader meets it: the text of each part, parsed from the HTML


class _Text(HTMLParser):
    """The visible text of every element with an id, and of every <li>, <th> and <td>."""

    def __init__(self):
        super().__init__()
        self.open: list[tuple[str, str | None]] = []
        self.by_id: dict[str, str] = collections.defaultdict(str)
        self.items: list[str] = []
        self.cells: list[list[str]] = []
        self.sections: list[str] = []  # the <h3> headings, with the items under each
        self.under: dict[str, list[str]] = collections.defaultdict(list)
        self.text = ""

    def handle_starttag(self, tag, attrs):
        self.open.append((tag, dict(attrs).get("id")))
        if tag == "li":
            self.items.append("")
        if tag == "tr":
            self.cells.append([])
        if tag in ("th", "td") and self.cells:
            self.cells[-1].append("")
        if tag == "h3":
            self.sections.append("")

    def handle_endtag(self, tag):
        while self.open:
            if self.open.pop()[0] == tag:
                break
        if tag == "li" and self.sections:
            self.under[self.sections[-1]].append(self.items[-1])

    def handle_data(self, data):
        if any(tag in ("style", "title") for tag, _ in self.open):
            return
        self.text += data
        for _, id_ in self.open:
            if id_:
                self.by_id[id_] += data
        tags = [tag for tag, _ in self.open]
        if "li" in tags:
            self.items[-1] += data
        if ("th" in tags or "td" in tags) and self.cells:
            self.cells[-1][-1] += data
        if tags and tags[-1] == "h3":
            self.sections[-1] += data


def parsed(page: str) -> _Text:
    parser = _Text()
    parser.feed(page)
    return parser


def _typography(text: str, where: str) -> None:
    """The report's typography in ``text``: no ASCII stand-ins, no Python leftovers, a
    value and its uncertainty rounded to the same decimal place."""
    assert "+-" not in text, f"{where}: '+-' in {text!r}"
    assert not re.search(r"\d ?um\b", text), f"{where}: 'um' in {text!r}"
    assert not re.search(r"\b(None|nan|inf)\b", text), f"{where}: a Python leftover in {text!r}"
    for value, uncertainty in re.findall(r"(-?\d+(?:\.\d+)?) ± (\d+(?:\.\d+)?)", text):
        decimals = [len(x.partition(".")[2]) for x in (value, uncertainty)]
        assert decimals[0] == decimals[1], f"{where}: {value} ± {uncertainty}"
    for radius in re.finditer(r"\br = [-\d.e+]+(?: (?:to|\.\.) [-\d.e+]+)?(.{0,16})", text):
        assert re.match(r" (µm|arbitrary units)", radius.group(1)), (
            f"{where}: a radius without a unit: {radius.group(0)!r}"
        )


@pytest.fixture(scope="module")
def beam_page(tmp_path_factory):
    """A regular two-line signal in µm with instrument metadata, as the bundled beam file."""
    folder = tmp_path_factory.mktemp("beam")
    rate = 1000.0
    t = np.arange(4000) / rate
    x = 40.0 * np.sin(2 * np.pi * 32.0 * t) + 10.0 * np.sin(2 * np.pi * 64.0 * t)
    x += np.random.default_rng(0).normal(0.0, 0.4, t.size)
    path = folder / "beam.csv"
    path.write_text("# instrument: vibrometer 7\ntime_s,displacement_um\n"
                    + "".join(f"{a:.4f},{b:.6f}\n" for a, b in zip(t, x)))  # fmt: skip
    series = read_series(path)
    analysis = analyse(series.values, series.sampling_rate, AnalysisConfig(max_dim=4))
    out = write_report(analysis, series, folder / "report")
    return series, analysis, (out / "report.html").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def henon_page(case, tmp_path_factory):
    series, analysis = case
    out = write_report(analysis, series, tmp_path_factory.mktemp("henon") / "report")
    return series, analysis, (out / "report.html").read_text(encoding="utf-8")


@pytest.mark.parametrize("which", ["beam_page", "henon_page"])
def test_every_number_on_the_page_reads_as_a_physicist_writes_it(which, request):
    page = request.getfixturevalue(which)[2]
    text = parsed(page)
    for part in ("verdict", "numbers"):
        _typography(text.by_id[part], part)
        # shares are never rounded onto the ends (99.96%, not 100.0%)
        assert not re.search(r"\b(100|0)\.0+%", text.by_id[part]), text.by_id[part]
    for heading in ("Reasons", "Warnings"):
        for item in text.under[heading]:
            _typography(item, heading)
            assert not re.match(r"(its|it|this|they)\b", item), f"{heading}: {item!r}"
    for name, value in (row for row in text.cells if len(row) == 2):
        assert value.strip(), f"the row {name!r} is empty"


def test_the_regular_page_has_the_numbers_the_issue_asked_for(beam_page):
    _, analysis, page = beam_page
    text = parsed(page)
    card = text.by_id["verdict"]
    rows = {name: value for name, value in (r for r in text.cells if len(r) == 2)}
    assert card.startswith("regular")
    assert re.search(r"\d+(\.\d+)?% of the power in 2 lines at 32, 64 Hz", card)
    if analysis.dimension.value is not None:
        assert re.search(r"r = [\d.]+ to [\d.]+ µm \(a factor", card)
    # the surrogate test was not needed, and the table says why in words
    assert rows["surrogate test"].startswith(
        "not run: not needed, because the spectrum consists of lines"
    )
    T = analysis.delay.samples
    assert rows["delay T"].startswith(f"{T} samples = {T:g} ms")
    assert rows["Theiler window"].endswith(" ms")
    assert rows["unit of the signal"] == "µm"
    assert rows["sampling rate"].startswith("1000 Hz")
    assert rows["spectral lines"].endswith("at 32, 64 Hz")
    assert "largest Lyapunov exponent λ1" in rows
    assert rows["instrument"] == "vibrometer 7"  # the file's metadata table
    assert rows["record kind"].startswith("flow (detected): ")
    # the evidence table never rounds a value onto an integer it is not (0.9996, not 1)
    (spectrum,) = [r for r in text.cells if len(r) == 5 and r[0] == "spectrum"]
    fraction = analysis.spectrum.line_fraction
    assert fraction < 1 and float(spectrum[3]) != 1.0
    assert float(spectrum[3]) == pytest.approx(fraction, abs=1e-3)
    assert 'id="metadata"' in page and 'id="time_zoom"' in page


def test_the_chaotic_page_gives_lambda1_and_the_surrogate_numbers(henon_page):
    _, analysis, page = henon_page
    text = parsed(page)
    rows = {name: value for name, value in (r for r in text.cells if len(r) == 2)}
    estimate = analysis.lyapunov
    assert rows["largest Lyapunov exponent λ1"].startswith(
        with_uncertainty(estimate.value, estimate.uncertainty, estimate.unit)
    )
    assert rows["surrogate test"].startswith("linear Gaussian null rejected")
    assert text.by_id["verdict"].startswith("chaotic")
    # every figure has a caption and is embedded, none is missing from its section
    assert text.text.count("(fig. 15") == 5


def test_the_time_zoom_shows_a_few_periods(beam_page):
    series, analysis, _ = beam_page
    ax = figures.time_zoom_panel(analysis, series).axes[0]
    t, z = ax.lines[0].get_xydata().T
    assert ax.get_xlabel() == "t [ms]"
    rising = np.count_nonzero((z[:-1] < 0) & (z[1:] >= 0))  # one upward crossing a period
    assert abs(rising - figures.ZOOM_PERIODS) <= 1
    assert t[-1] == pytest.approx(figures.ZOOM_PERIODS * 1000 / 32.0, rel=0.1)
