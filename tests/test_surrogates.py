"""Surrogates keep what the null hypothesis fixes (values, periodogram) and the rank test
rejects it for deterministic chaos but only at the nominal rate for linear noise."""

import numpy as np
import pytest

from chaosmeas.analysis import surrogates as su
from chaosmeas.datasets import reference_systems as rs
from chaosmeas.errors import InputError


def _periodogram(x):
    return np.abs(np.fft.rfft(x)) ** 2


def _spectral_mismatch(x, s):
    p, q = _periodogram(x), _periodogram(s)
    return np.sum(np.abs(p - q)) / np.sum(p)


@pytest.fixture(scope="module")
def lorenz_x():
    return rs.lorenz(8192)[:, 0]


def test_phase_randomised_keeps_the_periodogram_and_gaussianises(lorenz_x):
    skewed = np.exp(rs.ar1(8192, 0.9, seed=1) / 2)
    for x in (lorenz_x, skewed):
        s = su.phase_randomised(x, 4)
        np.testing.assert_allclose(_periodogram(s), _periodogram(x), rtol=1e-8, atol=1e-8)
    # random phases make a linear Gaussian process: the skewness of exp(AR) is gone
    skew = lambda v: np.mean((v - v.mean()) ** 3) / np.std(v) ** 3  # noqa: E731
    assert skew(skewed) > 1.0
    assert abs(skew(su.phase_randomised(skewed, 4))) < 0.3


@pytest.mark.parametrize("kind", ["lorenz", "cubic"])
def test_iaaft_keeps_the_values_exactly_and_the_spectrum_closely(kind, lorenz_x):
    # the Lorenz x distribution is bimodal; the cubic is the null hypothesis itself: a
    # linear Gaussian process seen through a static monotonic nonlinearity
    a = rs.ar1(8192, 0.9, seed=1) / np.sqrt(1 / (1 - 0.81))
    x = lorenz_x if kind == "lorenz" else a + 0.3 * a**3
    s = su.iaaft(x, 11)
    np.testing.assert_array_equal(np.sort(s), np.sort(x))
    assert _spectral_mismatch(x, s) < 0.02
    # and it is a new series, not the data reordered back into place
    assert np.corrcoef(x, s)[0, 1] < 0.5


def test_argsort_rows_is_a_stable_argsort_with_ties_signs_and_zeros():
    rng = np.random.default_rng(5)
    values = rng.normal(size=(4, 1000)) * 10.0 ** rng.integers(-300, 300, size=(4, 1000))
    values[0, ::7] = 0.0
    values[0, 3::7] = -0.0  # -0.0 and 0.0 tie
    values[1, ::3] = 1.5  # repeated values keep column order
    values[2] = -np.abs(values[2])
    np.testing.assert_array_equal(su.argsort_rows(values), np.argsort(values, 1, kind="stable"))


def test_iaaft_surrogates_are_distinct_permutations_that_stop_at_the_target(lorenz_x):
    x = lorenz_x[:4096]
    batch = su.iaaft_surrogates(x, 5, 3, target=su.IAAFT_TARGET)
    assert batch.shape == (5, x.size)
    for s in batch:
        np.testing.assert_array_equal(np.sort(s), np.sort(x))
        assert _spectral_mismatch(x, s) < 0.05
    # independent shuffles give independent surrogates
    assert np.max(np.abs(np.corrcoef(batch)[np.triu_indices(5, 1)])) < 0.5
    # stopping at the target gives up spectral accuracy against the fixed point
    full = su.iaaft_surrogates(x, 5, 3)
    loose = np.mean([_spectral_mismatch(x, s) for s in batch])
    tight = np.mean([_spectral_mismatch(x, s) for s in full])
    assert tight <= loose


def test_prediction_error_equals_a_brute_force_locally_constant_predictor():
    x = rs.ar1(600, 0.9, seed=4)
    m, delay, k, w = 3, 2, 4, 5
    err = su.prediction_error(x, m, delay, neighbours=k, theiler=w, n_reference=None)
    vectors = np.stack([x[i * delay : x.size - (m - 1 - i) * delay] for i in range(m)], 1)
    n_vec = vectors.shape[0] - delay
    future = x[(m - 1) * delay + delay :][:n_vec]
    errors = []
    for i in range(n_vec):
        d = np.max(np.abs(vectors[:n_vec] - vectors[i]), axis=1)
        d[max(0, i - w) : i + w + 1] = np.inf
        nearest = np.argsort(d, kind="stable")[:k]
        errors.append(future[i] - future[nearest].mean())
    assert err == pytest.approx(np.sqrt(np.mean(np.square(errors))) / x.std(), rel=1e-12)


def test_match_ends_joins_the_record_smoothly_at_a_fast_fft_length(lorenz_x):
    x = lorenz_x[:7000]
    cut = su.match_ends(x)
    y = x[cut]
    assert y.size >= 0.8 * x.size
    assert su._is_fast_length(y.size)

    def jump(v):
        return (v[-1] - v[0]) ** 2 / np.var(v) + (np.diff(v)[-1] - np.diff(v)[0]) ** 2 / np.var(
            np.diff(v)
        )

    assert jump(y) < jump(x)
    assert jump(y) < 0.01


def test_prediction_error_of_white_noise_matches_the_locally_constant_theory():
    # the prediction is the mean of k independent unit-variance samples:
    # E[(x - mean_k)^2] = 1 + 1/k, so the normalised error is sqrt(1 + 1/k)
    x = rs.white_noise(20000, seed=3)
    for k in (1, 5):
        err = su.prediction_error(x, 2, 1, neighbours=k, n_reference=4000)
        assert err == pytest.approx(np.sqrt(1 + 1 / k), rel=0.04)


def test_prediction_error_is_small_for_a_deterministic_map():
    x = rs.henon(5000)[:, 0]
    assert su.prediction_error(x, 2, 1) < 0.05


def test_time_reversal_asymmetry_separates_an_irreversible_map_from_linear_noise():
    n = 20000
    noise = su.time_reversal_asymmetry(rs.ar1(n, 0.9, seed=2))
    henon = su.time_reversal_asymmetry(rs.henon(n)[:, 0])
    # the skewness of increments of a Gaussian series has standard error ~ sqrt(15/N)
    assert abs(noise) < 4 * np.sqrt(15 / n)
    assert abs(henon) > 10 * np.sqrt(15 / n)


@pytest.mark.parametrize("case", ["henon", "lorenz"])
def test_surrogate_test_rejects_the_linear_null_for_chaos(case, lorenz_x):
    x, delay = (rs.henon(3000)[:, 0], 1) if case == "henon" else (lorenz_x[:5000], 16)
    result = su.surrogate_test(x, n_surrogates=19, seed=1, delay=delay, dimension=3)
    assert result.rejected
    assert result.rank == 1 and result.significance == pytest.approx(0.95)
    assert result.value < result.surrogate_values.min()


def test_false_rejections_of_linear_noise_stay_near_the_nominal_rate(lorenz_x):
    # 6 AR(1) records and 4 phase-randomised Lorenz records, each tested at 5 %: the
    # chance of more than two false rejections in 10 tests at the nominal rate is 1 %
    rejections = 0
    for seed in range(6):
        x = rs.ar1(2000, 0.95, seed=100 + seed)
        rejections += su.surrogate_test(x, seed=seed, delay=10, dimension=3).rejected
    for seed in range(4):
        x = su.phase_randomised(lorenz_x[:4096], 200 + seed)
        rejections += su.surrogate_test(x, seed=seed, delay=16, dimension=3).rejected
    assert rejections <= 2


def test_rank_test_counts_ties_against_rejection():
    x = rs.henon(500)[:, 0]
    result = su.surrogate_test(x, lambda s: 1.0, alternative="less", seed=0)
    assert not result.rejected
    assert result.rank == result.n + 1 and result.p_value == 1.0


def test_too_few_surrogates_are_refused_with_the_number_needed():
    x = rs.henon(500)[:, 0]
    with pytest.raises(InputError, match="at least 19"):
        su.surrogate_test(x, n_surrogates=10)
    with pytest.raises(InputError, match="at least 39"):
        su.surrogate_test(x, "time_reversal", n_surrogates=19)
