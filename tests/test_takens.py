"""Takens-Theiler maximum-likelihood D2 from the correlation counts (Theiler 1988)."""

import numpy as np
import pytest

from chaosmeas.analysis.correlation import correlation_sum
from chaosmeas.analysis.delay import estimate_delay
from chaosmeas.analysis.takens import takens_curves, takens_theiler
from chaosmeas.datasets.reference_systems import henon, lorenz
from chaosmeas.errors import InputError


def _uniform_sums(m: int):
    x = np.random.default_rng(5).uniform(size=3000)
    radii = np.geomspace(1e-3, 0.1, 60)
    return correlation_sum(x, range(1, m + 1), 1, radii=radii, theiler=0)


@pytest.mark.parametrize("m", [1, 2])
def test_uniform_noise_has_the_dimension_of_its_embedding(m):
    # i.i.d. uniform points in [0, 1]^m: C(r) = (2r - r^2)^m ~ r^m at small r
    cs = _uniform_sums(m)
    tt = takens_theiler(cs, scaling_region=(0.02, 0.05), top_dimensions=1)
    assert tt.value == pytest.approx(m, rel=0.08)


def test_counts_formula_matches_the_ml_estimate_from_distances():
    # Takens' estimator from the pair distances themselves: -1 / <ln(d / r)> over d < r
    x = henon(700, seed=3)[:, 0]
    radii = np.geomspace(1e-3, 0.3, 200)
    cs = correlation_sum(x, [2], 1, radii=radii, theiler=0)
    v = np.lib.stride_tricks.sliding_window_view(x, 2)
    d = np.max(np.abs(v[:, None, :] - v[None, :, :]), axis=2)[np.triu_indices(len(v), 1)]
    r = radii[150]
    direct = -1.0 / np.mean(np.log(d[(d < r) & (d > 0)] / r))
    assert takens_curves(cs)[0, 150] == pytest.approx(direct, rel=0.03)


def _henon_sums(n):
    return correlation_sum(henon(n, seed=1)[:, 0], range(1, 11), 1, r_max=0.5, seed=0)


def _lorenz_sums(n):
    x = lorenz(n, seed=1)[:, 0]
    delay = int(estimate_delay(x).samples)
    return correlation_sum(x, range(1, 11), delay, r_max=15.0, seed=0)


@pytest.mark.parametrize(("sums", "literature"), [(_henon_sums, 1.22), (_lorenz_sums, 2.05)])
def test_reference_values_within_their_errors_small(sums, literature):
    tt = takens_theiler(sums(5000))
    assert tt.uncertainty < 0.15 * literature
    assert abs(tt.value - literature) <= tt.uncertainty


@pytest.mark.slow
@pytest.mark.parametrize(("sums", "literature"), [(_henon_sums, 1.22), (_lorenz_sums, 2.05)])
def test_reference_values_within_their_errors_at_2e4(sums, literature):
    # the brief's N; benchmarks/bench_toolbox.py times the same case
    tt = takens_theiler(sums(20000))
    assert tt.uncertainty < 0.08 * literature
    assert abs(tt.value - literature) <= tt.uncertainty


def test_no_region_no_value_and_bad_region_refused():
    cs = _uniform_sums(2)
    empty = takens_theiler(cs, scaling_region=(0.5, 0.6))
    assert empty.value is None and empty.warnings
    with pytest.raises(InputError, match="r_lo < r_hi"):
        takens_theiler(cs, scaling_region=(0.05, 0.02))
