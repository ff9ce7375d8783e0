"""Delay selection: ACF first zero (Popp & Stelter 1990) guarded by the mutual-information
minimum (Fraser & Swinney 1986)."""

import numpy as np
import pytest

from chaosmeas.analysis.delay import (
    acf_first_zero,
    autocorrelation,
    estimate_delay,
    first_minimum,
    mutual_information,
)
from chaosmeas.errors import InputError


def henon_x(n, a=1.4, b=0.3):
    x = np.empty(n + 500)
    u, v = 0.1, 0.1
    for i in range(x.size):
        u, v = 1.0 - a * u * u + v, b * u
        x[i] = u
    return x[500:]


def lorenz_x(n, dt=0.01, substeps=4):
    """x of the Lorenz (1963) system, classical RK4, after a 50 time-unit transient."""

    def f(s):
        return np.array(
            [10.0 * (s[1] - s[0]), s[0] * (28.0 - s[2]) - s[1], s[0] * s[1] - 8.0 / 3.0 * s[2]]
        )

    h = dt / substeps
    s = np.array([1.0, 1.0, 20.0])
    skip = int(50 / dt)
    out = np.empty(n)
    for i in range(n + skip):
        for _ in range(substeps):
            k1 = f(s)
            k2 = f(s + 0.5 * h * k1)
            k3 = f(s + 0.5 * h * k2)
            k4 = f(s + h * k3)
            s = s + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if i >= skip:
            out[i - skip] = s[0]
    return out


@pytest.fixture(scope="module")
def lorenz():
    return lorenz_x(20000)


def test_autocorrelation_matches_direct_sum():
    x = np.random.default_rng(0).normal(size=257)
    y = x - x.mean()
    direct = np.array([y[: y.size - k] @ y[k:] for k in range(40)]) / (y @ y)
    assert np.allclose(autocorrelation(x, 39), direct, atol=1e-12)


@pytest.mark.parametrize("period", [12.0, 37.3, 101.7, 400.0])
def test_sine_acf_first_zero_at_quarter_period(period):
    # the biased estimator tilts the ACF by (1 - k/N); the crossing moves by << 1 sample
    t = np.arange(int(40 * period))
    x = np.sin(2 * np.pi * t / period + 0.3)
    zero = acf_first_zero(autocorrelation(x, int(period)))
    assert abs(zero - period / 4) < 1.0


def test_acf_first_zero_interpolates_and_none_without_crossing():
    assert acf_first_zero(np.array([1.0, 0.5, -0.5])) == pytest.approx(1.5)
    assert acf_first_zero(np.array([1.0, 0.0, -0.5])) == pytest.approx(1.0)
    assert acf_first_zero(np.array([1.0, 0.9, 0.2])) is None


def test_mutual_information_limits():
    rng = np.random.default_rng(1)
    noise = rng.normal(size=20000)
    mi = mutual_information(noise, 5, n_bins=16)
    # lag 0: I = H(X) of the 16-bin histogram; at lags > 0 white noise is independent
    p = np.bincount(np.minimum(((noise - noise.min()) / np.ptp(noise) * 16).astype(int), 15))
    p = p[p > 0] / noise.size
    assert mi[0] == pytest.approx(-np.sum(p * np.log(p)))
    # bias of the plug-in estimate ~ (B-1)^2 / 2N = 0.006 nats
    assert np.all(mi[1:] < 0.02)
    assert np.all(mi >= 0)


def test_first_minimum():
    assert first_minimum([3.0, 2.0, 1.0, 1.5, 0.5]) == 2
    assert first_minimum([3.0, 2.0, 1.0]) is None


def test_henon_map_gives_delay_one():
    d = estimate_delay(henon_x(10000))
    assert d.samples == 1
    assert d.acf_zero is not None and d.acf_zero < 1.5


def test_white_noise_gives_delay_one():
    for seed in range(5):
        assert estimate_delay(np.random.default_rng(seed).normal(size=5000)).samples == 1


@pytest.mark.parametrize("n", [5000, 20000])
def test_lorenz_delay_stable_across_record_lengths(lorenz, n):
    d = estimate_delay(lorenz[:n])
    assert 10 <= d.samples <= 25
    # on this flow the ACF zero is far beyond the MI minimum: the guard must have acted
    if d.method == "mutual_information_minimum":
        assert d.warnings and "mutual" in d.warnings[0]


def test_regular_oscillation_keeps_the_papers_rule():
    t = np.arange(8000)
    x = np.sin(2 * np.pi * t / 80) + 0.05 * np.random.default_rng(2).normal(size=t.size)
    d = estimate_delay(x)
    assert d.method == "acf_first_zero" and abs(d.samples - 20) <= 1 and not d.warnings


def test_user_delay_overrides():
    d = estimate_delay(henon_x(1000), user_delay=7)
    assert d.samples == 7 and d.method == "user"
    with pytest.raises(InputError):
        estimate_delay(henon_x(1000), user_delay=0)


@pytest.mark.parametrize("x", [np.ones(1000), np.full(50, 3.2), [1.0, 2.0, np.nan] * 20])
def test_rejects_unusable_series(x):
    with pytest.raises(InputError):
        estimate_delay(x)


def test_long_oversampled_record_takes_its_acf_from_every_qth_sample():
    # a quasi-periodic record of 2^20 + 2^18 samples, period 40000 and 57000 samples: the
    # stepped ACF (q = 2) finds the same first zero and quarter zeros as the full one
    from chaosmeas.analysis import delay

    n = (1 << 20) + (1 << 18)
    t = np.arange(n)
    x = np.sin(2 * np.pi * t / 40_000) + 0.5 * np.sin(2 * np.pi * t / 57_000 + 1.0)
    assert delay.acf_step(x) == 2
    max_lag = n // 20
    full = delay.autocorrelation(x, max_lag)
    stepped = delay.estimate_delay(x)
    assert stepped.acf.size == max_lag + 1
    assert abs(stepped.acf_zero - delay.acf_first_zero(full)) < 0.5
    assert np.max(np.abs(stepped.acf - full)) < 1e-3
    quarters = delay.segment_acf_zeros(x, max_lag)
    assert np.allclose(stepped.segment_zeros, quarters, atol=1.0)


def test_white_noise_keeps_the_full_acf_when_long():
    from chaosmeas.analysis import delay

    x = np.random.default_rng(0).standard_normal((1 << 20) + 10)
    assert delay.acf_step(x) == 1
