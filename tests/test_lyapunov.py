"""Largest Lyapunov exponent from a scalar series (issue 5, "For measured series").

Reference values: lambda_1 = 0.906 per time unit for Lorenz (sigma 10, rho 28, beta 8/3),
0.419 per iteration for Hénon (a 1.4, b 0.3), 0.0714 per time unit for Rössler
(a = b = 0.2, c = 5.7); a limit cycle has lambda_1 = 0.
"""

import json

import numpy as np
import pytest

from chaosmeas.analysis import lyapunov
from chaosmeas.analysis.embedding import delay_embed
from chaosmeas.datasets import reference_systems
from chaosmeas.errors import InputError

LORENZ_LAMBDA = 0.906
HENON_LAMBDA = 0.419
ROSSLER_LAMBDA = 0.0714  # a = b = 0.2, c = 5.7 (Sprott 2003)
N = 20_000


@pytest.fixture(scope="module")
def lorenz_x():
    # dt = 0.01; the delay is the first mutual-information minimum measured on this signal
    # (16 samples, FIELD_NOTES), the one the correlation dimension uses.
    return reference_systems.lorenz(N, dt=0.01, seed=1)[:, 0]


@pytest.mark.parametrize("dimension", [5, 7])
def test_lorenz_x_gives_the_known_exponent(lorenz_x, dimension):
    estimate = lyapunov.largest_lyapunov(lorenz_x, dimension=dimension, delay=16, sampling_rate=100)
    assert estimate.unit == "1/s"
    assert estimate.reliable, estimate.warnings
    assert abs(estimate.value - LORENZ_LAMBDA) < 0.1
    assert abs(estimate.cross_check - LORENZ_LAMBDA) < 0.1
    # A fit over more than one time unit, well short of the followed divergence time.
    start, stop = estimate.fit_range
    assert stop - start > 100
    assert stop < estimate.divergence.size - 100


def test_kantz_alone_gives_the_lorenz_exponent(lorenz_x):
    vectors = delay_embed(lorenz_x, 5, 16)
    scale = np.std(vectors) * 0.05
    estimate = lyapunov.kantz(
        lorenz_x, 5, 16, theiler=150, radius=scale, max_steps=600, sampling_rate=100
    )
    assert abs(estimate.value - LORENZ_LAMBDA) < 0.1


def test_henon_map_exponent_per_iteration():
    x = reference_systems.henon(N, seed=1)[:, 0]
    estimate = lyapunov.largest_lyapunov(x, dimension=2, delay=1)
    assert estimate.unit == "1/sample"
    assert estimate.reliable, estimate.warnings
    assert abs(estimate.value - HENON_LAMBDA) < 0.05


def test_weak_chaos_is_followed_until_saturation():
    # Rössler diverges eight times slower than Lorenz per mean period: four mean periods
    # of divergence time are not enough, the default must extend them by itself.
    x = reference_systems.rossler(N, dt=0.1, seed=1)[:, 0]
    estimate = lyapunov.largest_lyapunov(x, dimension=3, delay=15, sampling_rate=10)
    assert estimate.reliable, estimate.warnings
    assert abs(estimate.value - ROSSLER_LAMBDA) < 0.015
    assert estimate.divergence.size - 1 > 4 * lyapunov.mean_period(x)


@pytest.mark.parametrize("dt, delay", [(0.2, 8), (0.05, 30)])
def test_limit_cycle_is_consistent_with_zero(dt, delay):
    x = reference_systems.noisy_limit_cycle(N, dt=dt, noise=0.05)
    estimate = lyapunov.largest_lyapunov(x, dimension=5, delay=delay, sampling_rate=1 / dt)
    assert estimate.value is not None
    assert abs(estimate.value) < 0.05 or abs(estimate.value) <= 2 * estimate.uncertainty
    # Against Lorenz's 0.9 per time unit, "zero" must be resolved, not merely large error.
    assert estimate.uncertainty < 0.1


@pytest.mark.parametrize("dimension, delay", [(5, 1), (7, 16)])
def test_white_noise_gets_no_number(dimension, delay):
    x = reference_systems.white_noise(N, seed=3)
    estimate = lyapunov.largest_lyapunov(x, dimension=dimension, delay=delay, sampling_rate=100)
    assert not estimate.reliable
    assert estimate.value is None
    assert estimate.warnings


def test_exponent_scales_with_sampling_rate(lorenz_x):
    per_sample = lyapunov.largest_lyapunov(lorenz_x[:8000], dimension=5, delay=16)
    per_second = lyapunov.largest_lyapunov(
        lorenz_x[:8000], dimension=5, delay=16, sampling_rate=250.0
    )
    assert per_sample.unit == "1/sample"
    assert per_second.value == pytest.approx(250.0 * per_sample.value, rel=1e-12)
    assert per_second.uncertainty == pytest.approx(250.0 * per_sample.uncertainty, rel=1e-12)


def test_initial_divergence_is_the_nearest_neighbour_outside_the_theiler_window():
    rng = np.random.default_rng(7)
    x = np.cumsum(rng.standard_normal(600))  # strongly correlated: temporal neighbours close
    dimension, delay, theiler, max_steps = 3, 2, 10, 5
    divergence = lyapunov.rosenstein_divergence(
        x, dimension, delay, theiler=theiler, max_steps=max_steps
    )
    vectors = delay_embed(x, dimension, delay)
    points = vectors[: vectors.shape[0] - max_steps]
    distance = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2)
    i = np.arange(points.shape[0])
    distance[np.abs(i[:, None] - i[None, :]) <= theiler] = np.inf
    nearest = np.argmin(distance, axis=1)
    expected = [
        np.mean(np.log(np.linalg.norm(vectors[i + k] - vectors[nearest + k], axis=1)))
        for k in range(max_steps + 1)
    ]
    np.testing.assert_allclose(divergence.log_divergence, expected, rtol=1e-12)


def _synthetic(curve):
    blocks = curve + 0.01 * np.random.default_rng(0).standard_normal(
        (lyapunov.N_BLOCKS, curve.size)
    )
    return lyapunov.Divergence("synthetic", curve, blocks, 0.0, 1000)


def test_linear_region_recovers_the_slope_before_saturation():
    # d(k) = d0 e^{lambda k} / (1 + d0 e^{lambda k}): exponential growth saturating at 1.
    rate, k = 0.02, np.arange(800)
    growth = np.log(1e-4) + rate * k
    region = lyapunov.linear_region(_synthetic(growth - np.log1p(np.exp(growth))), window=40)
    assert region.slope == pytest.approx(rate, rel=0.05)
    assert growth[region.stop - 1] < -0.5  # stops before the curve bends over
    assert region.stop - region.start > 200


def test_linear_region_of_a_flat_curve_is_zero_and_of_a_jump_is_none():
    k = np.arange(400)
    flat = -3.0 + 0.02 * np.sin(2 * np.pi * k / 37)
    region = lyapunov.linear_region(_synthetic(flat), window=40)
    assert abs(region.slope) < 1e-4
    jump = np.where(k == 0, -3.0, -0.1)  # saturated after one step, as for noise
    assert lyapunov.linear_region(_synthetic(jump), window=4) is None


def test_refuses_unusable_series():
    with pytest.raises(InputError, match="NaN"):
        lyapunov.largest_lyapunov(np.array([1.0, np.nan] * 500), dimension=3, delay=1)
    with pytest.raises(InputError, match="too few"):
        lyapunov.rosenstein(np.arange(50.0), 3, 1, theiler=5, max_steps=30)


def test_summary_is_json_ready(lorenz_x):
    estimate = lyapunov.largest_lyapunov(lorenz_x[:8000], dimension=5, delay=16, sampling_rate=100)
    summary = json.loads(json.dumps(estimate.as_dict()))
    assert summary["value"] == estimate.value and summary["unit"] == "1/s"
    noise = lyapunov.largest_lyapunov(reference_systems.white_noise(4000), dimension=5, delay=1)
    assert json.loads(json.dumps(noise.as_dict()))["value"] is None
