"""The shared fits: local slopes of known lines and the widest plateau of known curves."""

import numpy as np
import pytest

from chaosmeas.analysis.fits import line_slope, local_slopes, widest_plateau
from chaosmeas.errors import InputError


def test_line_slope_of_a_noisy_line():
    x = np.linspace(0, 10, 200)
    y = 3.0 * x + 1.0 + np.random.default_rng(0).normal(0, 0.1, x.size)
    assert line_slope(x, y) == pytest.approx(3.0, abs=0.01)


def test_local_slopes_of_a_broken_line_on_uneven_abscissae():
    x = np.sort(np.random.default_rng(1).uniform(0, 10, 60))
    y = np.where(x < 5, 2.0 * x, 10.0 - 0.5 * (x - 5))
    centres, slopes = local_slopes(x, np.vstack([y, -y]), window=5)
    assert centres.shape == (56,) and slopes.shape == (2, 56)
    left = np.lib.stride_tricks.sliding_window_view(x, 5).max(axis=1) < 5
    right = np.lib.stride_tricks.sliding_window_view(x, 5).min(axis=1) >= 5
    np.testing.assert_allclose(slopes[0, left], 2.0)
    np.testing.assert_allclose(slopes[0, right], -0.5)
    np.testing.assert_allclose(slopes[1], -slopes[0])
    # a step of 3 keeps every third run; 1-D input gives 1-D output
    c3, s3 = local_slopes(x, y, window=5, step=3)
    np.testing.assert_allclose(s3, slopes[0, ::3])
    np.testing.assert_allclose(c3, centres[::3])


def test_local_slopes_edge_cases():
    centres, slopes = local_slopes(np.arange(3.0), np.arange(3.0), window=5)
    assert centres.size == 0 and slopes.size == 0
    with pytest.raises(InputError, match="at least 2"):
        local_slopes(np.arange(3.0), np.arange(3.0), window=1)


def test_widest_plateau_finds_the_flat_part_and_respects_the_masks():
    x = np.arange(30.0)
    s = np.concatenate([np.linspace(0, 2, 10), np.full(12, 2.0), np.linspace(2, 6, 8)])
    assert widest_plateau(x, s, rel_tol=0.05) == (9, 22)
    # two rows must agree: a bump in the second row splits the plateau
    rows = np.vstack([s, s])
    rows[1, 15] = 3.0
    assert widest_plateau(x, rows, rel_tol=0.05) == (16, 22)
    # candidates cut the run; a failing accept() skips runs without cutting them
    cand = np.ones(30, bool)
    cand[12] = False
    assert widest_plateau(x, s, rel_tol=0.05, candidate=cand) == (13, 22)
    assert widest_plateau(x, s, rel_tol=0.05, accept=lambda lo, hi: hi - lo < 5) == (9, 13)
    assert widest_plateau(x, s, rel_tol=0.05, min_span=20.0) is None
    # a flat zero line is a plateau only with an absolute tolerance
    zero = np.zeros(10)
    zero[::2] = 1e-3
    assert widest_plateau(np.arange(10.0), zero, rel_tol=0.1, min_points=2) is None
    assert widest_plateau(np.arange(10.0), zero, rel_tol=0.1, abs_tol=0.01) == (0, 9)
