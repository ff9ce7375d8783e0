"""False nearest neighbours (Kennel et al. 1992) and Cao's E1/E2 (Cao 1997)."""

import numpy as np
import pytest

from chaosmeas.analysis.delay import estimate_delay
from chaosmeas.analysis.embedding_dimension import cao, false_nearest_neighbours
from chaosmeas.datasets.reference_systems import ar1, henon, lorenz, white_noise
from chaosmeas.errors import InputError


@pytest.fixture(scope="module")
def henon_x():
    return henon(3000, seed=1)[:, 0]


@pytest.fixture(scope="module")
def lorenz_x():
    x = lorenz(5000, seed=1)[:, 0]
    delay = int(estimate_delay(x).samples)
    return x, delay


def test_fnn_henon_unfolds_at_two(henon_x):
    fnn = false_nearest_neighbours(henon_x, 5, 1)
    assert fnn.fraction[0] > 0.5
    assert fnn.fraction[1] < 0.01
    assert fnn.embedding_dimension == 2


def test_fnn_lorenz_unfolds_at_three(lorenz_x):
    x, delay = lorenz_x
    fnn = false_nearest_neighbours(x, 5, delay, theiler=2 * delay)
    assert fnn.fraction[1] > 0.01
    assert fnn.fraction[2] < 0.01
    assert fnn.embedding_dimension == 3


def test_fnn_noise_never_unfolds():
    fnn = false_nearest_neighbours(white_noise(3000, seed=2), 6, 1)
    assert fnn.embedding_dimension is None
    assert np.all(fnn.fraction[2:] > 0.1)


def test_cao_e1_saturates_where_fnn_does(henon_x, lorenz_x):
    assert cao(henon_x, 6, 1).embedding_dimension == 2
    x, delay = lorenz_x
    assert cao(x, 6, delay, theiler=2 * delay).embedding_dimension == 3


@pytest.mark.parametrize("kind", ["white", "ar1"])
def test_cao_e2_stays_near_one_for_noise(kind):
    x = white_noise(4000, seed=3) if kind == "white" else ar1(4000, 0.95, seed=3)
    delay = 1 if kind == "white" else int(estimate_delay(x).samples)
    result = cao(x, 8, delay, theiler=2 * delay)
    assert np.all(np.abs(result.E2 - 1.0) < 0.1), result.E2
    assert result.e2_deviation < 0.1


def test_cao_e2_departs_from_one_for_chaos(henon_x, lorenz_x):
    assert cao(henon_x, 6, 1).e2_deviation > 0.5
    x, delay = lorenz_x
    assert cao(x, 6, delay, theiler=2 * delay).e2_deviation > 0.3


def test_repeated_points_are_skipped():
    # quantised data: many exact repeats; E must stay finite
    x = np.round(henon(3000, seed=4)[:, 0], 2)
    result = cao(x, 4, 1)
    assert np.all(np.isfinite(result.E1)) and np.all(np.isfinite(result.E2))


def test_refusals():
    with pytest.raises(InputError, match="too short"):
        cao(np.arange(20.0), 10, 3)
    with pytest.raises(InputError, match="constant"):
        false_nearest_neighbours(np.ones(500))
    with pytest.raises(InputError, match="NaN"):
        cao(np.r_[np.nan, np.arange(500.0)])
