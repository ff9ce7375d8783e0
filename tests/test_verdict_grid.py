"""A grid of records with known dynamics through the whole pipeline, each with the verdict
it must get (issue 18): flows, maps and their noisy variants, and the noise controls.
The sections of the simulator are in test_sections.py."""

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse
from chaosmeas.datasets import reference_systems as rs

N = 3000
GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0


def logistic(r: float, n: int = N) -> np.ndarray:
    x, out = 0.3, np.empty(n)
    for i in range(2000 + n):
        x = r * x * (1.0 - x)
        if i >= 2000:
            out[i - 2000] = x
    return out


def noisy(x: np.ndarray, level: float, seed: int = 0) -> np.ndarray:
    return x + level * np.std(x) * np.random.default_rng(seed).standard_normal(x.size)


def _cases() -> dict:
    n = np.arange(N)
    sine = np.sin(2 * np.pi * n / 50.3)
    torus = sine + 0.6 * np.sin(2 * np.pi * n * GOLDEN * 3.1 / 50.3)
    lorenz, rossler = rs.lorenz(N)[:, 0], rs.rossler(N)[:, 0]
    henon = rs.henon(N)[:, 0]
    return {
        # name: (series, expected verdict, expected kind, expected period)
        "limit cycle": (sine, "regular", "flow", None),
        "limit cycle 5% noise": (noisy(sine, 0.05), "regular", "flow", None),
        "torus": (torus, "regular", "flow", None),
        "torus 5% noise": (noisy(torus, 0.05), "regular", "flow", None),
        "lorenz": (lorenz, "chaotic", "flow", None),
        "lorenz 1% noise": (noisy(lorenz, 0.01), "chaotic", "flow", None),
        "rossler": (rossler, "chaotic", "flow", None),
        "logistic p2": (logistic(3.2), "regular", "map", 2),
        "logistic p3 1e-4 noise": (noisy(logistic(3.835), 1e-4), "regular", "map", 3),
        "logistic p4": (logistic(3.5), "regular", "map", 4),
        "logistic p8": (logistic(3.56), "regular", "map", 8),
        "period 2, 1e-6 noise": (noisy(np.tile([0.2, 0.8], N // 2), 1e-6), "regular", "map", 2),
        "period 2, noise-free": (np.tile([0.2, 0.8], N // 2), "regular", "map", 2),
        "invariant curve": (np.cos(2 * np.pi * GOLDEN * n), "regular", "map", None),
        "logistic chaos": (logistic(3.9), "chaotic", "map", None),
        "henon": (henon, "chaotic", "map", None),
        "henon 1% noise": (noisy(henon, 0.01), "chaotic", "map", None),
        "white noise": (rs.white_noise(N, seed=1), "noise", None, None),
        "AR(1) 0.9": (rs.ar1(N, 0.9, seed=2), "noise", None, None),
        "1/f noise": (rs.pink_noise(N, seed=3), "noise", None, None),
    }


CASES = _cases()


@pytest.fixture(scope="module")
def results():
    return {name: analyse(x, None, AnalysisConfig()) for name, (x, *_) in CASES.items()}


def test_the_grid_gets_its_verdicts(results):
    wrong = []
    for name, (_, label, kind, period) in CASES.items():
        a = results[name]
        print(f"{name:24s} {a.kind.kind:5s} {a.verdict.label:12s} p={a.verdict.period}")
        if a.verdict.label != label:
            wrong.append((name, label, a.verdict.label, a.verdict.reasons[0]))
        if kind is not None and a.kind.kind != kind:
            wrong.append((name, kind, a.kind.kind, a.kind.reason))
        if a.verdict.period != period:
            wrong.append((name, period, a.verdict.period, "period"))
    assert not wrong


def test_noise_controls_are_never_chaotic_and_no_periodic_map_is_noise(results):
    for name, (_, label, _, period) in CASES.items():
        if label == "noise":
            assert results[name].verdict.label != "chaotic", name
        if period is not None:
            v = results[name].verdict
            assert v.label == "regular" and f"period {period}" in v.reasons[0], name


def test_the_analysis_json_carries_the_evidence_table_and_the_kind(results):
    d = results["henon"].to_dict()
    assert d["kind"]["kind"] == "map" and d["kind"]["source"] == "detected"
    names = [e["name"] for e in d["evidence"]]
    assert names[:2] == ["slopes", "dimension"] and "lyapunov" in names
    for row in d["evidence"]:
        assert set(row) == {"name", "supports", "strength", "value", "detail"}
    assert d["period"] is None
    assert results["logistic p2"].to_dict()["period"] == 2


def test_a_given_kind_overrides_detection():
    x = CASES["henon"][0]
    a = analyse(x, None, AnalysisConfig(kind="flow"))
    assert a.kind.kind == "flow" and a.kind.source == "given"
    # read as a flow, D2 = 1.2 is still no integer: the verdict does not hinge on the kind
    assert a.verdict.label == "chaotic"
