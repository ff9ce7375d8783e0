"""The panels of the report: the evidence of figure 15 of Popp & Stelter (1990) and the
pictures behind every number of the verdict.

Figure 15 shows, for a measured signal, (a) the phase plane, (b) the frequency spectrum,
(c) the autocorrelation function, (d) the pseudo-state space z(t) against z(t+T) and (e)
the correlation integrals log C(r) against log r for m = 1..M. The decisive panel comes
first: the local slopes d log C / d log r against r for every m, with the plateau, its
uncertainty band and the noise level (section 5 of the paper: a plateau shared by the top
dimensions is an attractor, slopes that keep growing with m are noise). The details
follow: D2 against m with error bars, the divergence curve behind the Lyapunov exponent
(eq. (22); Rosenstein et al. 1993) with its fitted line, the surrogate statistic of the
data against the surrogates' distribution (Theiler et al. 1992).

Each panel is one function ``(analysis, series) -> Figure | None`` (None: nothing to draw,
e.g. no surrogate test was run) and one row of :data:`PANELS`. Every axis carries the unit
of the file, or says "arbitrary units". All panels share one size, so a grid of them is
aligned. Matplotlib is used through its object API on the Agg canvas: no pyplot state.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chaosmeas.analysis.format import (
    duration,
    number,
    percent,
    squared_unit,
    to_resolution,
    unit_label,
    with_uncertainty,
)
from chaosmeas.analysis.recurrence import (
    STANDARD_RATE,
    STANDARD_WINDOW,
    standard_dimension,
    standard_window,
)
from chaosmeas.io import Series

__all__ = ["DECISIVE_SIZE", "DPI", "PANELS", "PANEL_SIZE", "Panel", "draw", "time_scale"]

DPI = 150  # pixels per inch of the PNGs; the HTML shows them at 96 CSS px per inch
PANEL_SIZE = (6.0, 4.0)  # inches, every panel: an aligned grid
DECISIVE_SIZE = (8.0, 4.6)  # inches, the decisive panel: room for its legend beside it
PLOT_POINTS = 20_000  # the line plots show at most this many samples
ZOOM_PERIODS = 5  # the zoomed time history shows about this many periods


@dataclass(frozen=True)
class Panel:
    """One picture of the report: file name, caption, section and how to draw it."""

    name: str
    caption: str
    section: str  # "decisive", "figure 15" or "details"
    draw: Callable


# ----------------------------------------------------------------------------------------
# units and axes


def time_scale(seconds: float) -> tuple[float, str]:
    """(factor, unit) to show times up to ``seconds``: s, ms or µs."""
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("µs", 1e-6)):
        if abs(seconds) >= scale or unit == "µs":
            return 1.0 / scale, unit
    raise AssertionError  # pragma: no cover


def _unit(series: Series | None) -> str:
    # no series (an Analysis shown on its own in Jupyter): arbitrary units
    return unit_label(getattr(series, "unit", None))


def _signal_label(series: Series, what: str = "z(t)") -> str:
    return f"{what} [{_unit(series)}]"


def _times(series: Series) -> tuple[np.ndarray, str]:
    """Sample times in a readable unit, or sample numbers when the rate is unknown."""
    n = len(series)
    if series.time is None and series.sampling_rate is None:
        return np.arange(n, dtype=np.float64), "sample number"
    t = series.time if series.time is not None else np.arange(n) / series.sampling_rate
    factor, unit = time_scale(float(t[-1] - t[0]) if n > 1 else 1.0)
    return np.asarray(t) * factor, f"t [{unit}]"


def _figure(size: tuple[float, float] = PANEL_SIZE):
    from matplotlib.figure import Figure

    figure = Figure(figsize=size, dpi=DPI, layout="constrained")
    return figure, figure.add_subplot()


def _delay_text(analysis, series: Series) -> str:
    samples = int(analysis.delay.samples)
    text = f"T = {samples} sample{'s' if samples != 1 else ''}"
    if series.sampling_rate:
        text += f" = {duration(samples / series.sampling_rate)}"
    return text


def _dominant_period(analysis, series: Series) -> float | None:
    """Period in samples of the strongest spectral line, else four ACF first zeros (a
    quarter period for a sine), else None."""
    lines = np.asarray(getattr(analysis.spectrum, "line_frequencies", ()), dtype=float)
    if lines.size and lines[0] > 0:
        per_sample = lines[0] / series.sampling_rate if series.sampling_rate else lines[0]
        return 1.0 / per_sample
    zero = getattr(analysis.delay, "acf_zero", None)
    if zero is not None and np.isfinite(zero) and zero > 0:
        return 4.0 * float(zero)
    return None


# ----------------------------------------------------------------------------------------
# the decisive panel


def local_slopes_panel(analysis, series: Series):
    """Local slopes d log C / d log r against r for every m; the plateau (scaling region
    shaded, D2 with its ±1 sigma band across it) and the noise level when it is known."""
    figure, ax = _figure(DECISIVE_SIZE)
    dimension = analysis.dimension
    r = np.exp(np.asarray(dimension.log_r))  # dimension.py works in natural logs
    slopes = np.asarray(dimension.local_slopes)
    colours = _colours(len(dimension.dimensions))
    for colour, m, row in zip(colours, dimension.dimensions, slopes):
        ax.plot(r, row, lw=1.0, color=colour, label=f"m = {int(m)}")
    ax.set_xscale("log")
    region = dimension.scaling_region
    if region is not None:
        ax.axvspan(*region, color="C1", alpha=0.15, label="scaling region")
        if dimension.value is not None:
            unc = dimension.uncertainty or 0.0
            ax.fill_between(
                region, dimension.value - unc, dimension.value + unc, color="k", alpha=0.2,
                lw=0, label="D2 ± 1σ",
            )  # fmt: skip
            ax.hlines(
                dimension.value, *region, color="k", lw=1.5,
                label=f"D2 = {with_uncertainty(dimension.value, dimension.uncertainty)}",
            )  # fmt: skip
    noise = getattr(analysis, "noise_level", None)
    if noise is not None and np.isfinite(noise) and noise > 0:
        ax.axvline(float(noise), color="C3", lw=1.2, ls="--", label="noise level")
    ax.set(xlabel=f"r [{_unit(series)}]", ylabel="local slope d ln C / d ln r (dimensionless)")
    if slopes.size and np.isfinite(slopes).any():
        top = float(np.nanmax(slopes))
        ax.set_ylim(0.0, max(1.0, min(top, 1.2 * max(dimension.dimensions))) * 1.05)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.set_title(
        "slopes that keep growing with m: noise; a shared plateau: an attractor", fontsize=8
    )
    return figure


# ----------------------------------------------------------------------------------------
# figure 15 and the time history


def time_history_panel(analysis, series: Series):
    """The whole record (every k-th sample beyond PLOT_POINTS)."""
    figure, ax = _figure()
    t, label = _times(series)
    step = max(1, len(series) // PLOT_POINTS)
    ax.plot(t[::step], series.values[::step], lw=0.5)
    ax.set(xlabel=label, ylabel=_signal_label(series))
    title = f"{len(series)} samples"
    if step > 1:
        title += f", every {step}th shown"
    ax.set_title(title, fontsize=8)
    return figure


def time_zoom_panel(analysis, series: Series):
    """A few periods of the start of the record, samples marked: what one cycle looks like."""
    figure, ax = _figure()
    period = _dominant_period(analysis, series)
    n = len(series)
    count = n if period is None else int(min(n, max(50, round(ZOOM_PERIODS * period))))
    t, label = _times(series)
    if series.sampling_rate and count < n:
        factor, unit = time_scale(count / series.sampling_rate)
        t = (np.arange(n) / series.sampling_rate) * factor
        label = f"t [{unit}]"
    ax.plot(t[:count], series.values[:count], lw=0.8, marker=".", ms=2.0)
    ax.set(xlabel=label, ylabel=_signal_label(series))
    if period is not None and series.sampling_rate:
        ax.set_title(
            f"the first {count} samples: ~{ZOOM_PERIODS} periods of "
            f"{duration(period / series.sampling_rate)}", fontsize=8,
        )  # fmt: skip
    else:
        ax.set_title(f"the first {count} samples", fontsize=8)
    return figure


def phase_plane_panel(analysis, series: Series):
    """Fig. 15a: z against its derivative (central differences of the samples)."""
    figure, ax = _figure()
    spacing = 1.0 / series.sampling_rate if series.sampling_rate else 1.0
    derivative = np.gradient(series.values, spacing)
    per = "/s" if series.sampling_rate else " per sample"
    step = max(1, len(series) // PLOT_POINTS)
    ax.plot(series.values[::step], derivative[::step], lw=0.4)
    unit = _unit(series)
    ax.set(xlabel=_signal_label(series), ylabel=f"dz/dt [{unit}{per}]")
    return figure


def spectrum_data(analysis, series: Series) -> tuple[np.ndarray, np.ndarray, str]:
    """Frequencies, power spectral density and the frequency unit (Hz or cycles/sample)."""
    spectrum = analysis.spectrum
    frequencies = np.asarray(getattr(spectrum, "frequencies", ()), dtype=float)
    power = np.asarray(getattr(spectrum, "power", ()), dtype=float)
    if frequencies.size == 0 or frequencies.size != power.size:
        from scipy.signal import welch

        fs = series.sampling_rate or 1.0
        frequencies, power = welch(series.values, fs=fs, nperseg=min(len(series), 4096))
    return frequencies, power, "Hz" if series.sampling_rate else "cycles/sample"


def spectrum_panel(analysis, series: Series):
    """Fig. 15b: Welch power spectral density, the spectral lines marked and labelled."""
    figure, ax = _figure()
    frequencies, power, f_unit = spectrum_data(analysis, series)
    keep = (frequencies > 0) & (power > 0)
    ax.semilogy(frequencies[keep], power[keep], lw=0.7)
    lines = np.asarray(getattr(analysis.spectrum, "line_frequencies", ()), dtype=float)
    for f in lines[:6]:
        k = int(np.argmin(np.abs(frequencies - f)))
        ax.plot(f, power[k], "v", color="C3", ms=5)
        text = to_resolution(f, float(getattr(analysis.spectrum, "resolution", np.nan)))
        ax.annotate(text, (f, power[k]), xytext=(0, 6), textcoords="offset points",
                    ha="center", fontsize=7, color="C3")  # fmt: skip
    density = f"{squared_unit(series.unit)}/{'Hz' if series.sampling_rate else '(cycles/sample)'}"
    ax.set(xlabel=f"f [{f_unit}]", ylabel=f"power spectral density [{density}]")
    fraction = getattr(analysis.spectrum, "line_fraction", None)
    if fraction is not None:
        ax.set_title(f"{percent(fraction)} of the power in {lines.size} narrow lines", fontsize=8)
    return figure


def autocorrelation_panel(analysis, series: Series):
    """Fig. 15c: the autocorrelation function with the chosen delay T and the first zero."""
    figure, ax = _figure()
    delay = analysis.delay
    acf = np.asarray(delay.acf)
    if series.sampling_rate:
        factor, unit = time_scale(acf.size / series.sampling_rate)
        scale, label = factor / series.sampling_rate, f"lag [{unit}]"
    else:
        scale, label = 1.0, "lag [samples]"
    ax.plot(np.arange(acf.size) * scale, acf, lw=0.8)
    ax.axhline(0.0, color="0.6", lw=0.5)
    ax.axvline(delay.samples * scale, color="C3", lw=1.0, label=_delay_text(analysis, series))
    zero = getattr(delay, "acf_zero", None)
    if zero is not None and np.isfinite(zero) and abs(zero - delay.samples) > 0.5:
        ax.axvline(zero * scale, color="C2", lw=0.8, ls="--", label="first zero of the ACF")
    ax.set(xlabel=label, ylabel="autocorrelation (dimensionless)")
    ax.legend(fontsize=8)
    return figure


def pseudo_state_panel(analysis, series: Series):
    """Fig. 15d: the first two coordinates of the pseudo-state space, z(t) against z(t+T)."""
    figure, ax = _figure()
    delay = int(analysis.delay.samples)
    x = series.values
    step = max(1, (len(x) - delay) // PLOT_POINTS)
    ax.plot(x[:-delay:step] if delay else x[::step], x[delay::step], ".", ms=1.0)
    ax.set(xlabel=_signal_label(series), ylabel=_signal_label(series, "z(t + T)"))
    ax.set_title(_delay_text(analysis, series), fontsize=8)
    return figure


def correlation_integral_panel(analysis, series: Series):
    """Fig. 15e: correlation integrals C(r) against r, log-log, for m = 1..M."""
    figure, ax = _figure()
    correlation = analysis.correlation
    radii = np.asarray(correlation.radii)
    for colour, m, row in zip(
        _colours(len(correlation.dimensions)), correlation.dimensions, np.asarray(correlation.C)
    ):
        keep = row > 0  # C(r) = 0 has no logarithm: those radii are not drawn
        ax.loglog(radii[keep], row[keep], lw=0.9, color=colour, label=f"m = {int(m)}")
    region = analysis.dimension.scaling_region
    if region is not None:
        ax.axvspan(*region, color="C1", alpha=0.15, label="scaling region")
    ax.set(xlabel=f"r [{_unit(series)}]", ylabel="correlation integral C(r) (dimensionless)")
    ax.legend(fontsize=7, ncols=2)
    return figure


# ----------------------------------------------------------------------------------------
# details


def dimension_panel(analysis, series: Series):
    """Correlation exponent against m with its spread over the scaling region (±1 sigma)."""
    figure, ax = _figure()
    dimension = analysis.dimension
    m = np.asarray(dimension.dimensions)
    values = np.asarray(dimension.by_dimension, dtype=np.float64)
    errors = np.asarray(dimension.by_dimension_uncertainty, dtype=np.float64)
    if values.size == m.size:
        ax.errorbar(
            m, values, yerr=errors if errors.size == m.size else None, fmt="o-", ms=4,
            capsize=3, label="slope over the scaling region ± 1σ",
        )  # fmt: skip
    ax.plot(m, m, color="0.6", lw=0.8, ls=":", label="noise: slope = m")
    if dimension.value is not None:
        text = with_uncertainty(dimension.value, dimension.uncertainty)
        ax.axhline(dimension.value, color="k", lw=0.8, ls="--", label=f"D2 = {text}")
    ax.set(xlabel="embedding dimension m", ylabel="correlation exponent ν (dimensionless)")
    ax.legend(fontsize=8)
    return figure


def _embedding_curves(embedding) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
    """(m, E1, E2, FNN fraction or None) of an embedding-dimension result: fields ``m``,
    ``e1``, ``e2`` (or ``dimensions``, ``E1``, ``E2`` of a
    :class:`~chaosmeas.analysis.embedding_dimension.CaoEstimate`) and optionally ``fnn``
    (an array over ``m``, or an object with ``dimensions`` and ``fraction``, as
    :class:`~chaosmeas.analysis.embedding_dimension.FalseNeighbours`)."""

    def field(name: str, other: str) -> np.ndarray:
        value = getattr(embedding, name, None)
        return np.asarray(getattr(embedding, other) if value is None else value, dtype=float)

    m, e1, e2 = field("m", "dimensions"), field("e1", "E1"), field("e2", "E2")
    fnn = getattr(embedding, "fnn", None)
    if fnn is not None and hasattr(fnn, "fraction"):
        fnn = np.interp(m, np.asarray(fnn.dimensions, float), np.asarray(fnn.fraction, float),
                        left=np.nan, right=np.nan)  # fmt: skip
    elif fnn is not None:
        fnn = np.asarray(fnn, dtype=float)
        if fnn.size != m.size:
            fnn = None
    return m, e1, e2, fnn


def embedding_dimension_panel(analysis, series: Series):
    """Cao's E1(m) and E2(m) (Physica D 110, 43 (1997), eqs. (3) and (5)) and the fraction of
    false nearest neighbours (Kennel, Brown & Abarbanel, PRA 45, 3403 (1992)) against m,
    beside the slopes against m: E1 saturating near 1 marks the embedding dimension, E2 = 1
    at every m marks noise. Draws ``analysis.embedding`` (computed by the pipeline, not
    here); None when the analysis has none."""
    embedding = getattr(analysis, "embedding", None)
    if embedding is None:
        return None
    m, e1, e2, fnn = _embedding_curves(embedding)
    if m.size == 0 or e1.size != m.size or e2.size != m.size:
        return None
    figure, ax = _figure()
    ax.axhline(1.0, color="0.6", lw=0.8, ls=":", label="1: E1 saturated; E2 of noise")
    ax.plot(m, e1, "o-", ms=4, label="Cao E1(m)")
    ax.plot(m, e2, "s--", ms=4, label="Cao E2(m)")
    if fnn is not None:
        ax.plot(m, fnn, "^-", ms=4, color="C3", label="false nearest neighbours (fraction)")
    chosen = getattr(embedding, "embedding_dimension", None)
    if chosen is not None:
        ax.axvline(float(chosen), color="k", lw=0.8, ls="--", label=f"embedding m = {int(chosen)}")
    deviation = float(np.nanmax(np.abs(1.0 - e2))) if np.isfinite(e2).any() else float("nan")
    ax.set_title(f"max |1 - E2| = {number(deviation, 2)} (about 0 for noise)", fontsize=8)
    ax.set(xlabel="embedding dimension m", ylabel="E1, E2, FNN fraction (dimensionless)")
    ax.set_xticks(m)
    ax.set_ylim(bottom=0.0)
    ax.legend(fontsize=7)
    return figure


def recurrence_window(analysis, series: Series) -> tuple[np.ndarray, int, int, int] | None:
    """The record the analysis' RQA was computed on (denoised when the analysis denoised
    it, thinned by its stride), cut to the standard window: (window, m, delay, number of
    delay vectors of the whole thinned record); None when the record is too short."""
    stride = int(getattr(analysis, "stride", 1) or 1)
    reduction = getattr(analysis, "noise_reduction", None)
    source = series.values if reduction is None else reduction.cleaned
    x = np.asarray(source, dtype=float)[::stride]
    delay = max(1, round(int(analysis.delay.samples) / stride))
    cao = getattr(analysis, "embedding", None)
    m = standard_dimension(
        analysis.dimension.embedding_dimension, getattr(cao, "embedding_dimension", None)
    )
    window = standard_window(x, m, delay)
    if window is None:
        return None
    return window, m, delay, x.size - (m - 1) * delay


def recurrence_panel(analysis, series: Series):
    """The recurrence plot (Eckmann, Kamphorst & Ruelle 1987; Marwan et al., Phys. Rep. 438,
    237 (2007)) of the standard window of the analysis' delay vectors
    (:func:`chaosmeas.analysis.recurrence.standard_window`, on the same thinned record,
    delay and m as its RQA in the JSON, at the radius that RQA found for a
    :data:`~chaosmeas.analysis.recurrence.STANDARD_RATE` recurrence rate); None when the
    record is too short or constant there."""
    from chaosmeas.analysis.recurrence import plot_recurrence, recurrence_image

    if series is None:
        return None
    found = recurrence_window(analysis, series)
    if found is None:
        return None
    window, m, delay, n_vectors = found
    shown = window.size - (m - 1) * delay
    stride = int(getattr(analysis, "stride", 1) or 1)
    rqa = getattr(analysis, "recurrence", None)  # its radius: no second distance quantile
    threshold = {"radius": rqa.radius} if rqa is not None else {"recurrence_rate": STANDARD_RATE}
    picture = recurrence_image(window, m, delay, max_points=STANDARD_WINDOW, **threshold)
    figure, ax = _figure()
    rate = series.sampling_rate and series.sampling_rate / stride
    if rate:
        factor, unit = time_scale(shown / rate)
        plot_recurrence(picture, ax, sampling_rate=rate / factor)
        ax.set(xlabel=f"t_i [{unit}]", ylabel=f"t_j [{unit}]")
        span = f"0-{number(shown / rate * factor)} {unit}"
    else:
        plot_recurrence(picture, ax)
        ax.set(xlabel="vector index i [samples]", ylabel="vector index j [samples]")
        span = f"samples 0-{shown}"
    ax.set_title(
        f"ε = {number(picture.radius)} {_unit(series)} ({percent(STANDARD_RATE)} "
        f"recurrence rate), m = {m}, T = {delay}\nwindow: the first {shown} of {n_vectors} "
        f"delay vectors ({span})", fontsize=8,
    )  # fmt: skip
    return figure


def fitted_line(estimate, sampling_rate: float | None) -> tuple[np.ndarray, np.ndarray] | None:
    """(k, S) of the least-squares line behind the Lyapunov estimate, over its fit range:
    slope = the exponent, through the mean of S(k) there (as
    :func:`chaosmeas.analysis.lyapunov.linear_region` fits it)."""
    if estimate is None or estimate.value is None or estimate.fit_range is None:
        return None
    start, stop = estimate.fit_range
    curve = np.asarray(estimate.divergence, dtype=float)
    k = np.arange(start, min(stop, curve.size), dtype=float)
    if k.size < 2:
        return None
    slope = estimate.value / (sampling_rate or 1.0)  # per sample
    return k, curve[k.astype(int)].mean() + slope * (k - k.mean())


def divergence_panel(analysis, series: Series):
    """The mean log divergence S(k) of nearby delay vectors (Rosenstein et al. 1993) with
    the fitted line whose slope is the largest Lyapunov exponent; None without a curve."""
    estimate = getattr(analysis, "lyapunov", None)
    if estimate is None or np.asarray(estimate.divergence).size < 2:
        return None
    figure, ax = _figure()
    curve = np.asarray(estimate.divergence, dtype=float)
    k = np.arange(curve.size, dtype=float)
    rate = series.sampling_rate
    if rate:
        factor, unit = time_scale(curve.size / rate)
        scale, label = factor / rate, f"divergence time k Δt [{unit}]"
    else:
        scale, label = 1.0, "divergence time k [samples]"
    ax.plot(k * scale, curve, lw=0.9, label=f"S(k), {estimate.method}")
    line = fitted_line(estimate, rate)
    if line is not None:
        text = with_uncertainty(estimate.value, estimate.uncertainty, estimate.unit)
        ax.plot(line[0] * scale, line[1], color="C3", lw=2.0, label=f"fit: λ1 = {text}")
        ax.axvspan(line[0][0] * scale, line[0][-1] * scale, color="C3", alpha=0.08)
    else:
        ax.set_title("no linear stretch below saturation: no exponent given", fontsize=8)
    ax.set(xlabel=label, ylabel=f"S(k) = ⟨ln |Δy|⟩, Δy in {_unit(series)}")
    ax.legend(fontsize=8)
    return figure


_STATISTIC_LABELS = {
    "prediction_error": "prediction error (rms / std of z, dimensionless)",
    "time_reversal": "time-reversal asymmetry (dimensionless)",
}


def surrogates_panel(analysis, series: Series):
    """The data's statistic against the distribution of its surrogates' (rank test of
    Theiler et al. 1992); None when no surrogate test was run."""
    test = getattr(analysis, "surrogates", None)
    if test is None or np.asarray(test.surrogate_values).size == 0:
        return None
    figure, ax = _figure()
    values = np.asarray(test.surrogate_values, dtype=float)
    bins = max(5, min(30, values.size // 2))
    ax.hist(values, bins=bins, color="0.7", edgecolor="0.4",
            label=f"{values.size} {test.kind} surrogates")  # fmt: skip
    ax.axvline(test.value, color="C3", lw=2.0, label=f"data: {number(test.value)}")
    outcome = "rejected" if test.rejected else "not rejected"
    ax.set_title(
        f"linear Gaussian null {outcome}: rank {test.rank} of {test.n + 1}, "
        f"p = {number(test.p_value, 2)}", fontsize=8,
    )  # fmt: skip
    ax.set(xlabel=_STATISTIC_LABELS.get(test.statistic, test.statistic), ylabel="surrogates")
    ax.legend(fontsize=8)
    return figure


def stationarity_panel(analysis, series: Series):
    """Each segment's mean +- standard deviation against its time, the split where the
    segments differ most, and the test's p (cross-prediction errors between segments,
    Schreiber 1997: :mod:`chaosmeas.analysis.stationarity`); None when it did not run."""
    test = getattr(analysis, "stationarity", None)
    if test is None or test.p_value is None:
        return None
    figure, ax = _figure()
    bounds = np.asarray(test.bounds, dtype=float)
    rate = series.sampling_rate
    if rate:
        factor, unit = time_scale(float(bounds[-1, 1]) / rate)
        scale, label = factor / rate, f"t [{unit}]"
    else:
        scale, label = 1.0, "sample number"
    ax.errorbar(bounds.mean(axis=1) * scale, test.segment_mean, yerr=test.segment_std,
                fmt="o", capsize=3, label="segment mean ± std")  # fmt: skip
    if test.flagged and test.split:
        split = 0.5 * (bounds[test.split - 1, 1] + bounds[test.split, 0]) * scale
        ax.axvline(split, color="C3", ls="--", label="where the segments differ most")
    state = "non-stationary" if test.flagged else "no sign of non-stationarity"
    ax.set_title(f"{state}: p = {number(test.p_value, 2)} ({test.n_segments} segments)",
                 fontsize=8)  # fmt: skip
    ax.set(xlabel=label, ylabel=_signal_label(series, "segment mean and std"))
    ax.legend(fontsize=8)
    return figure


def _colours(n: int):
    from matplotlib import colormaps

    return colormaps["viridis"](np.linspace(0.0, 0.9, max(n, 1)))


# the report, in order: adding a panel is one function above plus one row here
PANELS = (
    Panel("local_slopes.png", "Local slopes d ln C / d ln r against r for every m: the "
          "plateau (shaded), D2 ± 1σ across it and the noise level when known", "decisive",
          local_slopes_panel),
    Panel("time_zoom.png", "Time history: a few periods", "figure 15", time_zoom_panel),
    Panel("time_history.png", "Time history: the whole record", "figure 15", time_history_panel),
    Panel("phase_plane.png", "Phase plane: z against dz/dt (fig. 15a)", "figure 15",
          phase_plane_panel),
    Panel("spectrum.png", "Power spectral density, spectral lines marked (fig. 15b)",
          "figure 15", spectrum_panel),
    Panel("autocorrelation.png", "Autocorrelation with the chosen delay T (fig. 15c)",
          "figure 15", autocorrelation_panel),
    Panel("pseudo_state.png", "Pseudo-state space z(t) against z(t + T) (fig. 15d)",
          "figure 15", pseudo_state_panel),
    Panel("correlation_integral.png", "Correlation integrals C(r), m = 1..M (fig. 15e)",
          "figure 15", correlation_integral_panel),
    Panel("dimension_vs_m.png", "Correlation exponent against the embedding dimension m",
          "details", dimension_panel),
    Panel("embedding_dimension.png", "Embedding dimension: Cao's E1 and E2 and the false "
          "nearest neighbours against m", "details", embedding_dimension_panel),
    Panel("recurrence.png", "Recurrence plot of the delay vectors over the window stated "
          "above it, at a fixed recurrence rate", "details", recurrence_panel),
    Panel("lyapunov_divergence.png", "Divergence of nearby states and the fit that gives "
          "the largest Lyapunov exponent", "details", divergence_panel),
    Panel("surrogates.png", "Surrogate test: the data's statistic against the surrogates'",
          "details", surrogates_panel),
    Panel("stationarity.png", "Stationarity: the record's segments compared (non-stationary "
          "when distant segments predict each other worse than neighbours do)", "details",
          stationarity_panel),
)  # fmt: skip


def draw(analysis, series: Series, sections: tuple[str, ...] | None = None):
    """Yield ``(panel, figure)`` for every panel that has something to draw, in order;
    ``sections`` restricts them (e.g. ``("decisive",)``)."""
    for panel in PANELS:
        if sections is not None and panel.section not in sections:
            continue
        figure = panel.draw(analysis, series)
        if figure is not None:
            yield panel, figure
