"""Correlation entropy K2 from the correlation sums (Grassberger & Procaccia 1983)."""

import numpy as np
import pytest

from chaosmeas.analysis.correlation import correlation_sum
from chaosmeas.analysis.entropy import correlation_entropy, entropy_curves
from chaosmeas.datasets.reference_systems import henon
from chaosmeas.errors import InputError


@pytest.fixture(scope="module")
def henon_sums():
    # K2,m converges like 1/m: m up to 16 is needed to get within 0.02 of the limit
    return correlation_sum(henon(10000, seed=0)[:, 0], range(1, 17), 1, r_max=0.3)


def test_henon_k2_per_iteration(henon_sums):
    k2 = correlation_entropy(henon_sums)
    assert k2.unit == "1/sample"
    assert 0 < k2.uncertainty < 0.03
    # Grassberger & Procaccia (1983): 0.325 +- 0.02
    assert abs(k2.value - 0.325) <= 0.02 + 2 * k2.uncertainty
    # K2,m falls with m towards the limit
    assert k2.by_dimension[1] > k2.by_dimension[-1]


def test_unit_follows_the_sampling_rate(henon_sums):
    per_sample = correlation_entropy(henon_sums)
    per_second = correlation_entropy(henon_sums, sampling_rate=250.0)
    assert per_second.unit == "1/s"
    assert per_second.value == pytest.approx(250.0 * per_sample.value)


def test_white_noise_k2_grows_at_small_radii():
    # for noise ln(C_m / C_m+1) = -ln C_1(r): no finite entropy, K2,m(r) rises as r falls
    x = np.random.default_rng(1).uniform(size=3000)
    radii = np.geomspace(1e-3, 0.2, 30)
    curves = entropy_curves(correlation_sum(x, [1, 2], 1, radii=radii, theiler=0))
    finite = np.isfinite(curves[0])
    assert curves[0, finite][0] > curves[0, finite][-1] + 2.0


def test_needs_consecutive_dimensions():
    cs = correlation_sum(henon(500, seed=0)[:, 0], [2, 4], 1)
    with pytest.raises(InputError, match="consecutive"):
        correlation_entropy(cs)
