"""Lines at the ends of the spectrum (f = 0 and the Nyquist frequency) and the
percentages the verdict prints (issue 18)."""

import numpy as np
import pytest

from chaosmeas.analysis.format import percent
from chaosmeas.analysis.spectrum import power_spectrum
from chaosmeas.datasets import reference_systems as rs

N = 4000


@pytest.mark.parametrize("noise", [0.0, 1e-6])
def test_a_period_two_alternation_is_a_line_at_the_nyquist_frequency(noise):
    # issue 18: "0.0 % of the power lies in no narrow spectral line" for this record
    x = np.tile([0.2, 0.8], N // 2) + noise * np.random.default_rng(0).standard_normal(N)
    s = power_spectrum(x)
    assert 0.5 in s.line_frequencies
    assert s.line_fraction > 0.999 and s.is_line_spectrum


def test_the_ends_of_the_spectrum_are_searched_like_its_middle():
    rng = np.random.default_rng(1)
    # a line one bin from f = 0 and one at Nyquist: both found beside a white background
    n = np.arange(N)
    s = power_spectrum(np.sin(2 * np.pi * n / (3 * N)) + 0.01 * rng.standard_normal(N))
    assert s.line_frequencies.size >= 1 and s.line_frequencies.min() <= 2 * s.resolution
    assert s.is_line_spectrum
    # and the mirroring at the ends makes no line of noise, white or red
    for x in (rs.white_noise(N, seed=2), rs.ar1(N, 0.9, seed=3), rs.pink_noise(N, seed=4)):
        s = power_spectrum(x)
        assert not s.is_line_spectrum and s.line_fraction < 0.1
        assert 0.0 not in s.line_frequencies and 0.5 not in s.line_frequencies


def test_the_zero_frequency_bin_counts_in_the_total_power():
    x = np.tile([0.2, 0.8], N // 2)
    s = power_spectrum(x)
    assert s.frequencies[0] == 0.0 and s.power.size == s.frequencies.size


def test_percentages_never_round_to_a_false_zero_or_hundred():
    # one formatter for the verdict and the report (analysis/format.py)
    assert percent(0.0) == "0%" and percent(1.0) == "100%"
    assert percent(0.5) == "50.0%"
    assert percent(0.9996) == "99.96%" and not percent(0.9999999).startswith("100")
    assert percent(1e-4) == "0.01%" and float(percent(1e-9).lstrip("<> ").rstrip("%")) > 0


def test_long_record_has_bounded_bins_and_keeps_its_line():
    from chaosmeas.analysis.spectrum import MAX_SEGMENT

    t = np.arange(1_000_000)
    rng = np.random.default_rng(0)
    x = np.sin(2 * np.pi * 0.01234 * t) + 0.05 * rng.standard_normal(t.size)
    s = power_spectrum(x)
    assert s.frequencies.size == MAX_SEGMENT // 2 + 1
    assert s.is_line_spectrum
    assert abs(s.line_frequencies[0] - 0.01234) <= s.resolution


def test_welch_in_blocks_is_scipys_average_in_bounded_blocks(monkeypatch):
    # a long record's segments are transformed a block at a time (bounded memory): the
    # mean must be scipy's one-call Welch mean, also with a last, partial block
    from scipy import signal

    from chaosmeas.analysis import spectrum

    monkeypatch.setattr(spectrum, "SEGMENTS_PER_BLOCK", 3)
    x = np.random.default_rng(4).standard_normal(20_000).cumsum()
    for nperseg in (256, 1000, 4096):
        f_ref, p_ref = signal.welch(x, fs=2.5, window="hann", nperseg=nperseg, detrend="constant")
        f, p = spectrum.welch_in_blocks(x, 2.5, nperseg)
        np.testing.assert_array_equal(f, f_ref)
        np.testing.assert_allclose(p, p_ref, rtol=1e-12, atol=1e-15 * p_ref.max())


def _lines_by_peak(p, contrast, neighbourhood):
    """The definition, one peak at a time: a peak's contrast is its density over the
    median of the mirrored spectrum within ``neighbourhood`` bins, its main lobe (2 bins
    either side) left out."""
    from scipy import signal

    pad = neighbourhood + 4
    mirrored = np.concatenate((p[pad:0:-1], p, p[-2 : -pad - 2 : -1]))
    lines, contrasts = [], []
    for q in signal.find_peaks(mirrored)[0]:
        k = q - pad
        if 0 <= k < p.size:
            around = np.concatenate(
                (mirrored[q - neighbourhood : q - 3], mirrored[q + 4 : q + neighbourhood + 1])
            )
            background = np.median(around)
            ratio = p[k] / background if background > 0 else np.inf
            if ratio >= contrast:
                lines.append(k)
                contrasts.append(ratio)
    return lines, contrasts


@pytest.mark.parametrize("n", [6, 40, 3000, 20000])
@pytest.mark.parametrize("neighbourhood", [3, 25])
def test_lines_are_the_peaks_whose_neighbourhood_median_they_exceed(n, neighbourhood):
    # all peaks' neighbourhood medians are taken at once (spectrum._backgrounds): the
    # lines and contrasts are the one-peak-at-a-time definition's, also for spectra with
    # planted lines, zeros and ties, and for one shorter than its mirrored padding
    import warnings

    from chaosmeas.analysis.spectrum import _lines

    rng = np.random.default_rng(n + neighbourhood)
    for kind in range(3):
        p = rng.exponential(1.0, n)
        p[rng.integers(0, n, 4)] *= 300.0
        if kind == 1:
            p[rng.random(n) < 0.3] = 0.0
        if kind == 2:
            p = np.round(p * 2.0) / 2.0
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # an empty neighbourhood's median
            lines, contrasts, in_line = _lines(p, 10.0, neighbourhood)
            expected, expected_contrasts = _lines_by_peak(p, 10.0, neighbourhood)
        assert lines == expected
        np.testing.assert_array_equal(contrasts, expected_contrasts)
        assert all(in_line[k] for k in lines)
        if n >= 3000 and kind == 0:
            assert len(lines) >= 3  # the planted lines are found
