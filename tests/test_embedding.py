"""Delay embedding, eq. (22) of Popp & Stelter (1990)."""

import numpy as np
import pytest

from chaosmeas.analysis.embedding import as_series, delay_embed
from chaosmeas.errors import InputError


@pytest.mark.parametrize(("m", "delay"), [(1, 1), (3, 1), (4, 7), (10, 3)])
def test_rows_are_delay_vectors(m, delay):
    x = np.random.default_rng(m * delay).normal(size=200)
    v = delay_embed(x, m, delay)
    assert v.shape == (200 - (m - 1) * delay, m)
    for i in (0, 17, v.shape[0] - 1):
        assert np.array_equal(v[i], x[i : i + (m - 1) * delay + 1 : delay])


def test_is_read_only_view_without_copy():
    x = np.arange(1000.0)
    v = delay_embed(x, 10, 5)
    assert np.shares_memory(v, x)
    assert v.base is not None
    assert not v.flags.writeable
    with pytest.raises(ValueError):
        v[0, 0] = 1.0
    # a change of the series shows through the view: nothing was copied
    x[5] = -1.0
    assert v[0, 1] == -1.0 and v[5, 0] == -1.0


def test_series_reach_the_kernels_writable_and_copied_only_when_read_only():
    # the readers hand out read-only arrays; numba types those apart from writable ones and
    # would compile every kernel a second time for them
    x = np.arange(100.0)
    assert as_series(x) is x
    frozen = x.copy()
    frozen.flags.writeable = False
    y = as_series(frozen)
    assert y.flags.writeable and y.flags.c_contiguous
    assert np.array_equal(y, x) and not np.shares_memory(y, frozen)


def test_too_short_names_minimum():
    x = np.zeros(20)
    assert delay_embed(x, 5, 4).shape == (4, 5)
    with pytest.raises(InputError, match=r"at least .* 29 samples"):
        delay_embed(np.zeros(28), 5, 7)


@pytest.mark.parametrize(("m", "delay"), [(0, 1), (2, 0), (2.5, 1), (3, -1)])
def test_rejects_bad_parameters(m, delay):
    with pytest.raises(InputError):
        delay_embed(np.zeros(50), m, delay)
