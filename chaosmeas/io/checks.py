"""Checks every reader's samples go through before they become a Series.

The format readers (:mod:`chaosmeas.io.read`, :mod:`chaosmeas.io.formats`) hand over a
:class:`RawSignal`: the samples of one signal as the file holds them, the time stamps if
any, the rate the file states and where each row sits in the file. The functions here
judge it, in the order :func:`chaosmeas.io.read.read_series` applies them: non-finite
samples, isolated spikes and dropouts (a robust quantile rule in the spirit of Hampel's
median/MAD filter), the time grid and the sampling rates, the signal's span, a trend.

Every refusal is an :class:`~chaosmeas.errors.InputError` naming the place in the file
and the option that accepts it (``--fill``, ``--resample``, ``--despike``, ``--detrend``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from chaosmeas.errors import InputError

#: Grid tolerance: a time column is uniform when every stamp lies within this fraction
#: of a step of the least-squares grid t0 + i*dt. Generous enough for stamps printed
#: with 5-6 significant digits, tight enough to catch a single dropped sample.
UNIFORM_TOLERANCE = 0.1

#: Two sampling rates (time column, metadata, --rate) agree within this relative error.
RATE_TOLERANCE = 1e-3

#: A linear fit explaining more than this fraction of the variance earns a warning.
TREND_WARNING_FRACTION = 0.25

#: Spikes: a sample outside the robust range [q_lo, q_hi] (the 0.5 % and 99.5 %
#: quantiles) widened by this many times its width on each side is an outlier ...
SPIKE_RANGE_FACTOR = 2.0
#: ... and an isolated one (a spike or dropout, not a burst of the signal) when it
#: belongs to a run of at most this many outlying samples ...
SPIKE_MAX_RUN = 3
#: ... and there are no more of them than this fraction of the record.
SPIKE_MAX_FRACTION = 0.01
#: A spike this many times the robust range is a dropout value (1e300, the full scale
#: of a lost speckle): with it the variance, the spectrum and the radii are the spike's,
#: so the record is refused unless --despike replaces it.
DROPOUT_FACTOR = 1e6

_CHUNK = 1 << 20  # samples per pass of the chunked loops (bounded temporaries)


@dataclass
class RawSignal:
    """One signal as a format reader found it, before the common checks.

    ``position`` names a row in messages ("line", "sample") and ``first_position`` is
    the number of row 0 in that naming. ``file_rate`` is the rate the file states (its
    header, metadata or waveform properties), ``file_rate_source`` says where.
    ``values`` may be integer PCM (with ``metadata["scale"]``) or float samples.
    """

    values: np.ndarray
    time: np.ndarray | None
    name: str
    position: str
    first_position: int
    unit: str | None = None
    file_rate: float | None = None
    file_rate_source: str | None = None
    metadata: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    def where(self, indices: np.ndarray, limit: int = 3) -> str:
        """``"lines 12, 40, 77, ..."``: rows of the file, as an editor numbers them."""
        shown = ", ".join(str(int(i) + self.first_position) for i in indices[:limit])
        more = ", ..." if len(indices) > limit else ""
        plural = "s" if len(indices) > 1 else ""
        return f"{self.position}{plural} {shown}{more}"


def check_rate_option(rate) -> float | None:
    """``--rate`` as a positive float of Hz, or None."""
    if rate is None:
        return None
    given = rate
    try:
        rate = float(rate)
    except (TypeError, ValueError):
        rate = float("nan")
    if not (math.isfinite(rate) and rate > 0):
        raise InputError(f"--rate must be a positive number of Hz, not {given!r}")
    return rate


def has_non_finite(values: np.ndarray) -> bool:
    """Whether any sample is NaN or Inf, checked chunk by chunk (integer samples never
    are): no full-size mask of a long record."""
    values = np.asarray(values)
    if values.dtype.kind in "biu":
        return False
    return any(not np.isfinite(values[a:b]).all() for a, b in _chunks(len(values)))


def handle_non_finite(raw: RawSignal, values, time, fill, warnings) -> tuple:
    """NaN/Inf samples and stamps: refused, or dropped or interpolated as ``fill`` says."""
    if not has_non_finite(values) and (time is None or not has_non_finite(time)):
        return values, time
    bad = ~np.isfinite(values)
    bad_time = np.zeros_like(bad) if time is None else ~np.isfinite(time)
    if bad_time.any() and fill != "drop":
        where = np.flatnonzero(bad_time)
        raise InputError(
            f"the time column has {len(where)} missing or non-finite stamps "
            f"({raw.where(where)}); repair the file or pass --fill drop"
        )
    if not bad.any() and not bad_time.any():
        return values, time
    where = np.flatnonzero(bad)
    n_nan = int(np.isnan(values).sum())
    n_inf = len(where) - n_nan
    counts = " and ".join(
        part
        for part in (
            f"{n_nan} {'NaN/empty' if raw.position == 'line' else 'NaN'}" if n_nan else "",
            f"{n_inf} Inf" if n_inf else "",
        )
        if part
    )
    if fill is None:
        raise InputError(
            f"the signal {raw.name} has {counts} values (first at {raw.where(where)}); "
            "repair the file or pass --fill interpolate or --fill drop"
        )
    if fill == "drop":
        keep = ~(bad | bad_time)
        if not keep.any():
            raise InputError(f"the signal {raw.name} has no finite values at all; check the file")
        dropped = int((~keep).sum())
        warnings.append(
            f"dropped {dropped} rows with NaN/Inf ({raw.where(np.flatnonzero(~keep))}); "
            + (
                "the time column now has gaps"
                if time is not None
                else "later samples move earlier in time"
            )
        )
        return values[keep], (None if time is None else time[keep])
    # interpolate: linear in the sample index (uniform grid) or in time, inside the record;
    # leading and trailing gaps have no neighbour on one side and are cut off
    good = np.flatnonzero(~bad)
    if len(good) < 2:
        raise InputError(f"the signal {raw.name} has fewer than 2 finite values; check the file")
    first, last = good[0], good[-1]
    axis = np.arange(len(values), dtype=np.float64) if time is None else time
    filled = values.copy()
    filled[bad] = np.interp(axis[bad], axis[good], values[good])
    n_cut = first + (len(values) - 1 - last)
    warnings.append(
        f"interpolated {len(where) - n_cut} NaN/Inf values linearly ({raw.where(where)})"
        + (f" and cut {n_cut} at the ends" if n_cut else "")
    )
    filled = filled[first : last + 1]
    return filled, (None if time is None else time[first : last + 1])


def check_time(
    raw: RawSignal, time, values, resample, warnings
) -> tuple[float, np.ndarray, np.ndarray]:
    steps = np.diff(time)
    if np.any(steps <= 0):
        k = int(np.flatnonzero(steps <= 0)[0])
        line_a = k + raw.first_position
        kind = "duplicate" if steps[k] == 0 else "decreasing"
        advice = (
            "remove the repeated rows"
            if kind == "duplicate"
            else "sort the rows or split merged recordings"
        )
        raise InputError(
            f"{kind} time stamps: lines {line_a} and {line_a + 1} hold {time[k]:.9g} s and "
            f"{time[k + 1]:.9g} s; {advice}"
        )
    n = len(time)
    index = np.arange(n, dtype=np.float64)
    dt, t0 = np.polyfit(index, time, 1)
    residual = np.abs(time - (t0 + dt * index))
    worst = int(np.argmax(residual))
    if residual[worst] <= UNIFORM_TOLERANCE * dt:
        return tidy_rate(1.0 / dt), time, values
    median_step = float(np.median(steps))
    k = int(np.argmax(np.abs(steps - median_step)))
    description = (
        f"the step between lines {k + raw.first_position} and {k + raw.first_position + 1} is "
        f"{steps[k]:.6g} s against a typical {median_step:.6g} s"
    )
    if not resample:
        raise InputError(
            f"irregular sampling: {description}; pass --resample to interpolate onto a "
            "uniform grid, or repair the gaps"
        )
    # the grid step: count every step in whole typical steps (a gap of two samples is
    # two), then fit the stamps against that count; unlike the median step this is
    # unbiased under jitter, and unlike the mean step it is not lengthened by gaps
    counts = np.maximum(1.0, np.round(steps / median_step))
    ticks = np.concatenate(([0.0], np.cumsum(counts)))
    step = float(np.polyfit(ticks, time, 1)[0])
    n_new = math.floor((time[-1] - time[0]) / step * (1 + 1e-12)) + 1
    if not n_new <= 1.5 * n:
        # a grid mostly made of interpolated points would be invented data (and a huge
        # span from one wild stamp would exhaust memory)
        raise InputError(
            f"irregular sampling ({description}) with gaps so large that resampling would "
            f"turn {n} samples into {n_new:.3g}; cut the record at the gaps instead"
        )
    grid = time[0] + step * np.arange(n_new)
    resampled = np.interp(grid, time, values)
    warnings.append(
        f"irregular sampling ({description}): resampled linearly onto a uniform grid of "
        f"{step:.6g} s ({n} -> {n_new} samples)"
    )
    return tidy_rate(1.0 / step), grid, resampled


def tidy_rate(rate: float) -> float:
    # 1/dt of printed stamps gives 5000.000000000001 Hz; 12 digits are more than enough
    return float(f"{rate:.12g}")


def reconcile_rates(raw: RawSignal, time_rate, rate, warnings) -> tuple[float | None, str | None]:
    file_rate, file_source = raw.file_rate, raw.file_rate_source
    if time_rate is not None and file_rate is not None:
        if abs(time_rate - file_rate) > RATE_TOLERANCE * file_rate:
            raise InputError(
                f"conflicting sampling rates: the time column gives {time_rate:.6g} Hz but the "
                f"{file_source} says {file_rate:g} Hz; correct the metadata or the time column"
            )
    if rate is not None:
        if time_rate is not None and abs(time_rate - rate) > RATE_TOLERANCE * rate:
            raise InputError(
                f"conflicting sampling rates: --rate {rate:g} Hz but the time column gives "
                f"{time_rate:.6g} Hz; drop --rate or choose the right file"
            )
        if file_rate is not None and abs(file_rate - rate) > RATE_TOLERANCE * rate:
            warnings.append(f"--rate {rate:g} Hz overrides the {file_source} ({file_rate:g} Hz)")
        return rate, "--rate"
    if time_rate is not None:
        return float(time_rate), "time column"
    if file_rate is not None:
        return float(file_rate), file_source
    return None, None


def agree_file_rates(
    rates: list[tuple[str, float]] | tuple, name: str
) -> tuple[float | None, str | None]:
    if not rates:
        return None, None
    source, value = rates[0]
    for other_source, other in rates[1:]:
        if abs(other - value) > RATE_TOLERANCE * value:
            raise InputError(
                f"{name} states two sampling rates: '{source}' ({value:g} Hz) and "
                f"'{other_source}' ({other:g} Hz); correct the metadata or pass --rate"
            )
    return value, f"metadata '{source}'"


def check_span(raw: RawSignal, values: np.ndarray) -> None:
    """Refuse a constant signal, one below the float64 resolution or beyond its range."""
    with np.errstate(over="ignore", invalid="ignore"):
        high, low = float(np.max(values)), float(np.min(values))
        span = high - low
    if not math.isfinite(span):
        raise InputError(
            f"the signal {raw.name} spans more than the float64 range ({low:g} to "
            f"{high:g}); rescale the data at the source"
        )
    if span == 0.0:
        what = "all zero" if high == 0 else f"constant at {high:g}"
        raise InputError(
            f"the signal {raw.name} is {what}: there is nothing to analyse; check the "
            "sensor, the gain or the chosen --column/--channel"
        )
    if span <= 64 * np.finfo(np.float64).eps * max(abs(high), abs(low)):
        # a few float64 ulps of the level: rounding noise, not a measured signal
        raise InputError(
            f"the signal {raw.name} varies only by {span:g} around {low:g} "
            "(below the float64 resolution): remove the offset at the source or check the sensor"
        )


def _chunks(n: int):
    for start in range(0, n, _CHUNK):
        yield start, min(n, start + _CHUNK)


def linear_trend_fraction(values: np.ndarray) -> float:
    """Fraction of the variance a least-squares straight line explains (R^2).

    Two chunked passes (mean, then centred sums), so a 10^8-sample record needs no
    full-size temporaries; scaled by the largest magnitude, so nothing overflows.
    """
    n = len(values)
    if n < 3:
        return 0.0
    scale = max(abs(float(np.max(values))), abs(float(np.min(values))))
    if scale == 0.0:
        return 0.0
    mean = sum(float(np.sum(values[a:b], dtype=np.float64)) / scale for a, b in _chunks(n)) / n
    centre = (n - 1) / 2.0
    total = cross = 0.0
    local = np.arange(min(n, _CHUNK), dtype=np.float64)  # index within a chunk
    for a, b in _chunks(n):
        x = np.divide(values[a:b], scale, dtype=np.float64)
        x -= mean
        # einsum, not BLAS dot: single-threaded, and not slowed by BLAS threads on a
        # loaded machine (5x measured)
        total += float(np.einsum("i,i->", x, x))
        # sum (i - centre) x_i over the chunk, with i = a + j
        cross += float(np.einsum("i,i->", local[: b - a], x)) + (a - centre) * float(np.sum(x))
    if total == 0.0:
        return 0.0
    index_sum = n * (n * n - 1) / 12.0  # sum of (i - centre)^2
    return min(1.0, cross * cross / index_sum / total)


def remove_trend(
    raw: RawSignal, values: np.ndarray, *, in_place: bool = False
) -> tuple[np.ndarray, dict]:
    """``--detrend``: the values minus their least-squares line, and the line.

    The line from chunked sums (slope = sum (i - c)(x - mean) / sum (i - c)^2 with c the
    mid index), subtracted chunk by chunk; ``in_place`` subtracts it from ``values``
    itself (a float64 array the caller owns) instead of a copy.
    """
    n = len(values)
    detrended = values if in_place else np.array(values, dtype=np.float64)
    centre = (n - 1) / 2.0
    mean = sum(float(np.sum(detrended[a:b], dtype=np.float64)) for a, b in _chunks(n)) / n
    cross = sum(
        float((np.arange(a, b, dtype=np.float64) - centre) @ (detrended[a:b] - mean))
        for a, b in _chunks(n)
    )
    slope = cross / (n * (n * n - 1) / 12.0) if n > 1 else 0.0
    intercept = mean - slope * centre
    for a, b in _chunks(n):
        detrended[a:b] -= slope * np.arange(a, b, dtype=np.float64) + intercept
    if float(np.ptp(detrended)) == 0.0:
        raise InputError(
            f"the signal {raw.name} is a straight line: after --detrend nothing is left"
        )
    return detrended, {"slope_per_sample": float(slope), "intercept": float(intercept)}


@dataclass(frozen=True)
class Spikes:
    """Isolated outliers of a record (spikes, vibrometer dropouts).

    ``indices`` are 0-based sample positions; ``sizes`` each spike minus the median of
    its neighbours, in signal units; ``spread`` the robust range they are judged by
    (the width of the 0.5 %-99.5 % quantile range).
    """

    indices: np.ndarray
    sizes: np.ndarray
    spread: float

    def __len__(self) -> int:
        return int(self.indices.size)

    @property
    def largest_ratio(self) -> float:
        """The largest spike in units of the robust range."""
        if not len(self):
            return 0.0
        if self.spread == 0:
            return math.inf
        return float(np.max(np.abs(self.sizes))) / self.spread

    def describe(self, raw: RawSignal) -> str:
        """``"3 isolated spikes or dropouts (lines 12, 40, 77; size +401, ...)"``"""
        order = np.sort(np.argsort(-np.abs(self.sizes))[:3])
        sizes = ", ".join(f"{self.sizes[k]:+.3g}" for k in order)
        more = ", ..." if len(self) > 3 else ""
        unit = f" {raw.unit}" if raw.unit else ""
        plural = "s" if len(self) > 1 else ""
        return (
            f"{len(self)} isolated spike{plural} or dropout{plural} ({raw.where(self.indices)}; "
            f"size {sizes}{more}{unit}; up to {self.largest_ratio:.3g} times the signal's "
            "0.5-99.5 % range)"
        )

    def as_dict(self, raw: RawSignal, replaced: bool) -> dict:
        """For the metadata: count, first positions (rows of the file), sizes."""
        return {
            "count": len(self),
            "positions": [int(i) + raw.first_position for i in self.indices[:50]],
            "position": raw.position,
            "sizes": [float(s) for s in self.sizes[:50]],
            "robust_range": self.spread,
            "replaced": replaced,
        }


def find_spikes(values: np.ndarray) -> Spikes:
    """Isolated outliers by a robust rule in the spirit of Hampel's filter (Hampel 1974;
    Pearson et al., "Generalized Hampel filters", EURASIP J. Adv. Signal Process. 2016).

    A sample is an outlier when it lies outside the record's robust range (0.5 % to
    99.5 % quantiles) widened by :data:`SPIKE_RANGE_FACTOR` times its width on each
    side, and isolated when its run of outliers is at most :data:`SPIKE_MAX_RUN` long;
    more than :data:`SPIKE_MAX_FRACTION` of such samples are the signal itself (bursts,
    heavy tails), not spikes. Each spike's size is measured from the median of its
    unflagged neighbours (the Hampel window, 4 on each side). The quantiles come from at
    most ~2e5 evenly strided samples and the outliers from chunked comparisons: no
    full-size copy of a long record.
    """
    n = len(values)
    empty = Spikes(np.zeros(0, np.int64), np.zeros(0), 0.0)
    if n < 20:
        return empty
    stride = max(1, n // 200_000)
    sample = np.asarray(values[::stride], dtype=np.float64)
    # Python floats: near the float64 range the bounds below go to +-inf (no spike can lie
    # beyond them) without numpy's overflow warning
    low, high = (float(v) for v in np.quantile(sample, [0.005, 0.995]))
    spread = high - low
    if not math.isfinite(spread):
        return empty
    lower = low - SPIKE_RANGE_FACTOR * spread
    upper = high + SPIKE_RANGE_FACTOR * spread
    found = [
        np.flatnonzero((values[a:b] < lower) | (values[a:b] > upper)) + a for a, b in _chunks(n)
    ]
    outliers = np.concatenate(found)
    if outliers.size == 0 or outliers.size > SPIKE_MAX_FRACTION * n:
        return empty
    # runs of consecutive outliers; only short ones are isolated spikes
    runs = np.split(outliers, np.flatnonzero(np.diff(outliers) != 1) + 1)
    isolated = [run for run in runs if run.size <= SPIKE_MAX_RUN]
    if not isolated:
        return empty
    indices = np.concatenate(isolated).astype(np.int64)
    sizes = np.empty(indices.size)
    for k, i in enumerate(indices):
        window = np.arange(max(0, i - 4), min(n, i + 5))
        window = window[~np.isin(window, outliers)]
        level = float(np.median(values[window])) if window.size else float(np.median(sample))
        sizes[k] = float(values[i]) - level
    return Spikes(indices, sizes, spread)


def replace_spikes(values: np.ndarray, spikes: Spikes, *, in_place: bool = False) -> np.ndarray:
    """``--despike``: each spike replaced by linear interpolation between its good
    neighbours (in the sample index; at the ends, the nearest good sample).

    Only the spikes' neighbourhoods are looked at (no full-size mask); ``in_place``
    replaces them in ``values`` itself (a float64 array the caller owns).
    """
    values = values if in_place else np.array(values, dtype=np.float64)
    n = len(values)
    bad = set(int(i) for i in spikes.indices)
    replaced = np.empty(len(spikes))
    for k, i in enumerate(spikes.indices):
        left = next((j for j in range(i - 1, -1, -1) if j not in bad), None)
        right = next((j for j in range(i + 1, n) if j not in bad), None)
        if left is None and right is None:
            replaced[k] = values[i]
        elif left is None:
            replaced[k] = values[right]
        elif right is None:
            replaced[k] = values[left]
        else:
            w = (i - left) / (right - left)
            replaced[k] = (1 - w) * values[left] + w * values[right]
    values[spikes.indices] = replaced
    return values
