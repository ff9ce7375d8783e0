"""The verdict's order of evidence on hand-made stage results, and the line-spectrum
evidence on signals whose spectra are known."""

import numpy as np
import pytest

from chaosmeas.analysis.dimension import DimensionEstimate
from chaosmeas.analysis.spectrum import Spectrum, power_spectrum
from chaosmeas.analysis.surrogates import SurrogateTest
from chaosmeas.analysis.verdict import Verdict, decide, needs_surrogates
from chaosmeas.datasets import reference_systems as rs

M = np.arange(1, 11)


def _plateau(value, uncertainty=0.05, region=(0.01, 0.5)) -> DimensionEstimate:
    by_dim = np.minimum(M, value)
    return DimensionEstimate(
        value=value, uncertainty=uncertainty, embedding_dimension=int(np.ceil(value)),
        scaling_region=region, saturated=True, dimensions=M, log_r=np.zeros(0),
        local_slopes=np.zeros((10, 0)), by_dimension=by_dim,
        by_dimension_uncertainty=np.zeros(10), growth_per_dimension=0.0, warnings=(),
    )  # fmt: skip


def _no_plateau(growth) -> DimensionEstimate:
    by_dim = 0.5 + growth * (M - 1)
    return DimensionEstimate(
        value=None, uncertainty=None, embedding_dimension=None, scaling_region=None,
        saturated=False, dimensions=M, log_r=np.zeros(0), local_slopes=np.zeros((10, 0)),
        by_dimension=by_dim, by_dimension_uncertainty=np.zeros(10),
        growth_per_dimension=growth, warnings=(),
    )  # fmt: skip


def _surrogates(rejected: bool, rank: int | None = None, n_samples=10000) -> SurrogateTest:
    values = np.linspace(0.8, 1.0, 19)
    rank = (1 if rejected else 10) if rank is None else rank
    return SurrogateTest(
        n=19, statistic="prediction_error", value=0.05 if rejected else 0.9,
        surrogate_values=values, rejected=rejected, significance=1 - rank / 20,
        rank=rank, p_value=rank / 20, alpha=0.05, alternative="less", kind="iaaft",
        n_samples_used=n_samples,
    )  # fmt: skip


def _spectrum(line_fraction: float) -> Spectrum:
    return Spectrum(
        frequencies=np.zeros(1), power=np.zeros(1), line_frequencies=np.array([0.1]),
        line_contrasts=np.array([1e4]), line_fraction=line_fraction, flatness=0.01,
        is_line_spectrum=line_fraction >= 0.95, threshold=0.95, resolution=1e-3,
    )  # fmt: skip


BROADBAND = _spectrum(0.0)
LINES = _spectrum(0.99)


def test_slopes_growing_with_m_mean_noise():
    v = decide(_no_plateau(0.8), None, BROADBAND, 10000)
    assert v.label == "noise"
    assert "0.80 per dimension" in v.reasons[0]


def test_no_plateau_without_noise_like_growth_is_undetermined():
    assert decide(_no_plateau(0.2), None, BROADBAND, 10000).label == "undetermined"


def test_chaos_needs_a_non_integer_plateau_and_the_rejected_linear_null():
    assert decide(_plateau(1.22), _surrogates(True), BROADBAND, 10000).label == "chaotic"
    # the same plateau that linear noise could fake: not chaos
    assert decide(_plateau(1.22), _surrogates(False), BROADBAND, 10000).label != "chaotic"
    assert decide(_plateau(1.22), None, BROADBAND, 10000).label == "undetermined"


def test_two_dimensional_chaos_is_not_mistaken_for_a_torus():
    # Lorenz: D2 = 2.05, broadband: chaos despite the near-integer dimension
    v = decide(_plateau(2.05), _surrogates(True), BROADBAND, 20000)
    assert v.label == "chaotic"
    assert any("no torus" in r for r in v.reasons)


def test_regular_from_a_line_spectrum_or_a_one_dimensional_plateau():
    assert decide(_plateau(2.02), _surrogates(True), LINES, 10000).label == "regular"
    assert decide(_plateau(1.05), _surrogates(True), BROADBAND, 10000).label == "regular"
    # D2 = 1.3 +- 0.05 is not 1: no closed orbit
    assert decide(_plateau(1.3), _surrogates(True), BROADBAND, 10000).label == "chaotic"


def test_no_guess_when_the_evidence_is_too_thin():
    # too short a record
    assert decide(_plateau(1.22), _surrogates(True), BROADBAND, 500).label == "undetermined"
    # a dimension beyond the Eckmann-Ruelle bound 2 log10(2000) = 6.6
    v = decide(_plateau(7.0), _surrogates(True), BROADBAND, 2000)
    assert v.label == "undetermined" and any("Eckmann-Ruelle" in r for r in v.reasons)


def test_a_narrow_region_weakens_d2_but_not_the_evidence_for_chaos():
    # issue 3: a region over less than a factor 4 in r is a warning; the plateau and the
    # rejected linear null still decide, the reasons say D2 is poorly constrained
    narrow = _plateau(1.22, region=(0.1, 0.3))
    v = decide(narrow, _surrogates(True), BROADBAND, 10000)
    assert v.label == "chaotic"
    assert any("factor 3.0" in r and "poorly constrained" in r for r in v.reasons)
    assert decide(narrow, _surrogates(False), BROADBAND, 10000).label != "chaotic"


def test_slowly_growing_slopes_are_noise_only_if_linear_surrogates_predict_as_well():
    slow = _no_plateau(0.45)  # narrow-band linear noise: growing, but slower than white
    v = decide(slow, _surrogates(False, rank=10), BROADBAND, 10000)
    assert v.label == "noise"
    assert any("0.45 per dimension" in r for r in v.reasons)
    assert any("no more predictable" in r for r in v.reasons)
    # the surrogates reject: nonlinear structure but no attractor, no guess
    assert decide(slow, _surrogates(True), BROADBAND, 10000).label == "undetermined"
    # not even marginal evidence is needed against the null: p = 0.10 is not enough
    assert decide(slow, _surrogates(False, rank=2), BROADBAND, 10000).label == "undetermined"
    # too short a test record to trust a non-rejection
    short = _surrogates(False, rank=10, n_samples=1500)
    assert decide(slow, short, BROADBAND, 10000).label == "undetermined"
    # slopes that have stopped growing are no evidence for noise
    assert decide(_no_plateau(0.05), _surrogates(False), BROADBAND, 10000).label != "noise"
    # lines win: a noisy periodic signal without a plateau is regular
    assert decide(slow, _surrogates(False), LINES, 10000).label == "regular"


def test_a_plateau_that_linear_surrogates_explain_is_conflicting_evidence():
    v = decide(_plateau(1.6), _surrogates(False, rank=15), BROADBAND, 10000)
    assert v.label == "undetermined"
    assert any("conflicts" in r for r in v.reasons)


def test_surrogates_are_run_only_where_they_can_change_the_verdict():
    assert needs_surrogates(_plateau(1.22), BROADBAND)
    assert needs_surrogates(_no_plateau(0.45), BROADBAND)
    assert not needs_surrogates(_plateau(1.22), LINES)
    assert not needs_surrogates(_no_plateau(0.8), BROADBAND)  # noise by the slopes alone
    assert not needs_surrogates(_no_plateau(0.05), BROADBAND)


def test_reasons_are_sentences_with_the_numbers():
    v = decide(_plateau(1.22, 0.04), _surrogates(True), BROADBAND, 10000)
    text = " ".join(v.reasons)
    assert "D2 = 1.22 +- 0.04" in text and "95%" in text and "rank 1" in text


def test_verdict_labels_are_checked():
    with pytest.raises(ValueError):
        Verdict("maybe", ())


# --- spectrum.py ---------------------------------------------------------------------


def test_periodic_and_quasi_periodic_signals_have_line_spectra():
    n, rate = 10000, 1000.0
    t = np.arange(n) / rate
    torus = np.sin(2 * np.pi * 50.0 * t) + 0.7 * np.sin(2 * np.pi * 50.0 * np.sqrt(2) * t)
    noisy_torus = rs.add_observational_noise(torus, 0.1, 0)
    s = power_spectrum(noisy_torus, rate)
    assert s.is_line_spectrum and s.line_fraction > 0.95
    # both incommensurate frequencies found, within the resolution, strongest first
    assert s.line_frequencies[0] == pytest.approx(50.0, abs=s.resolution)
    assert np.min(np.abs(s.line_frequencies - 50.0 * np.sqrt(2))) <= s.resolution
    assert power_spectrum(rs.noisy_limit_cycle(10000), None).is_line_spectrum


@pytest.mark.parametrize("name", ["white", "ar1", "lorenz", "henon"])
def test_noise_and_broadband_chaos_have_no_lines(name):
    x = {
        "white": lambda: rs.white_noise(10000),
        "ar1": lambda: rs.ar1(10000),
        "lorenz": lambda: rs.lorenz(10000)[:, 0],
        "henon": lambda: rs.henon(10000)[:, 0],
    }[name]()
    s = power_spectrum(x)
    assert not s.is_line_spectrum and s.line_fraction < 0.1


def test_spectral_flatness_orders_white_noise_above_lines():
    white = power_spectrum(rs.white_noise(8192, seed=4))
    sine = power_spectrum(np.sin(0.3 * np.arange(8192)))
    # Welch averages ~7 periodograms: the geometric/arithmetic mean ratio of a flat
    # spectrum estimated so is ~0.93 (chi-square with 14 degrees of freedom)
    assert white.flatness > 0.85
    assert sine.flatness < 1e-3
