"""Nonlinear noise reduction (Schreiber 1993; Grassberger et al. 1993) and its trap."""

import numpy as np
import pytest

from chaosmeas.analysis.correlation import correlation_sum
from chaosmeas.analysis.dimension import correlation_dimension
from chaosmeas.analysis.noise_reduction import (
    SUSPECT_NOISE,
    denoised_surrogate_test,
    noise_level,
    projective_noise_reduction,
    reduce_noise,
    simple_noise_reduction,
)
from chaosmeas.analysis.surrogates import phase_randomised
from chaosmeas.datasets.reference_systems import (
    add_observational_noise,
    ar1,
    henon,
    lorenz,
    white_noise,
)
from chaosmeas.errors import InputError

LORENZ = {"dimension": 15, "manifold_dimension": 3, "neighbours": 40, "theiler": 15}


def _distance(series, clean):
    return np.sqrt(np.mean((series - clean) ** 2)) / np.std(clean)


def _henon(n=5000, fraction=0.05, seed=1):
    clean = henon(n, seed=seed)[:, 0]
    return clean, add_observational_noise(clean, fraction, seed + 10)


@pytest.mark.parametrize("fraction", [0.02, 0.05, 0.1])
def test_henon_projective_reduces_the_distance_to_the_clean_series(fraction):
    clean, noisy = _henon(fraction=fraction)
    nr = projective_noise_reduction(noisy)
    gain = _distance(noisy, clean) / _distance(nr.cleaned, clean)
    # measured 2.4 / 3.3-3.7 / 3.3-3.4 over three seeds; the brief's bar is 3x at 5 %
    assert gain >= (3.0 if fraction == 0.05 else 2.0)
    # the reference-free noise estimate finds the noise that was added, and less after
    assert 0.8 * fraction < nr.noise_before < 1.6 * fraction
    assert nr.noise_after < nr.noise_before / 3
    assert not nr.suspect and nr.corrected_fraction > 0.99
    np.testing.assert_allclose(nr.cleaned - noisy, nr.correction)


def test_lorenz_projective_reduces_the_distance_three_times_at_5_percent():
    clean = lorenz(5000, seed=2)[:, 0]
    noisy = add_observational_noise(clean, 0.05, 12)
    nr = projective_noise_reduction(noisy, **LORENZ)
    assert _distance(noisy, clean) / _distance(nr.cleaned, clean) >= 3.0  # measured 3.5
    assert 0.04 < nr.noise_before < 0.08


def test_simple_method_reduces_henon_noise():
    clean, noisy = _henon()
    nr = simple_noise_reduction(noisy)
    assert nr.method == "simple" and nr.manifold_dimension is None
    # locally constant: weaker than the projection (measured 2.5x against 3.5x)
    assert _distance(noisy, clean) / _distance(nr.cleaned, clean) > 2.0


def test_d2_after_denoising_is_back_near_the_clean_value():
    clean, noisy = _henon()
    cleaned = projective_noise_reduction(noisy).cleaned

    def d2(series):
        return correlation_dimension(correlation_sum(series, range(1, 8), 1, r_max=0.5))

    ref, before, after = d2(clean), d2(noisy), d2(cleaned)
    # measured: clean 1.19, noisy 1.31 (plateau only above r = 0.17), cleaned 1.20
    assert abs(after.value - ref.value) < 0.1
    assert after.scaling_region[0] < before.scaling_region[0] / 3


def test_noise_level_of_noise_records_is_large_and_flagged():
    x = henon(3000, seed=4)[:, 0]
    records = {
        "white": white_noise(3000, seed=1),
        "ar1": ar1(3000, seed=1),
        "phase_randomised": phase_randomised(x, 3),
    }
    for name, s in records.items():
        level = noise_level(s)
        assert level > SUSPECT_NOISE, name
        nr = projective_noise_reduction(s)
        assert nr.suspect and any("manufacture" in w for w in nr.warnings), name


def _denoise(series):
    return projective_noise_reduction(series).cleaned


@pytest.mark.parametrize("kind", ["white", "ar1", "phase_randomised"])
def test_denoised_noise_does_not_beat_denoised_surrogates(kind):
    # each record is a 5 % test on its own (AR(1) seed 2 at N = 1500 happens to rank 1 of
    # 20): of three independent records at most one may reject (P ~ 0.007 under the null)
    n = 1000
    make = {
        "white": lambda seed: white_noise(n, seed=seed),
        "ar1": lambda seed: ar1(n, seed=seed),
        "phase_randomised": lambda seed: phase_randomised(henon(n, seed=seed)[:, 0], seed),
    }[kind]
    tests = [denoised_surrogate_test(make(seed), _denoise, seed=3) for seed in (1, 2, 3)]
    assert sum(t.rejected for t in tests) <= 1
    assert tests[0].statistic == "prediction_error_after_denoising"


def test_denoised_chaos_still_beats_denoised_surrogates():
    _, noisy = _henon(n=1000, fraction=0.05)
    assert denoised_surrogate_test(noisy, _denoise, seed=3).rejected


def test_refusals():
    x = henon(500, seed=1)[:, 0]
    with pytest.raises(InputError, match="manifold dimension"):
        projective_noise_reduction(x, dimension=5, manifold_dimension=5)
    with pytest.raises(InputError, match="too short"):
        simple_noise_reduction(x[:20], dimension=5, neighbours=20)
    with pytest.raises(InputError, match="NaN"):
        simple_noise_reduction(np.r_[x, np.nan])
    with pytest.raises(InputError, match="constant"):
        noise_level(np.ones(100))


def test_reduce_noise_dispatches_by_name():
    _, noisy = _henon(n=800)
    assert reduce_noise(noisy, "simple", passes=1).method == "simple"
    np.testing.assert_array_equal(
        reduce_noise(noisy, neighbours=12).cleaned,
        projective_noise_reduction(noisy, neighbours=12).cleaned,
    )
    with pytest.raises(InputError, match="unknown noise reduction"):
        reduce_noise(noisy, "wavelet")
