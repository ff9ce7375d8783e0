"""Local slopes and the scaling region on correlation sums whose exponents are known by
construction; the reference attractors (Hénon, Lorenz) are checked end to end in
tests/test_analysis.py."""

import numpy as np
import pytest

from chaosmeas.analysis.correlation import CorrelationSum
from chaosmeas.analysis.dimension import ScalingRegion, correlation_dimension, correlation_slopes

N_PAIRS = 10**15  # large, so rounding counts to integers leaves the slopes exact to ~1e-6


def _sums(log_c: np.ndarray, radii: np.ndarray, subsample_radius=None) -> CorrelationSum:
    """A CorrelationSum from prescribed log C_m(r) (rows m = 1..M); C capped at 1."""
    counts = np.rint(N_PAIRS * np.exp(np.minimum(log_c, 0.0))).astype(np.int64)
    m = log_c.shape[0]
    return CorrelationSum(
        radii=radii,
        dimensions=np.arange(1, m + 1),
        counts=counts,
        n_pairs=N_PAIRS,
        n_vectors=10**6,
        delay=1,
        theiler=0,
        norm="max",
        n_reference=None if subsample_radius is None else 100,
        subsample_radius=subsample_radius,
    )


def _attractor(d2: float, radii, m_max=10, r_top=1.0, noise_level=None):
    """log C_m = nu_m log(r / r_top) with nu_m = min(m, d2): an attractor of dimension d2
    seen in m dimensions; below ``noise_level`` the slope becomes m (C ~ r^m, noise)."""
    log_r = np.log(radii / r_top)
    rows = []
    for m in range(1, m_max + 1):
        nu = min(m, d2)
        row = nu * log_r
        if noise_level is not None:
            ln = np.log(noise_level / r_top)
            below = log_r < ln
            row = np.where(below, nu * ln + m * (log_r - ln), row)
        rows.append(row)
    return np.array(rows)


RADII = np.geomspace(1e-3, 1.0, 100)


def test_local_slopes_recover_the_exponent_of_a_power_law():
    cs = _sums(_attractor(1.7, RADII), RADII)
    log_r, slopes = correlation_slopes(cs)
    expected = np.minimum(np.arange(1, 11), 1.7)[:, None]
    np.testing.assert_allclose(slopes, np.broadcast_to(expected, slopes.shape), atol=1e-4)
    # centres of 7-point windows
    assert log_r.size == RADII.size - 6
    np.testing.assert_allclose(log_r, np.log(RADII)[3:-3])


def test_radii_without_pairs_are_dropped_not_turned_into_nan():
    log_c = _attractor(1.5, RADII)
    log_c[-1, :20] = -np.inf  # no pairs at the 20 smallest radii in m = 10
    cs = _sums(log_c, RADII)
    log_r, slopes = correlation_slopes(cs)
    assert np.all(np.isfinite(slopes))
    assert log_r[0] > np.log(RADII[20])


@pytest.mark.parametrize("d2", [0.8, 1.22, 2.05, 3.4])
def test_saturated_attractor_gives_its_dimension_and_the_embedding_dimension(d2):
    est = correlation_dimension(_sums(_attractor(d2, RADII), RADII))
    assert est.value == pytest.approx(d2, abs=1e-3)
    assert est.uncertainty < 1e-3
    assert est.saturated
    # the first m whose exponent is within 15 % of D2: ceil(d2) unless floor(d2) is close
    expected_m = next(m for m in range(1, 11) if abs(min(m, d2) - d2) <= 0.15 * d2)
    assert est.embedding_dimension == expected_m
    np.testing.assert_allclose(est.by_dimension, np.minimum(np.arange(1, 11), d2), atol=1e-3)
    assert est.growth_per_dimension == pytest.approx(0.0, abs=1e-3)


def test_noise_has_no_scaling_region_and_slopes_growing_like_m():
    # C ~ r^m at every scale: the paper's signature of noise
    log_c = np.array([m * np.log(RADII) for m in range(1, 11)])
    est = correlation_dimension(_sums(log_c, RADII))
    assert est.value is None and est.scaling_region is None and not est.saturated
    assert est.growth_per_dimension == pytest.approx(1.0, abs=1e-3)
    assert any("no scaling region" in w for w in est.warnings)


def _window_top(centre):
    """Largest radius of the 7-point slope window centred on ``centre``."""
    return RADII[int(np.argmin(np.abs(RADII - centre))) + 3]


def test_scaling_region_sits_above_the_noise_level():
    noise = 0.03
    est = correlation_dimension(_sums(_attractor(2.1, RADII, noise_level=noise), RADII))
    assert est.value == pytest.approx(2.1, abs=0.02)
    r_lo, r_hi = est.scaling_region
    # windows that reach below the noise level see slopes growing with m: excluded
    assert r_lo >= noise
    # and at the top it reaches the last window with C < max_correlation = 0.2
    c_top = 0.2 ** (1 / 2.1)
    assert _window_top(r_hi) < c_top <= RADII[np.argmin(np.abs(RADII - r_hi)) + 4]


def test_region_never_reaches_counts_estimated_from_reference_points():
    cs = _sums(_attractor(1.3, RADII), RADII, subsample_radius=0.1)
    est = correlation_dimension(cs)
    # the whole window of the top slope stays at or below the subsample radius, and the
    # region reaches it (the power law holds everywhere)
    assert _window_top(est.scaling_region[1]) == pytest.approx(0.1, rel=1e-9)


def test_large_radii_where_c_approaches_one_are_not_a_plateau():
    # C saturates at 1 above r = 0.3: slopes fall to 0 for all m and trivially "agree"
    log_c = _attractor(1.5, RADII, r_top=0.3)
    est = correlation_dimension(_sums(log_c, RADII))
    assert est.value == pytest.approx(1.5, abs=1e-3)
    assert est.scaling_region[1] < 0.3


def test_narrow_region_and_eckmann_ruelle_bound_are_warned():
    radii = np.geomspace(0.3, 1.0, 30)  # a factor 3.3 in r, 24 slope windows
    est = correlation_dimension(_sums(_attractor(1.5, radii, r_top=100.0), radii))
    assert est.value == pytest.approx(1.5, abs=1e-3)
    assert any("< 4" in w for w in est.warnings)
    # D2 = 6 from 1000 samples breaks D2 <= 2 log10 N = 6 ... 6.5 > 6
    est = correlation_dimension(_sums(_attractor(6.5, RADII, m_max=12), RADII), n_samples=1000)
    assert est.value == pytest.approx(6.5, abs=1e-3)
    assert any("Eckmann-Ruelle" in w for w in est.warnings)


def test_tolerance_decides_whether_oscillating_slopes_are_one_plateau():
    # slopes oscillating by +-10 % around 2 with period log(8) in log r (cf. the
    # lacunarity of the Hénon attractor): inside a 15 % band they are one plateau
    # whose mean is D2; a 5 % band cannot hold even half a period
    log_r = np.log(RADII)
    slope = 2.0 + 0.2 * np.sin(2 * np.pi * log_r / np.log(8.0))
    integral = np.cumsum(np.r_[0.0, 0.5 * (slope[1:] + slope[:-1]) * np.diff(log_r)])
    log_c = np.array([min(m, 2.0) / 2.0 * (integral - integral[-1]) - 3.0 for m in range(1, 11)])
    cs = _sums(log_c, RADII)
    loose = correlation_dimension(cs, region=ScalingRegion(tolerance=0.15))
    strict = correlation_dimension(cs, region=ScalingRegion(tolerance=0.05))
    assert loose.value == pytest.approx(2.0, abs=0.05)
    lo, hi = loose.scaling_region
    assert hi / lo > 100
    assert strict.value is None or strict.scaling_region[1] / strict.scaling_region[0] < np.sqrt(8)
