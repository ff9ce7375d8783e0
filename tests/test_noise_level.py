"""The noise level from the two-region picture of the local slopes (issue 12, item 6):
below it the slopes grow with m, above it they saturate."""

import dataclasses

import numpy as np
import pytest
from scipy.special import erf

from chaosmeas.analysis import AnalysisConfig, analyse
from chaosmeas.analysis.correlation import CorrelationSum
from chaosmeas.analysis.dimension import (
    CONFIRM_FACTOR,
    HALF_GROWTH_U,
    correlation_dimension,
    noise_level,
)
from chaosmeas.datasets import reference_systems as rs

QUICK = AnalysisConfig(surrogates="never", lyapunov=False)


@pytest.fixture(scope="module")
def lorenz():
    return rs.lorenz(20000, seed=3)[:, 0]


def _noisy(x: np.ndarray, percent: float, seed: int) -> tuple[np.ndarray, float]:
    sigma = percent / 100 * x.std()
    return x + np.random.default_rng(seed).normal(0.0, sigma, x.size), sigma


def _check_estimate(a, sigma: float, clean_std: float, percent: float) -> None:
    noise = a.to_dict()["noise_level"]
    assert noise["sigma"] is not None, noise
    assert noise["sigma"] == pytest.approx(a.noise_level)
    assert 1 / 1.5 <= noise["sigma"] / sigma <= 1.5, noise
    # the percentage is of the noisy record's std
    assert 1 / 1.5 <= noise["percent_of_std"] / (percent * clean_std / a.signal_std) <= 1.5
    assert 0 < noise["uncertainty"] < noise["sigma"]
    assert not noise["below_resolved"]


@pytest.mark.parametrize("percent", [1, 2, 5, 10])
def test_gaussian_noise_level_of_lorenz_within_a_factor_1_5(lorenz, percent):
    # N = 2*10^4 at the pipeline's delay (18 samples); the radii reach a factor
    # noise_radii_factor below the neighbour scale in m = 10, which 1-2 % noise puts at
    # ~2-2.4 sigma, just above the crossover r ~ 2 sigma
    x, sigma = _noisy(lorenz, percent, percent)
    _check_estimate(analyse(x, config=QUICK), sigma, lorenz.std(), percent)


def test_clean_signal_says_below_the_smallest_radius_resolved(lorenz):
    a = analyse(lorenz, config=QUICK)
    noise = a.to_dict()["noise_level"]
    assert a.noise_level is None
    assert noise["below_resolved"] and noise["resolved_radius"] > 0
    # and the bound is informative: below the crossover that 1 % noise would put there
    assert noise["resolved_radius"] < 2 * HALF_GROWTH_U * 0.01 * lorenz.std()


@pytest.mark.slow
@pytest.mark.parametrize("percent", [1, 10])
def test_gaussian_noise_level_of_henon_within_a_factor_1_5(percent):
    henon = rs.henon(20000, seed=1)[:, 0]
    x, sigma = _noisy(henon, percent, 100 + percent)
    _check_estimate(analyse(x, config=QUICK), sigma, henon.std(), percent)


# ---- the estimator on correlation sums of a known noise model -----------------------

N_PAIRS = 10**15
RADII = np.geomspace(2e-3, 1.0, 160)


def _model(sigma: float, d2: float = 2.1, m_max: int = 10) -> CorrelationSum:
    """C_m(r) = r^min(m, D2) erf(r / 2 sigma)^max(m - D2, 0): an attractor of dimension
    D2 under Gaussian noise of std sigma per coordinate, max norm; each dimension beyond
    D2 adds the noise's factor P(|dx| < r), so the slope grows by d ln erf(u) / d ln u."""
    log_r = np.log(RADII)
    u = RADII / (2.0 * sigma)
    rows = [min(m, d2) * log_r + max(m - d2, 0.0) * np.log(erf(u)) for m in range(1, m_max + 1)]
    counts = np.rint(N_PAIRS * np.exp(np.minimum(np.array(rows), 0.0))).astype(np.int64)
    return CorrelationSum(
        radii=RADII, dimensions=np.arange(1, m_max + 1), counts=counts, n_pairs=N_PAIRS,
        n_vectors=10**8, delay=1, theiler=0, norm="max", n_reference=None,
        subsample_radius=None,
    )  # fmt: skip


@pytest.mark.parametrize("sigma", [0.005, 0.02])
def test_half_growth_crossover_gives_sigma_of_the_erf_model(sigma):
    cs = _model(sigma)
    est = correlation_dimension(cs)
    assert est.value == pytest.approx(2.1, abs=0.05)
    noise = noise_level(est, cs)
    assert noise.sigma == pytest.approx(sigma, rel=0.05)
    assert noise.crossover == pytest.approx(2 * HALF_GROWTH_U * sigma, rel=0.05)


def test_without_saturation_the_rows_start_above_the_attractor_dimension():
    # rows m = 1..4 would mix in the attractor's own growth (slope m for m < D2) and put
    # the crossover too high; from m above the top slope + 1 the noise alone grows
    sigma = 0.01
    cs = _model(sigma)
    est = dataclasses.replace(correlation_dimension(cs), embedding_dimension=None)
    noise = noise_level(est, cs)
    assert noise.sigma == pytest.approx(sigma, rel=0.05)


def test_a_crossover_too_close_to_the_smallest_radius_is_not_claimed():
    # noise whose crossover sits between the smallest usable radius and CONFIRM_FACTOR
    # above it cannot be told from a scatter excursion: reported as unresolved, with a
    # bound that lies above the crossover
    sigma = 0.01
    cs = _model(sigma)
    r_c = 2 * HALF_GROWTH_U * sigma
    keep = RADII >= r_c / 1.15 / np.exp(3 * np.log(RADII[1] / RADII[0]))  # window centre
    cut = dataclasses.replace(cs, radii=RADII[keep], counts=cs.counts[:, keep])
    noise = noise_level(correlation_dimension(cut), cut)
    assert noise.sigma is None
    assert noise.resolved > r_c
    assert noise.resolved == pytest.approx(CONFIRM_FACTOR * r_c / 1.15, rel=0.05)
