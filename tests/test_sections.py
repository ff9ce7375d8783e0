"""The ``sections`` part of the labelled set (data_synthetic/sections/): Poincaré and event
sections of models A and B, read as map records, and the verdict of swept section points."""

from pathlib import Path

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse
from chaosmeas.analysis.kind import KIND_KEY, kind_from_metadata, repeating_period
from chaosmeas.datasets import sections, synth
from chaosmeas.io import read_series

DATA = Path(__file__).resolve().parents[1] / "data_synthetic" / "sections"
MANIFEST = DATA / "manifest.csv"

pytestmark = pytest.mark.skipif(not MANIFEST.exists(), reason="data_synthetic/sections/ absent")


@pytest.fixture(scope="module")
def manifest():
    return sections.read_manifest(MANIFEST)


@pytest.fixture(scope="module")
def analysed(manifest):
    """Each file as analyse-file reads it: the kind from its comment line."""
    out = {}
    for row in manifest:
        series = read_series(DATA / row["file"])
        kind = kind_from_metadata(series.metadata)
        config = AnalysisConfig(kind=kind, kind_source="file")
        out[row["file"]] = analyse(series.values, series.sampling_rate, config)
    return out


def test_every_generator_has_a_file_that_says_it_is_a_map(manifest):
    assert [r["file"] for r in manifest] == [sections.file_name(g) for g in sections.GENERATORS]
    for row in manifest:
        path = DATA / row["file"]
        assert path.read_text().splitlines()[0] == f"# {KIND_KEY}: map"
        series = read_series(path)
        assert series.values.size == int(row["n_points"]) == sections.N_POINTS
        assert kind_from_metadata(series.metadata) == "map"


def test_the_labels_are_earned_by_the_exponents_and_periods(manifest):
    labels = {r["file"]: r["label"] for r in manifest}
    assert labels[sections.file_name("model_b_D0.04")] == "chaotic"
    assert sum(label == "regular" for label in labels.values()) == len(labels) - 1
    for row in manifest:
        lam, err = float(row["lambda1"]), float(row["lambda1_error"])
        chaotic = row["period"] == "" and lam > 3 * err
        assert (row["label"] == "chaotic") == chaotic, row["file"]


def test_a_section_regenerates_from_its_generator(manifest):
    # model B's event section is quick to simulate: the first points, afresh
    name = "model_b_D0.05"
    values = sections.section_series(synth.generators()[name], 300)
    stored = read_series(DATA / sections.file_name(name)).values[:300]
    assert np.allclose(values, stored, rtol=0, atol=1e-9 * np.max(np.abs(stored)))
    assert repeating_period(values).p == 5


def test_section_verdicts_match_the_labels(manifest, analysed):
    print("\nsections: label \\ verdict")
    wrong = []
    for row in manifest:
        a = analysed[row["file"]]
        print(f"  {row['file']:32s} {row['label']:>8s} {a.verdict.label:>12s} p={a.verdict.period}")
        assert a.kind.kind == "map" and a.kind.source == "file"
        if a.verdict.label != row["label"]:
            wrong.append(row["file"])
    assert not wrong


def test_periodic_sections_report_their_period_and_curves_read_as_curves(manifest, analysed):
    expected = {"model_a_locked": 2, "model_b_D0.05": 5, "model_a_2.1625": 58}
    for name, p in expected.items():
        verdict = analysed[sections.file_name(name)].verdict
        assert verdict.period == p and verdict.row("period").backs("regular", "strong")
    torus = analysed[sections.file_name("model_a_torus")]
    assert torus.verdict.period is None
    assert abs(torus.dimension.value - 1.0) < 0.1
    assert "closed invariant curve" in torus.verdict.row("dimension").detail


def test_model_b_chaotic_section_is_chaotic_not_a_closed_orbit(analysed):
    # issue 18's first example: D2 near 1 beside a positive exponent and no line spectrum
    a = analysed[sections.file_name("model_b_D0.04")]
    assert a.verdict.label == "chaotic"
    assert a.lyapunov.value > 3 * a.lyapunov.uncertainty
    assert a.verdict.reasons[0].startswith("conflict:")
    d = a.to_dict()
    assert d["kind"]["kind"] == "map" and d["period"] is None
    rows = {e["name"]: e for e in d["evidence"]}
    assert rows["lyapunov"]["supports"] == "chaotic" and rows["spectrum"]["supports"] == "none"


def test_section_verdicts_of_a_sweep():
    def logistic(r, n=1500):
        x, out = 0.3, np.empty(n)
        for i in range(1000 + n):
            x = r * x * (1 - x)
            if i >= 1000:
                out[i - 1000] = x
        return out

    table = sections.section_verdicts(
        {2.8: logistic(2.8), 3.2: logistic(3.2), 3.9: logistic(3.9), 3.95: logistic(3.95)[:50]}
    )
    by = {v.parameter: v for v in table}
    assert by[2.8].label == "regular" and by[2.8].period == 1  # a fixed point
    assert by[3.2].label == "regular" and by[3.2].period == 2 and by[3.2].d2 == 0.0
    assert by[3.9].label == "chaotic" and by[3.9].lambda1 > 0
    assert by[3.95].label == "undetermined" and by[3.95].reason.startswith("not analysed")
