"""Choice of the embedding delay T: autocorrelation first zero, guarded by the mutual
information.

Popp & Stelter (1990, section 5) take T at the first zero of the autocorrelation function
"to get linearly independent state vectors". That rule fails in two measured ways (see
:func:`estimate_delay`), so both candidates are computed: the ACF first zero and the first
minimum of the time-delayed mutual information (Fraser & Swinney 1986), and the choice and
its reason are reported.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import fft

from chaosmeas.analysis.embedding import as_series
from chaosmeas.errors import InputError

# The ACF zero is taken as implausible when it lies beyond this multiple of the MI minimum.
ACF_MI_RATIO = 3.0
# Lags beyond N / MAX_LAG_DIVISOR leave too few vectors for an m = 10 embedding.
MAX_LAG_DIVISOR = 20
# Mutual information is only searched for its first minimum up to this lag (O(N) per lag).
MI_MAX_LAG = 512
# ... and from at most this many samples (the first ones): its cost is O(N) per lag
MI_MAX_SAMPLES = 1 << 18
MIN_SAMPLES = 16
# The ACF zero must be a property of the signal, not of the record: it is compared over
# this many consecutive segments and called unstable when they disagree by more than
# SEGMENT_SPREAD (ratio of the largest to the smallest zero) or one of them has none.
N_SEGMENTS = 4
SEGMENT_SPREAD = 1.5


@dataclass(frozen=True)
class DelayEstimate:
    """The chosen delay and the evidence for it (ACF and MI curves for the report)."""

    samples: int
    method: str
    acf: np.ndarray
    acf_zero: float | None
    mutual_information: np.ndarray | None
    mi_minimum: int | None
    reason: str
    warnings: tuple[str, ...] = ()
    segment_zeros: tuple[float | None, ...] = ()  # ACF zero of each quarter of the record
    mi_lag_step: int = 1  # mutual_information[k] is at lag k * mi_lag_step samples


def _as_series(x) -> np.ndarray:
    x = as_series(x)
    if x.size < MIN_SAMPLES:
        raise InputError(
            f"series of {x.size} samples is too short to choose a delay; "
            f"give at least {MIN_SAMPLES} samples"
        )
    if np.ptp(x) == 0.0:
        raise InputError("series is constant: there is no signal to analyse")
    return x


def autocorrelation(x, max_lag: int | None = None) -> np.ndarray:
    """Biased autocorrelation estimate at lags 0..max_lag, normalised so acf[0] = 1.

    acf[k] = sum_i (x_i - mean)(x_{i+k} - mean) / sum_i (x_i - mean)^2, computed by FFT with
    zero padding to at least 2N so the circular correlation equals the linear one. The
    biased estimator (division by N, not N - k) keeps it positive semi-definite.
    """
    x = _as_series(x)
    n = x.size
    max_lag = n - 1 if max_lag is None else int(min(max_lag, n - 1))
    if max_lag < 1:
        raise InputError(f"max_lag must be at least 1, got {max_lag}")
    y = x - x.mean()
    size = fft.next_fast_len(2 * n, real=True)
    spectrum = fft.rfft(y, size)
    acov = fft.irfft(spectrum.real**2 + spectrum.imag**2, size)[: max_lag + 1]
    return acov / acov[0]


def acf_first_zero(acf) -> float | None:
    """First zero crossing of the ACF as a fractional lag (linear interpolation), or None."""
    acf = np.asarray(acf, dtype=np.float64)
    below = np.flatnonzero(acf <= 0.0)
    if below.size == 0 or below[0] == 0:
        return None
    k = int(below[0])
    a, b = acf[k - 1], acf[k]
    return float(k - 1 + a / (a - b))


def mutual_information(x, max_lag: int, n_bins: int | None = None) -> np.ndarray:
    """Time-delayed mutual information I(tau), tau = 0..max_lag, in nats.

    Fraser & Swinney (1986), with the fixed equal-width partition TISEAN's ``mutual``
    uses instead of their adaptive one: I(tau) = sum p_ab log(p_ab / (p_a p_b)) over the
    joint histogram of (x_t, x_{t+tau}); the marginals come from the same pairs, so
    I >= 0. ``n_bins`` defaults to 16 (TISEAN's default), fewer for short series so that
    the joint histogram has about 5 samples per cell or more.
    """
    x = _as_series(x)
    n = x.size
    max_lag = int(min(max_lag, n - 2))
    if n_bins is None:
        n_bins = int(np.clip(np.sqrt(n / 5.0), 4, 16))
    lo, hi = x.min(), x.max()
    cells = np.minimum(((x - lo) / (hi - lo) * n_bins).astype(np.int64), n_bins - 1)
    mi = np.empty(max_lag + 1)
    for tau in range(max_lag + 1):
        a, b = cells[: n - tau], cells[tau:]
        joint = np.bincount(a * n_bins + b, minlength=n_bins * n_bins).reshape(n_bins, n_bins)
        p_ab = joint / a.size
        p_a = p_ab.sum(axis=1, keepdims=True)
        p_b = p_ab.sum(axis=0, keepdims=True)
        nz = p_ab > 0
        mi[tau] = float(np.sum(p_ab[nz] * np.log(p_ab[nz] / (p_a @ p_b)[nz])))
    return mi


def first_minimum(values) -> int | None:
    """Index of the first local minimum (values[k-1] > values[k] <= values[k+1]), or None."""
    v = np.asarray(values, dtype=np.float64)
    k = np.flatnonzero((v[1:-1] < v[:-2]) & (v[1:-1] <= v[2:]))
    return int(k[0]) + 1 if k.size else None


def segment_acf_zeros(x, max_lag: int, n_segments: int = N_SEGMENTS) -> tuple:
    """ACF first zero of each of ``n_segments`` consecutive, equal parts of the series."""
    x = _as_series(x)
    length = x.size // n_segments
    zeros = []
    for k in range(n_segments):
        part = x[k * length : (k + 1) * length]
        zeros.append(acf_first_zero(autocorrelation(part, min(max_lag, length - 1))))
    return tuple(zeros)


def _zero_is_stable(zeros) -> bool:
    if any(z is None for z in zeros):
        return False
    return max(zeros) <= SEGMENT_SPREAD * min(zeros)


def estimate_delay(
    x, *, max_lag: int | None = None, user_delay: int | None = None
) -> DelayEstimate:
    """Delay T for the embedding: the paper's ACF-zero rule, guarded by the MI minimum.

    The rule, in order (evidence measured on these machines, see FIELD_NOTES):

    1. ``user_delay`` given: take it.
    2. Map-like or white series: when the ACF crosses zero before lag 1.5, or its lag-1
       value is inside the 2/sqrt(N) noise band, T = 1. (Henon: the ACF crosses zero before
       lag 1 while the MI minimum sits at 16-21 samples and wrecks the estimate.)
    3. Otherwise the ACF first zero z (interpolated, rounded) is the delay, as in
       Popp & Stelter (1990), unless it is implausible:

       - no zero up to ``max_lag`` (default N/20, beyond which an m = 10 embedding spans
         half the record), or
       - z beyond 3x the first minimum of the mutual information, or
       - z unstable: the zeros of the four quarters of the record differ by more than a
         factor 1.5, or one quarter has none.

       Then T = the first MI minimum, and a warning says why. (Lorenz x, dt = 0.01: on one
       trajectory the ACF zero was 72 samples for the first 5000 points and 544 for the
       first 20000, and ranged 45-275 over quarters of 5000-point records, while the MI
       minimum stayed at 16-19; on periodic and quasi-periodic signals the quarters agree
       to a fraction of a sample.)
    4. No MI minimum either: the ACF zero if there is one, else the lag where the ACF falls
       below 1/e, else T = 1; each with a warning.
    """
    x = _as_series(x)
    n = x.size
    if max_lag is None:
        max_lag = max(n // MAX_LAG_DIVISOR, 2)
    max_lag = int(min(max_lag, n - 2))
    if max_lag < 2:
        raise InputError(f"max_lag must be at least 2 samples, got {max_lag}")
    acf = autocorrelation(x, max_lag)
    zero = acf_first_zero(acf)
    # an oversampled record: the MI minimum lies beyond MI_MAX_LAG samples, so the MI is
    # computed on every step-th sample (lags in steps of ``step`` samples)
    step = 1 if zero is None or zero <= MI_MAX_LAG else int(np.ceil(zero / MI_MAX_LAG))
    coarse = x[::step][:MI_MAX_SAMPLES]
    mi = mutual_information(coarse, min(max_lag // step, MI_MAX_LAG, coarse.size - 2))
    mi_min = first_minimum(mi)
    mi_min = None if mi_min is None else int(mi_min * step)
    segments = segment_acf_zeros(x, max_lag) if n >= N_SEGMENTS * MIN_SAMPLES else ()

    def result(samples, method, reason, warnings=()):
        return DelayEstimate(
            samples=int(samples),
            method=method,
            acf=acf,
            acf_zero=zero,
            mutual_information=mi,
            mi_minimum=mi_min,
            mi_lag_step=step,
            reason=reason,
            warnings=tuple(warnings),
            segment_zeros=segments,
        )

    if user_delay is not None:
        if int(user_delay) != user_delay or user_delay < 1 or user_delay >= n:
            raise InputError(
                f"delay must be a whole number of samples between 1 and {n - 1}, got {user_delay!r}"
            )
        return result(user_delay, "user", f"delay {int(user_delay)} samples given by the user")

    noise_band = 2.0 / np.sqrt(n)
    if zero is not None and zero < 1.5:
        why = f"the autocorrelation crosses zero at lag {zero:.2f} < 1.5"
        return result(1, "acf_first_zero", f"{why}: map-like signal, delay 1 sample")
    if acf[1] < noise_band:
        why = (
            f"the lag-1 autocorrelation {acf[1]:.3f} is inside the noise band "
            f"2/sqrt(N) = {noise_band:.3f}"
        )
        return result(1, "acf_first_zero", f"{why}: white or map-like signal, delay 1 sample")

    doubts = []
    if zero is None:
        doubts.append(f"the autocorrelation has no zero up to lag {max_lag}")
    else:
        if mi_min is not None and zero > ACF_MI_RATIO * mi_min:
            doubts.append(
                f"the autocorrelation's first zero at lag {zero:.1f} samples lies beyond "
                f"{ACF_MI_RATIO:g}x the first mutual-information minimum ({mi_min} samples)"
            )
        if segments and not _zero_is_stable(segments):
            shown = ", ".join("none" if z is None else f"{z:.0f}" for z in segments)
            doubts.append(
                "the autocorrelation's first zero is unstable over quarters of the record "
                f"({shown} samples), as on lobe-switching flows"
            )
    if not doubts:
        return result(
            max(1, round(zero)),
            "acf_first_zero",
            f"first zero of the autocorrelation at lag {zero:.1f} (Popp & Stelter 1990)",
        )
    doubt = "; ".join(doubts)
    if mi_min is not None:
        return result(
            mi_min,
            "mutual_information_minimum",
            f"first minimum of the mutual information at lag {mi_min} (Fraser & Swinney "
            "1986), because the autocorrelation zero is implausible",
            [f"{doubt}: the delay is the first mutual-information minimum ({mi_min}) instead"],
        )
    if zero is not None:
        return result(
            max(1, round(zero)),
            "acf_first_zero",
            f"first zero of the autocorrelation at lag {zero:.1f}; the mutual information "
            f"has no minimum up to lag {mi.size - 1}",
            [f"{doubt}, and there is no mutual-information minimum to fall back on"],
        )
    decay = np.flatnonzero(acf < 1.0 / np.e)
    if decay.size:
        return result(
            decay[0],
            "acf_1_over_e",
            f"autocorrelation falls below 1/e at lag {decay[0]}",
            [
                f"{doubt} and the mutual information has no minimum up to lag "
                f"{mi.size - 1}; the delay is where the ACF falls below 1/e"
            ],
        )
    return result(
        1,
        "fallback",
        "no usable delay criterion; delay 1 sample",
        [
            f"the autocorrelation stays above 1/e up to lag {max_lag} and the mutual "
            "information has no minimum: the record is too short for its slowest motion"
        ],
    )
