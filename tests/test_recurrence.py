"""Recurrence plots and RQA (Marwan et al. 2007)."""

import numpy as np
import pytest

from chaosmeas.analysis.recurrence import (
    plot_recurrence,
    recurrence_image,
    recurrence_matrix,
    recurrence_quantification,
    recurrence_radius,
)
from chaosmeas.datasets.reference_systems import henon, white_noise
from chaosmeas.errors import InputError


def _runs(values):
    """Lengths of the runs of True in a 1-D boolean array."""
    padded = np.concatenate([[0], values.astype(int), [0]])
    edges = np.diff(padded)
    return np.nonzero(edges == -1)[0] - np.nonzero(edges == 1)[0]


def _brute_force(x, m, delay, eps, theiler, lmin=2):
    v = np.lib.stride_tricks.sliding_window_view(x, (m - 1) * delay + 1)[:, ::delay]
    n = len(v)
    d = np.max(np.abs(v[:, None, :] - v[None, :, :]), axis=2)
    r = d <= eps
    i, j = np.indices((n, n))
    r[np.abs(i - j) <= theiler] = False
    diag = np.concatenate([_runs(np.diagonal(r, k)) for k in range(theiler + 1, n)])
    vert = np.concatenate([_runs(r[:, c]) for c in range(n)])
    pairs = (n - theiler - 1) * (n - theiler) / 2
    return {
        "recurrence_rate": np.triu(r, 1).sum() / pairs,
        "determinism": diag[diag >= lmin].sum() / diag.sum(),
        "mean_diagonal_line": diag[diag >= lmin].mean(),
        "laminarity": vert[vert >= lmin].sum() / vert.sum(),
        "trapping_time": vert[vert >= lmin].mean() if np.any(vert >= lmin) else np.nan,
        "longest_diagonal_line": diag.max(),
    }, r


@pytest.mark.parametrize(("m", "delay", "theiler"), [(1, 1, 0), (3, 1, 0), (2, 3, 4)])
def test_measures_match_brute_force(m, delay, theiler):
    x = henon(400, seed=2)[:, 0]
    expected, matrix = _brute_force(x, m, delay, 0.1, theiler)
    rqa = recurrence_quantification(x, m, delay, radius=0.1, theiler=theiler)
    for name, value in expected.items():
        assert getattr(rqa, name) == pytest.approx(value, rel=1e-12, nan_ok=True), name
    assert rqa.determinism > 0 and rqa.laminarity >= 0
    assert rqa.radius_source == "radius"
    np.testing.assert_array_equal(
        recurrence_matrix(x, m, delay, radius=0.1, theiler=theiler), matrix
    )


def test_periodic_is_deterministic_and_noise_is_not():
    t = np.arange(2000)
    sine = np.sin(2 * np.pi * t / 37.3)
    white = white_noise(2000, seed=1)
    x = henon(2000, seed=1)[:, 0]

    def rqa(series, m, delay=1):
        return recurrence_quantification(series, m, delay, recurrence_rate=0.05)

    periodic = rqa(sine, 3, 9)
    assert periodic.determinism > 0.98  # measured 0.989
    # white noise without embedding: a diagonal pair needs the next pair close by chance,
    # DET ~ 2 RR (measured 0.097)
    assert rqa(white, 1).determinism < 0.2
    # the embedding's shared coordinates make diagonals of noise too (measured 0.40 in
    # m = 2, 0.61 in m = 3): DET of embedded data is evidence only against surrogates
    assert rqa(white, 3).determinism > rqa(white, 1).determinism
    # chaos between the two in the same embedding: short diagonals (L ~ 1 / lambda_1)
    noise2, chaos2, periodic2 = rqa(white, 2), rqa(x, 2), rqa(sine, 2, 9)
    assert noise2.determinism < chaos2.determinism < periodic2.determinism
    assert chaos2.mean_diagonal_line < periodic2.mean_diagonal_line / 5
    for r in (periodic, noise2, chaos2):
        assert r.recurrence_rate == pytest.approx(0.05, rel=0.02)
        assert r.radius_source == "recurrence rate (exact)"


def test_fixed_rate_radius_from_a_stated_sample():
    x = henon(1500, seed=1)[:, 0]
    exact, how = recurrence_radius(x, 0.1, 2)
    sampled, how_sampled = recurrence_radius(x, 0.1, 2, max_pairs=200_000)
    assert how == "recurrence rate (exact)" and "from" in how_sampled
    assert sampled == pytest.approx(exact, rel=0.03)


def test_long_records_are_block_averaged_or_windowed_not_cut():
    x = henon(2505, seed=1)[:, 0]
    whole = recurrence_image(x, 2, 1, radius=0.1, max_points=500)
    assert whole.block == 6 and whole.image.shape == (417, 417)
    assert "block-averaged" in whole.caption and "not drawn" in whole.caption
    # a block pixel is the recurrence density of its square
    r = recurrence_matrix(x, 2, 1, radius=0.1)
    np.fill_diagonal(r, True)  # the picture keeps the main diagonal
    assert whole.image[3, 10] == pytest.approx(r[18:24, 60:66].mean())
    part = recurrence_image(x, 2, 1, radius=0.1, window=(100, 400), sampling_rate=50.0)
    assert part.block == 1 and part.image.shape == (300, 300)
    assert "100-400" in part.caption and "2-8 s" in part.caption
    with pytest.raises(InputError, match="window"):
        recurrence_image(x, 2, 1, radius=0.1, window=(0, 2000), max_points=500)

    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    plot_recurrence(part, ax, sampling_rate=50.0)
    assert ax.get_xlabel() == "t [s]" and len(ax.images) == 1


def test_threshold_must_be_stated_and_valid():
    x = henon(300, seed=1)[:, 0]
    with pytest.raises(InputError, match="either a radius or a recurrence rate"):
        recurrence_quantification(x)
    with pytest.raises(InputError, match="either"):
        recurrence_quantification(x, radius=0.1, recurrence_rate=0.1)
    with pytest.raises(InputError, match="recurrence rate"):
        recurrence_quantification(x, recurrence_rate=1.5)
    with pytest.raises(InputError, match="matrix"):
        recurrence_matrix(x, radius=0.1, max_vectors=100)
    with pytest.raises(InputError, match="NaN"):
        recurrence_quantification(np.r_[x, np.nan], radius=0.1)
