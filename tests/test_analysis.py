"""The whole pipeline on the reference signals of issue 3: the literature's correlation
dimensions with default settings, and a verdict that never calls linear noise chaotic."""

import json
import re

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse, minimum_samples
from chaosmeas.analysis.surrogates import phase_randomised
from chaosmeas.datasets import reference_systems as rs
from chaosmeas.errors import InputError

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def lorenz_x():
    return rs.lorenz(20000, dt=0.01)[:, 0]


@pytest.fixture(scope="module")
def henon_analysis():
    return analyse(rs.henon(10000)[:, 0])


@pytest.fixture(scope="module")
def lorenz_analysis(lorenz_x):
    return analyse(lorenz_x, sampling_rate=100.0)


def test_henon_d2_and_verdict(henon_analysis):
    a = henon_analysis
    assert a.delay.samples == 1
    assert a.dimension.value == pytest.approx(1.22, abs=0.05)  # Grassberger & Procaccia 1983
    assert a.dimension.saturated
    assert a.verdict.label == "chaotic", a.verdict.reasons
    assert a.surrogates is not None and a.surrogates.rejected


def test_lorenz_d2_and_verdict(lorenz_analysis):
    a = lorenz_analysis
    assert a.dimension.value == pytest.approx(2.05, abs=0.1)
    assert a.dimension.saturated
    assert a.verdict.label == "chaotic", a.verdict.reasons


def test_lorenz_with_five_percent_noise_is_still_chaotic(lorenz_x):
    a = analyse(rs.add_observational_noise(lorenz_x, 0.05, 1))
    assert a.verdict.label == "chaotic", a.verdict.reasons
    # the plateau lies above the noise: 5 % of std(x) in each coordinate of the max norm
    assert a.dimension.scaling_region[0] > 0.05 * np.std(lorenz_x)


@pytest.mark.parametrize("name", ["white", "ar1", "phase_randomised_lorenz"])
def test_linear_noise_is_never_chaotic(name, lorenz_x):
    x = {
        "white": lambda: rs.white_noise(10000, seed=1),
        "ar1": lambda: rs.ar1(10000, 0.95, seed=1),
        "phase_randomised_lorenz": lambda: phase_randomised(lorenz_x[:10000], 2),
    }[name]()
    a = analyse(x)
    assert a.verdict.label != "chaotic", a.verdict.reasons


def test_narrow_band_linear_noise_is_noise_not_undetermined():
    # a phase-randomised Rössler series: a sharp spectral peak on a pedestal makes the slopes
    # grow more slowly than white noise's, so the surrogate test has to say "noise"
    x = phase_randomised(rs.rossler(5000, dt=0.2)[:, 0], 3)
    a = analyse(x, config=AnalysisConfig(lyapunov=False))
    assert a.verdict.label == "noise", a.verdict.reasons
    assert a.dimension.value is None
    if a.dimension.growth_per_dimension < a.config.rules.noise_growth:
        assert a.surrogates is not None and not a.surrogates.rejected


def test_white_noise_is_called_noise_for_the_paper_s_reason():
    a = analyse(rs.white_noise(5000, seed=2))
    assert a.verdict.label == "noise"
    assert not a.dimension.saturated
    # C ~ r^m: the slope grows by nearly one per added dimension
    assert a.dimension.growth_per_dimension > 0.5


def test_cao_e2_is_computed_bounded_and_in_the_table_and_the_json(henon_analysis):
    from chaosmeas.analysis.pipeline import CAO_MAX_DIM, CAO_MAX_VECTORS

    a = analyse(rs.ar1(8000, 0.9, seed=4))
    e = a.embedding
    assert e is not None and e.n_vectors <= CAO_MAX_VECTORS and e.dimensions[-1] <= CAO_MAX_DIM
    assert e.e2_deviation < 0.1 and a.verdict.row("embedding").backs("noise", "weak")
    entry = json.loads(json.dumps(a.to_dict(), allow_nan=False))["embedding"]
    assert entry["computed"] and len(entry["E2"]) == len(entry["dimensions"])
    assert entry["e2_deviation"] == pytest.approx(e.e2_deviation)
    # Hénon's E2 is far from 1, which supports nothing (linear noise can depart as far)
    h = henon_analysis.verdict.row("embedding")
    assert h.value > 0.5 and h.supports == "none"
    # points that repeat have no neighbour at a positive distance: not computed
    cycle = analyse(np.tile([0.1, 0.7, -0.4], 2000), config=AnalysisConfig(lyapunov=False))
    assert cycle.verdict.period == 3 and cycle.embedding is None
    assert cycle.to_dict()["embedding"] == {"computed": False}


def test_noisy_limit_cycle_is_regular():
    a = analyse(rs.noisy_limit_cycle(10000, noise=0.05))
    assert a.verdict.label == "regular", a.verdict.reasons


def test_to_dict_is_the_json_contract(lorenz_analysis):
    d = json.loads(json.dumps(lorenz_analysis.to_dict(), allow_nan=False))
    assert d["verdict"] in ("regular", "chaotic", "noise", "undetermined")
    cd = d["correlation_dimension"]
    assert isinstance(cd["value"], float) and isinstance(cd["uncertainty"], float)
    assert isinstance(cd["embedding_dimension"], int) and isinstance(cd["saturated"], bool)
    lo, hi = cd["scaling_region"]
    assert 0 < lo < hi
    delay = d["delay"]
    assert isinstance(delay["samples"], int) and isinstance(delay["method"], str)
    assert delay["seconds"] == pytest.approx(delay["samples"] / 100.0)
    assert d["n_samples"] == 20000 and d["sampling_rate_hz"] == 100.0
    s = d["surrogates"]
    assert s["n"] == 19 and isinstance(s["statistic"], str)
    assert isinstance(s["rejected_linear_null"], bool)
    assert all(isinstance(r, str) for r in d["reasons"]) and d["reasons"]
    assert all(isinstance(w, str) for w in d["warnings"])
    assert set(d["timings_s"]) >= {"delay", "correlation", "dimension", "surrogates", "verdict"}


def test_to_dict_without_scaling_region_or_surrogates_has_nulls():
    a = analyse(rs.white_noise(3000, seed=3))
    d = json.loads(json.dumps(a.to_dict(), allow_nan=False))
    cd = d["correlation_dimension"]
    assert cd["value"] is None and cd["scaling_region"] is None and cd["saturated"] is False
    assert d["surrogates"]["rejected_linear_null"] is None and d["surrogates"]["n"] == 0
    assert d["delay"]["seconds"] is None and d["sampling_rate_hz"] is None


def test_progress_reports_every_stage_in_order():
    calls = []
    analyse(rs.henon(3000)[:, 0], progress=lambda stage, f: calls.append((stage, f)))
    stages = [s for s, _ in calls]
    # the exponent before the surrogates: it is evidence that decides whether they run
    order = ["delay", "correlation", "dimension", "lyapunov", "surrogates", "verdict"]
    assert [s for i, s in enumerate(stages) if i == 0 or stages[i - 1] != s] == order
    fractions = [f for _, f in calls]
    assert fractions == sorted(fractions) and 0.0 <= fractions[0] and fractions[-1] == 1.0


def test_unusable_input_is_refused_with_what_to_do():
    with pytest.raises(InputError, match="constant"):
        analyse(np.full(5000, 3.0))
    need = minimum_samples(10)
    with pytest.raises(InputError, match=f"at least {need}"):
        analyse(rs.henon(need - 1)[:, 0])
    x = rs.henon(3000)[:, 0]
    x[10] = np.nan
    with pytest.raises(InputError, match="NaN"):
        analyse(x)
    # a long delay raises the minimum: the message names the new one
    with pytest.raises(InputError, match="delay 50"):
        analyse(rs.henon(700)[:, 0], config=AnalysisConfig(delay=50))


def test_long_records_are_capped_for_the_pair_counts_and_say_so():
    x = rs.white_noise(6000, seed=4)
    a = analyse(x, config=AnalysisConfig(max_correlation_samples=3000))
    assert a.n_samples == 6000
    assert a.correlation.n_vectors <= 3000
    assert any("first 3000 of 6000" in w for w in a.warnings)


def _advised(message: str, option: str) -> int:
    return int(re.search(rf"{option} (\d+) \(the largest", message).group(1))


def test_short_record_advice_names_options_that_work():
    quick = dict(surrogates="never", lyapunov=False)
    x = rs.henon(700)[:, 0]
    with pytest.raises(InputError) as refused:
        analyse(x, config=AnalysisConfig(delay=50))
    m, t = _advised(str(refused.value), "--max-dim"), _advised(str(refused.value), "--delay")
    assert analyse(x, config=AnalysisConfig(delay=50, max_dim=m, **quick)).n_samples == 700
    assert analyse(x, config=AnalysisConfig(delay=t, **quick)).n_samples == 700
    # and they are the largest that fit
    for config in (AnalysisConfig(delay=50, max_dim=m + 1), AnalysisConfig(delay=t + 1)):
        with pytest.raises(InputError, match="the largest that fits"):
            analyse(x, config=config)
    # 200 samples: nothing fits; the shortest record named is accepted, one less is not
    with pytest.raises(InputError, match="no embedding fits") as refused:
        analyse(rs.henon(200)[:, 0])
    shortest = int(re.search(r"analysable is (\d+) samples", str(refused.value)).group(1))
    config = AnalysisConfig(max_dim=2, delay=1, **quick)
    assert analyse(rs.henon(shortest)[:, 0], config=config).n_samples == shortest
    with pytest.raises(InputError):
        analyse(rs.henon(shortest - 1)[:, 0], config=config)
    with pytest.raises(InputError, match="--max-dim"):
        analyse(x, config=AnalysisConfig(max_dim=1))


def test_cross_checks_beside_the_slope_fit_are_in_the_analysis_and_the_json(
    henon_analysis, lorenz_analysis
):
    # Takens-Theiler D2 and K2 on the slope fit's own sums and scaling region, and the RQA
    # of the standard recurrence window (issue 15): Henon D2 1.22 (Grassberger & Procaccia
    # 1983) within the ML estimate's error, K2 positive and about 0.33 per iteration
    import json

    takens, k2 = henon_analysis.takens, henon_analysis.entropy
    assert takens.scaling_region == henon_analysis.dimension.scaling_region
    assert abs(takens.value - 1.22) <= 2 * takens.uncertainty
    assert k2.unit == "1/sample" and 0.2 < k2.value < 0.6
    data = json.loads(json.dumps(henon_analysis.to_dict(), allow_nan=False))
    assert data["takens_theiler"]["value"] == pytest.approx(takens.value)
    assert data["k2_entropy"]["unit"] == "1/sample"
    rqa = data["recurrence"]
    assert rqa["computed"] and rqa["recurrence_rate"] == pytest.approx(0.05, abs=0.005)
    assert rqa["window_vectors"] == 1000
    # a flow sampled in time: K2 per second, Takens-Theiler near Lorenz's 2.05
    lorenz = lorenz_analysis
    assert lorenz.entropy.unit == "1/s"
    assert abs(lorenz.takens.value - 2.05) <= 2 * lorenz.takens.uncertainty
