"""Power spectrum and the evidence for a line spectrum (fig. 15b of Popp & Stelter 1990).

Periodic and quasi-periodic motion concentrates its power in a few spectral lines (a
fundamental with harmonics, or incommensurate frequencies and their combinations); chaos
and noise spread it over a continuum. A line is recognised by its *contrast*: the peak
density over the median density of the surrounding band. The share of power in lines is
then a robust number: ~1 for a limit cycle even with 20 % observational noise, 0 for the
broad low-frequency hump of the Lorenz x spectrum, and 0.8-0.85 for phase-coherent chaos
(Rössler, Mackey-Glass), whose sharp main peak sits on a broadband pedestal.

Measured on the reference systems (N = 10^4, defaults): line fraction 0.998 (van der Pol,
5 % noise), 0.96 (20 % noise), 1.0 (two-frequency torus), 0.85 (Rössler), 0.79
(Mackey-Glass), 0 (Hénon, Lorenz, AR(1), white and 1/f noise).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from chaosmeas.errors import InputError

__all__ = ["Spectrum", "power_spectrum"]

# Welch segments are at most this long (2^16 samples, 32769 bins): a long record gets
# more averaged segments, not a finer grid whose 10^6 bins and per-peak medians cost more
# than the rest of the analysis (10.5 s of 27 s for 10^7 samples)
MAX_SEGMENT = 1 << 16


@dataclass(frozen=True)
class Spectrum:
    """Welch power spectral density and its line content.

    ``frequencies`` in Hz when a sampling rate was given, else in cycles per sample.
    ``line_frequencies``/``line_contrasts``: the peaks whose density exceeds ``contrast``
    times the median of their neighbourhood, strongest first. ``line_fraction``: share of
    the (mean-free) power within the Hann main lobe of those lines. ``flatness``: Wiener
    entropy, geometric over arithmetic mean of the density (1 white noise, -> 0 lines).
    ``is_line_spectrum``: line_fraction >= the threshold used.
    """

    frequencies: np.ndarray
    power: np.ndarray
    line_frequencies: np.ndarray
    line_contrasts: np.ndarray
    line_fraction: float
    flatness: float
    is_line_spectrum: bool
    threshold: float
    resolution: float


def power_spectrum(
    x: np.ndarray,
    sampling_rate: float | None = None,
    *,
    segments: int = 4,
    contrast: float = 100.0,
    threshold: float = 0.95,
    neighbourhood: int = 25,
) -> Spectrum:
    """Welch (1967) estimate with Hann windows of length N/``segments`` (50 % overlap) and
    its line content.

    A peak is a line when its density is at least ``contrast`` (default 100, i.e. 20 dB)
    times the median density within ``neighbourhood`` bins on either side, excluding its
    own main lobe (the Hann main lobe is +-2 bins wide, so +-3 bins are excluded). The
    spectrum counts as a line spectrum when at least ``threshold`` of the power lies in
    lines. Four segments trade variance (about seven averaged periodograms) for a
    resolution fine enough to separate a line from a narrow chaotic peak. Segments are
    capped at ``MAX_SEGMENT`` samples: a record longer than 4 x 2^16 samples is averaged
    over more segments (resolution fs / 2^16, bounded work).
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or x.size < 64:
        raise InputError(
            f"a spectrum needs a one-dimensional series of at least 64 samples, got shape {x.shape}"
        )
    if not np.all(np.isfinite(x)):
        raise InputError("the series contains NaN or infinite values; remove or interpolate them")
    fs = 1.0 if sampling_rate is None else float(sampling_rate)
    nperseg = int(min(x.size, MAX_SEGMENT, max(64, x.size // max(1, int(segments)))))
    freqs, p = welch_in_blocks(x, fs, nperseg)
    total = float(p.sum())
    if total <= 0.0:
        raise InputError("the series has no power at non-zero frequency: it is constant")
    lines, contrasts, in_line = _lines(p, contrast, neighbourhood)
    order = np.argsort(contrasts)[::-1] if contrasts else np.zeros(0, dtype=int)
    line_fraction = float(p[in_line].sum() / total)
    positive = p[p > 0]
    flatness = float(np.exp(np.mean(np.log(positive))) / np.mean(p)) if positive.size else 0.0
    return Spectrum(
        frequencies=freqs,
        power=p,
        line_frequencies=freqs[np.asarray(lines, dtype=int)[order]] if lines else np.zeros(0),
        line_contrasts=np.asarray(contrasts, dtype=float)[order] if contrasts else np.zeros(0),
        line_fraction=line_fraction,
        flatness=flatness,
        is_line_spectrum=bool(line_fraction >= threshold),
        threshold=float(threshold),
        resolution=float(fs / nperseg),
    )


# segments transformed at once: bounds the memory of a long record's spectrum (scipy's
# welch windows and transforms every segment in one array: 10^8 samples, 2^16-sample
# segments, ~3000 segments, would take ~3 GB)
SEGMENTS_PER_BLOCK = 64

# spectral peaks whose neighbourhood medians are taken in one array operation
PEAKS_PER_BLOCK = 4096


def welch_in_blocks(x: np.ndarray, fs: float, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """Welch's average (Hann windows, 50 % overlap, constant detrend, density) over the
    segments of ``x``, ``SEGMENTS_PER_BLOCK`` segments at a time: the same mean as one
    :func:`scipy.signal.welch` call (segment starts are aligned), in bounded memory."""
    step = nperseg - nperseg // 2
    n_segments = (x.size - nperseg) // step + 1
    total = None
    for first in range(0, n_segments, SEGMENTS_PER_BLOCK):
        count = min(SEGMENTS_PER_BLOCK, n_segments - first)
        block = x[first * step : (first + count - 1) * step + nperseg]
        freqs, p = signal.welch(block, fs=fs, window="hann", nperseg=nperseg, detrend="constant")
        total = p * count if total is None else total + p * count
    return freqs, total / n_segments


def _backgrounds(mirrored, peaks, neighbourhood: int, half_lobe: int):
    """The median of each peak's 2 * ``neighbourhood`` + 1 bins, its own main lobe left
    out. When every peak's window lies inside ``mirrored`` all peaks are done at once, a
    block at a time (a Python loop over the peaks of a long record's spectrum took 0.37 s
    of a 10^7-sample analysis); when a window reaches past an end (a spectrum shorter than
    its mirrored padding) every peak keeps the loop's clipped (or wrapped) slices."""
    lo, hi = neighbourhood - half_lobe - 1, neighbourhood + half_lobe + 2
    background = np.empty(peaks.size)
    if peaks.size == 0:
        return background
    if peaks[0] < neighbourhood or peaks[-1] + neighbourhood >= mirrored.size:
        for i, q in enumerate(peaks):
            below = mirrored[q - neighbourhood : q - half_lobe - 1]
            above = mirrored[q + half_lobe + 2 : q + neighbourhood + 1]
            background[i] = np.median(np.concatenate((below, above)))
        return background
    windows = np.lib.stride_tricks.sliding_window_view(mirrored, 2 * neighbourhood + 1)
    keep = np.r_[0:lo, hi : 2 * neighbourhood + 1]
    for first in range(0, peaks.size, PEAKS_PER_BLOCK):
        rows = windows[peaks[first : first + PEAKS_PER_BLOCK] - neighbourhood]
        background[first : first + PEAKS_PER_BLOCK] = np.median(rows[:, keep], axis=1)
    return background


def _lines(p: np.ndarray, contrast: float, neighbourhood: int):
    """Bins of the peaks whose density is ``contrast`` times the median of their
    neighbourhood (own main lobe excluded), their contrasts, and the mask of their lobes.

    The one-sided density of a real series continues symmetrically past f = 0 and past
    the Nyquist frequency (P(-f) = P(f), P(fs/2 + f) = P(fs/2 - f)), so it is mirrored at
    both ends before peaks are searched: a line at f = 0 (a slow drift of the mean across
    segments, a constant part of a section) or at Nyquist (a period-2 alternation, all of
    whose power sits in the last bin) is found like any other, with a neighbourhood.
    """
    half_lobe = 2
    pad = neighbourhood + half_lobe + 2
    n = p.size
    mirrored = np.concatenate((p[pad:0:-1], p, p[-2 : -pad - 2 : -1]))
    peaks, _ = signal.find_peaks(mirrored)
    ks = peaks - pad
    inside = (ks >= 0) & (ks < n)
    peaks, ks = peaks[inside], ks[inside]
    background = _backgrounds(mirrored, peaks, neighbourhood, half_lobe)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratios = np.where(background > 0, p[ks] / background, np.inf)
    in_line = np.zeros(n, dtype=bool)
    found = ratios >= contrast
    lines = [int(k) for k in ks[found]]
    contrasts = [float(r) for r in ratios[found]]
    for k in lines:
        in_line[max(0, k - half_lobe) : k + half_lobe + 1] = True
    return lines, contrasts, in_line
