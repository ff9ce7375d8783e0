"""The record kind (flow or map) and the period of repeating points, on series whose kind
and period are known: the logistic map's periodic windows and chaos, Hénon, flows."""

import numpy as np
import pytest

from chaosmeas.analysis.kind import (
    KIND_KEY,
    MAP_ACF,
    detect_kind,
    kind_from_metadata,
    repeating_period,
)
from chaosmeas.datasets import reference_systems as rs
from chaosmeas.errors import InputError

N = 3000


def logistic(r: float, n: int = N, x0: float = 0.3, transient: int = 2000) -> np.ndarray:
    """x_{n+1} = r x_n (1 - x_n) after ``transient`` iterations."""
    x, out = x0, np.empty(n)
    for i in range(transient + n):
        x = r * x * (1.0 - x)
        if i >= transient:
            out[i - transient] = x
    return out


# r in the period-p windows (May 1976): 2 below 3.449, 4 below 3.544, 8 below 3.564, the
# period-3 window from 1 + sqrt(8) = 3.8284
WINDOWS = {2: 3.2, 4: 3.5, 8: 3.56, 3: 3.835}


@pytest.mark.parametrize("p", sorted(WINDOWS))
def test_logistic_periodic_windows_repeat_with_their_period(p):
    x = logistic(WINDOWS[p])
    period = repeating_period(x)
    assert period is not None and period.p == p
    assert period.spread < 1e-10 < period.separation
    # with noise of 1e-4 of the orbit (issue 18's period-3 example) the period stays
    noisy = x + 1e-4 * np.random.default_rng(p).standard_normal(x.size)
    found = repeating_period(noisy)
    assert found is not None and found.p == p
    kind = detect_kind(noisy)
    assert kind.kind == "map" and kind.source == "detected" and kind.period.p == p


def test_chaos_and_quasi_periodic_sequences_do_not_repeat():
    golden = (np.sqrt(5.0) - 1.0) / 2.0
    quasi = np.cos(2 * np.pi * golden * np.arange(N))
    assert repeating_period(logistic(3.9)) is None
    assert repeating_period(rs.henon(N)[:, 0]) is None
    assert repeating_period(quasi) is None
    # a fixed point is a constant plus noise, not a period
    assert repeating_period(np.full(N, 0.5) + 1e-9 * np.arange(N) % 2) is None


def test_maps_have_no_smooth_autocorrelation_and_flows_do():
    for x in (logistic(3.9), rs.henon(N)[:, 0]):
        kind = detect_kind(x)
        assert kind.kind == "map" and kind.lag_one_acf < MAP_ACF and kind.period is None
        assert "autocorrelation" in kind.reason
    for x in (rs.lorenz(N)[:, 0], rs.rossler(N)[:, 0], np.sin(2 * np.pi * np.arange(N) / 50.3)):
        kind = detect_kind(x)
        assert kind.kind == "flow" and kind.lag_one_acf > 0.9


def test_a_given_kind_wins_over_detection_and_the_period_is_still_found():
    x = logistic(3.2)
    kind = detect_kind(x, "flow")
    assert kind.kind == "flow" and kind.source == "given" and kind.period.p == 2
    kind = detect_kind(rs.lorenz(N)[:, 0], "map", source="file")
    assert kind.kind == "map" and kind.source == "file" and KIND_KEY in kind.reason
    with pytest.raises(InputError):
        detect_kind(x, "ode")


def test_the_kind_a_file_states_is_read_from_the_series_metadata():
    assert kind_from_metadata({"kind": "map"}) == "map"
    assert kind_from_metadata({"kind": " Flow "}) == "flow"
    # the raw comment line, as the reader keeps it in file_metadata
    assert kind_from_metadata({"file_metadata": {KIND_KEY: "map"}}) == "map"
    assert kind_from_metadata({"file_metadata": {"instrument": "laser"}}) is None
    assert kind_from_metadata({}) is None and kind_from_metadata(None) is None
    with pytest.raises(InputError, match="correct the comment line"):
        kind_from_metadata({"kind": "poincare"})
