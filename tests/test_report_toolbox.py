"""chaosmeas.analysis.figures, issue 15: the embedding-dimension panel (Cao's E1/E2 and the
FNN fraction against m) draws what the analysis carries and computes nothing; the
recurrence panel draws a stated window at a stated radius."""

from __future__ import annotations

import dataclasses
import types

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse, figures
from chaosmeas.analysis.embedding_dimension import cao, false_nearest_neighbours
from chaosmeas.analysis.format import number
from chaosmeas.analysis.recurrence import STANDARD_RATE, STANDARD_WINDOW, recurrence_radius
from chaosmeas.analysis.report import write_report
from chaosmeas.datasets.reference_systems import henon
from chaosmeas.io import Series

RATE = 1000.0


@pytest.fixture(scope="module")
def case():
    """A 2000-sample Hénon record in µm at 1 kHz through the real pipeline, and Cao's and
    Kennel's results on it as the pipeline's ``embedding`` would carry them."""
    series = Series(henon(2000, seed=3)[:, 0], RATE, "um")
    analysis = analyse(series.values, series.sampling_rate, AnalysisConfig(max_dim=6))
    e = cao(series.values, max_dim=6, delay=1)
    fnn = false_nearest_neighbours(series.values, max_dim=6, delay=1)
    embedding = types.SimpleNamespace(
        m=e.dimensions, e1=e.E1, e2=e.E2, fnn=fnn.fraction,
        embedding_dimension=e.embedding_dimension,
    )  # fmt: skip
    return series, analysis, embedding


def with_embedding(analysis, embedding):
    """The analysis with ``embedding`` in place of the pipeline's own Cao result."""
    return dataclasses.replace(analysis, embedding=embedding)


def by_label(ax, start: str):
    (line,) = [line for line in ax.lines if str(line.get_label()).startswith(start)]
    return line


def test_embedding_panel_draws_e1_e2_and_fnn_against_m(case):
    series, analysis, embedding = case
    ax = figures.embedding_dimension_panel(with_embedding(analysis, embedding), series).axes[0]
    np.testing.assert_array_equal(by_label(ax, "Cao E1").get_xdata(), embedding.m)
    np.testing.assert_array_equal(by_label(ax, "Cao E1").get_ydata(), embedding.e1)
    np.testing.assert_array_equal(by_label(ax, "Cao E2").get_ydata(), embedding.e2)
    np.testing.assert_array_equal(by_label(ax, "false nearest").get_ydata(), embedding.fnn)
    assert by_label(ax, "embedding m").get_xdata()[0] == embedding.embedding_dimension == 2
    assert ax.get_xlabel() == "embedding dimension m"
    assert ax.get_ylabel() == "E1, E2, FNN fraction (dimensionless)"
    # Hénon is deterministic: E2 strays from 1, and the title says by how much
    deviation = float(np.max(np.abs(1.0 - embedding.e2)))
    assert deviation > 0.3
    assert ax.get_title().startswith(f"max |1 - E2| = {deviation:.2f}")


def test_embedding_panel_takes_a_false_neighbours_result_and_needs_no_fnn(case):
    series, analysis, embedding = case
    fnn = false_nearest_neighbours(series.values, max_dim=4, delay=1)  # m = 1..4 of 1..6
    given = types.SimpleNamespace(m=embedding.m, e1=embedding.e1, e2=embedding.e2, fnn=fnn)
    ax = figures.embedding_dimension_panel(with_embedding(analysis, given), series).axes[0]
    y = by_label(ax, "false nearest").get_ydata()
    np.testing.assert_array_equal(y[: fnn.fraction.size], fnn.fraction)
    assert np.isnan(y[fnn.fraction.size :]).all()  # not computed there: not drawn
    bare = types.SimpleNamespace(m=embedding.m, e1=embedding.e1, e2=embedding.e2)
    ax = figures.embedding_dimension_panel(with_embedding(analysis, bare), series).axes[0]
    assert [str(line.get_label()) for line in ax.lines if "false" in str(line.get_label())] == []


def test_embedding_panel_takes_a_cao_result_as_it_is(case):
    series, analysis, _ = case
    result = cao(series.values, max_dim=6, delay=1)  # dimensions, E1, E2
    ax = figures.embedding_dimension_panel(with_embedding(analysis, result), series).axes[0]
    np.testing.assert_array_equal(by_label(ax, "Cao E1").get_xdata(), result.dimensions)
    np.testing.assert_array_equal(by_label(ax, "Cao E2").get_ydata(), result.E2)
    assert by_label(ax, "embedding m").get_xdata()[0] == result.embedding_dimension


def test_no_embedding_no_panel_and_the_report_shows_it_when_there(case, tmp_path):
    series, analysis, _ = case
    assert figures.embedding_dimension_panel(with_embedding(analysis, None), series) is None
    # the pipeline carries Cao's result itself (Analysis.embedding): the report shows it
    assert analysis.embedding is not None
    out = write_report(analysis, series, tmp_path / "r")
    html = (out / "report.html").read_text()
    assert (out / "embedding_dimension.png").is_file() and (out / "recurrence.png").is_file()
    # beside the slopes against m: right after the dimension-against-m panel
    names = [p.name for p in figures.PANELS]
    assert names.index("embedding_dimension.png") == names.index("dimension_vs_m.png") + 1
    assert html.index('id="dimension_vs_m"') < html.index('id="embedding_dimension"')


def test_recurrence_panel_states_radius_and_window(case):
    series, analysis, _ = case
    ax = figures.recurrence_panel(analysis, series).axes[0]
    m = analysis.dimension.embedding_dimension or 3
    T = analysis.delay.samples
    n_vectors = len(series) - (m - 1) * T
    shown = STANDARD_WINDOW
    window = series.values[: shown + (m - 1) * T]
    radius, _ = recurrence_radius(window, STANDARD_RATE, m, T)
    # the picture is the one whose RQA the analysis (and its JSON) gives: same radius
    assert analysis.recurrence.radius == pytest.approx(radius, rel=1e-12)
    title = ax.get_title()
    assert f"ε = {number(radius)} µm (5.0% recurrence rate), m = {m}, T = {T}" in title
    assert f"window: the first {shown} of {n_vectors} delay vectors (0-1 s)" in title
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("t_i [s]", "t_j [s]")
    (image,) = ax.images
    pixels = np.asarray(image.get_array())
    assert pixels.shape == (shown, shown)
    np.testing.assert_array_equal(pixels, pixels.T)
    assert np.all(np.diag(pixels) == 1.0)
    off = pixels[~np.eye(shown, dtype=bool)]
    assert off.mean() == pytest.approx(STANDARD_RATE, abs=0.005)


def test_recurrence_panel_of_a_short_record_shows_it_all_in_samples(case):
    _, analysis, _ = case
    series = Series(henon(300, seed=4)[:, 0])  # no rate, no unit
    ax = figures.recurrence_panel(analysis, series).axes[0]
    m = analysis.dimension.embedding_dimension or 3
    n_vectors = 300 - (m - 1) * analysis.delay.samples
    assert f"the first {n_vectors} of {n_vectors} delay vectors" in ax.get_title()
    assert "arbitrary units" in ax.get_title()
    assert ax.get_xlabel() == "vector index i [samples]"
    assert figures.recurrence_panel(analysis, Series(np.arange(5.0))) is None
