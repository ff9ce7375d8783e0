"""Long and oversampled records: the vectors cover the whole record, and D2 of a chaotic
flow does not depend on how many samples a delay spans (issue 12, item 2)."""

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from chaosmeas.analysis import AnalysisConfig, analyse
from chaosmeas.datasets import reference_systems as rs

QUICK = dict(surrogates="never", lyapunov=False)


@pytest.fixture(scope="module")
def lorenz_coarse():
    # dt = 0.016: the first ACF zero of x lies ~10 samples out
    return rs.lorenz(6000, dt=0.016, seed=5)[:, 0]


def _oversampled(x: np.ndarray, factor: int) -> np.ndarray:
    """The same trajectory sampled ``factor`` times more often (a cubic spline through
    the coarse samples: smooth, as a finer integration would be)."""
    t = np.arange(x.size)
    return CubicSpline(t, x)(np.arange(0, x.size - 1, 1.0 / factor))


def test_d2_of_a_flow_does_not_depend_on_samples_per_delay(lorenz_coarse):
    base = analyse(lorenz_coarse, config=AnalysisConfig(**QUICK))
    assert base.stride == 1 and base.dimension.value is not None
    for factor in (20, 200):
        x = _oversampled(lorenz_coarse, factor)
        a = analyse(x, sampling_rate=float(factor), config=AnalysisConfig(**QUICK))
        d = a.to_dict()
        assert a.delay.samples >= 10 * factor * 0.5
        assert a.stride > 1
        cs = d["correlation_sums"]
        assert cs["stride"] == a.stride
        assert cs["effective_rate_hz"] == pytest.approx(factor / a.stride)
        # the strided vectors span (nearly) the whole record, not a first stretch of it
        assert cs["delay_vectors_span_samples"] >= 0.99 * x.size
        assert a.dimension.value is not None, a.dimension.warnings
        both = np.hypot(a.dimension.uncertainty, base.dimension.uncertainty)
        assert abs(a.dimension.value - base.dimension.value) <= both, (
            factor,
            a.dimension.value,
            base.dimension.value,
            both,
        )
