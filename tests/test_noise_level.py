"""The noise level from the two-region picture of the local slopes (issue 12, item 6):
below it the slopes grow with m, above it they saturate."""

import numpy as np
import pytest

from chaosmeas.analysis import AnalysisConfig, analyse
from chaosmeas.datasets import reference_systems as rs

QUICK = AnalysisConfig(surrogates="never", lyapunov=False)


@pytest.fixture(scope="module")
def lorenz():
    return rs.lorenz(20000, seed=3)[:, 0]


@pytest.mark.parametrize("percent", [1, 2, 5, 10])
def test_gaussian_noise_level_within_a_factor_1_5_or_honestly_unresolved(lorenz, percent):
    sigma = percent / 100 * lorenz.std()
    x = lorenz + np.random.default_rng(percent).normal(0.0, sigma, lorenz.size)
    a = analyse(x, config=QUICK)
    noise = a.to_dict()["noise_level"]
    if percent >= 5:
        assert noise["sigma"] == pytest.approx(a.noise_level)
        assert 1 / 1.5 <= noise["sigma"] / sigma <= 1.5, noise
        assert 1 / 1.5 <= noise["percent_of_std"] / (percent * lorenz.std() / x.std()) <= 1.5
        assert 0 < noise["uncertainty"] < noise["sigma"]
    elif noise["sigma"] is not None:
        assert 1 / 1.5 <= noise["sigma"] / sigma <= 1.5, noise
    else:
        # not resolved at N = 2*10^4: then the crossover (r ~ 2 sigma) must really lie
        # below the smallest radius resolved, which is the upper bound reported
        assert noise["below_resolved"]
        assert 2 * 0.99 * sigma < 1.5 * noise["resolved_radius"]


def test_clean_signal_says_below_the_smallest_radius_resolved(lorenz):
    a = analyse(lorenz, config=QUICK)
    noise = a.to_dict()["noise_level"]
    assert a.noise_level is None
    assert noise["below_resolved"] and noise["resolved_radius"] > 0
