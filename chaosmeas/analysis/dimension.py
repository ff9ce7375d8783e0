"""Correlation dimension D2 from correlation sums: local slopes, scaling region, estimate.

Interpretation only: a :class:`~chaosmeas.analysis.correlation.CorrelationSum` comes in, a
:class:`DimensionEstimate` goes out. Following Grassberger & Procaccia (1983) and section 5
of Popp & Stelter (1990), C_m(r) ~ r^nu for an attractor, and the correlation exponent nu
tends to the correlation dimension D2 as m grows; for noise C_m(r) ~ r^m, so the slope
grows with m without bound.

The exponent is read from the *local slopes* d log C / d log r rather than from one global
fit over a fixed range of r: a plateau of the local slopes shared by the top embedding
dimensions is the scaling region (Theiler 1990, sec. 4; the same idea as the
``linear_region`` of FractalDimensions.jl). Below it statistics run out (or observational
noise makes the slopes grow with m); above it the finite size of the attractor bends C(r)
towards 1.

Measured with the defaults of :func:`chaosmeas.analysis.analyse` (max norm, Theiler
window 2T, m = 1..10): Hénon x, N = 10^4, five initial conditions: D2 = 1.21-1.24
(literature 1.22); Lorenz x, N = 2*10^4, dt = 0.01, four initial conditions: 2.04-2.12
(literature 2.05); with 5 % observational noise 2.17 on a region above the noise; with
10 % noise the region shrinks to a factor 3 in r (4.2 .. 12.6): D2 is then poorly
constrained (a warning below a factor 4, issue 3), while the evidence for an attractor
is left to the plateau and the surrogate test (:mod:`chaosmeas.analysis.verdict`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chaosmeas.analysis.correlation import CorrelationSum
from chaosmeas.analysis.fits import local_slopes, widest_plateau

__all__ = [
    "MIN_REGION_FACTOR",
    "DimensionEstimate",
    "NoiseLevel",
    "ScalingRegion",
    "correlation_dimension",
    "correlation_slopes",
    "eckmann_ruelle_bound",
    "noise_level",
    "slope_errors",
]

# a scaling region narrower than this factor in r leaves D2 poorly constrained (issue 3: a
# warning, not an abstention); defined once here, the default of
# VerdictRules.min_region_factor
MIN_REGION_FACTOR = 4.0


def correlation_slopes(cs: CorrelationSum, window: int = 7) -> tuple[np.ndarray, np.ndarray]:
    """Local slopes d log C_m / d log r (:func:`chaosmeas.analysis.fits.local_slopes`,
    least-squares lines through runs of ``window`` consecutive radii).

    Only radii at which every dimension has at least one pair are used (the top dimension
    has the fewest pairs, so this is one contiguous range): log C is never taken of zero
    and the result contains no NaN. Returns ``(log_r, slopes)``, ``log_r`` of shape (R',)
    at the centres of the windows, ``slopes`` of shape (M, R'). Both are empty when fewer
    than ``window`` radii have pairs.
    """
    log_r, log_c = _supported_logs(cs)
    return local_slopes(log_r, log_c, window)


def _supported_logs(cs: CorrelationSum) -> tuple[np.ndarray, np.ndarray]:
    """log r and log C_m(r) at the radii where every dimension has pairs."""
    positive = _supported(cs)
    log_r = np.log(cs.radii[positive])
    log_c = np.log(cs.C[:, positive])
    return log_r, log_c


def _supported(cs: CorrelationSum) -> np.ndarray:
    """Radii at which every dimension has at least one pair (and so C > 0)."""
    return np.all((cs.support > 0) & (cs.counts > 0), axis=0)


def slope_errors(cs: CorrelationSum, window: int = 7) -> np.ndarray:
    """Statistical standard error of each local slope of :func:`correlation_slopes`,
    shape (M, R'), from the standard errors of C_m(r) (``cs.errors``).

    The slope over a window from r_a to r_b is, to first order, log(C_b / C_a) over
    log(r_b / r_a); with e = sigma_C / C its error is taken as
    sqrt(e_a^2 + e_b^2) / log(r_b / r_a). That treats the two ends as independent,
    which overstates the error where both counts come from the same pairs (C is
    cumulative) and is right where they come from different reference points (different
    radius blocks of a fixed-mass sum): conservative, never zero."""
    positive = _supported(cs)
    return _increment_errors(cs, positive, window - 1)


def _increment_errors(cs: CorrelationSum, positive: np.ndarray, span: int) -> np.ndarray:
    """Error of log(C(r_{k+span}) / C(r_k)) / log(r_{k+span} / r_k) over the supported
    radii, shape (M, R' - span)."""
    log_r = np.log(cs.radii[positive])
    rel = np.asarray(cs.errors, dtype=float)[:, positive] / cs.C[:, positive]
    if log_r.size <= span or span < 1:
        return np.empty((cs.dimensions.size, 0))
    lower, upper = rel[:, :-span], rel[:, span:]
    spread = log_r[span:] - log_r[:-span]
    return np.sqrt(lower**2 + upper**2) / spread


@dataclass(frozen=True)
class ScalingRegion:
    """Strategy that finds the scaling region in the local slopes.

    The region is the widest range of log r over which the local slopes of the
    ``top_dimensions`` highest embedding dimensions

    - all lie within ``tolerance`` (relative) of their common mean: a plateau in r, and
    - have stopped growing with m: the least-squares growth of the region-mean slope per
      added dimension is at most ``max_growth``.

    Noise fails both: its slope grows by 0.7-0.9 per dimension (measured: white, AR(1),
    phase-randomised Lorenz), so over four dimensions the slopes spread by ~18 % about
    their mean whatever the growth rate, and the growth alone is 7-9 times ``max_growth``.
    A saturated attractor grows by < 0.03 per dimension (Hénon, Lorenz, with 5 % noise).

    Candidate radii are limited to those where the top dimension has at least ``min_pairs``
    pairs (below, Poisson scatter of the counts dominates the slopes) and C(r) is below
    ``max_correlation`` (above, r approaches the attractor's diameter, where every slope
    falls towards zero and would trivially "agree"; measured region tops: C = 0.005 Hénon,
    0.1 Lorenz). A region must span at least a factor ``min_span`` in r to be reported.
    ``window``: radii per local-slope fit (:func:`correlation_slopes`).
    """

    tolerance: float = 0.15
    max_growth: float = 0.1
    top_dimensions: int = 4
    min_pairs: int = 50
    max_correlation: float = 0.2
    min_span: float = 2.0
    window: int = 7

    def find(
        self,
        log_r: np.ndarray,
        slopes: np.ndarray,
        top_counts: np.ndarray,
        top_c: np.ndarray,
        dimensions: np.ndarray | None = None,
        admissible: np.ndarray | None = None,
    ) -> tuple[int, int] | None:
        """Indices (lo, hi), inclusive, into ``log_r`` of the widest admissible region, or
        None. ``top_counts`` and ``top_c`` are the top dimension's pair count and C at the
        same abscissae (the fewest pairs and the largest C within each window);
        ``dimensions`` are the m of the rows of ``slopes`` (default 1..M); ``admissible``
        optionally excludes further abscissae (e.g. windows reaching estimated counts)."""
        n_dims = slopes.shape[0]
        k = min(self.top_dimensions, n_dims)
        m = np.arange(1, n_dims + 1) if dimensions is None else np.asarray(dimensions)
        m_top = m[-k:].astype(float)
        # least-squares weights: growth = sum_a w_a * mean slope of dimension a
        weights = (m_top - m_top.mean()) / max(np.sum((m_top - m_top.mean()) ** 2), 1e-300)
        top = slopes[-k:]
        candidate = (top_counts >= self.min_pairs) & (top_c < self.max_correlation)
        candidate &= np.all(top > 0, axis=0)
        if admissible is not None:
            candidate &= admissible

        def stopped_growing(lo: int, hi: int) -> bool:
            return k == 1 or weights @ top[:, lo : hi + 1].mean(axis=1) <= self.max_growth

        return widest_plateau(
            log_r, top, rel_tol=self.tolerance, candidate=candidate, accept=stopped_growing,
            min_span=float(np.log(self.min_span)),
        )  # fmt: skip


@dataclass(frozen=True)
class DimensionEstimate:
    """Correlation dimension D2 with the evidence for it.

    ``value``/``uncertainty``: mean of the local slopes of the top embedding dimensions
    over the scaling region, and the spread of those slopes over m and r added in
    quadrature to ``statistical_uncertainty`` (the standard errors of C(r) carried through
    the slopes, :func:`slope_errors`); None when no region was found.
    ``embedding_dimension``: the smallest m from which on the slope
    stays within the tolerance of D2. ``scaling_region``: (r_lo, r_hi). ``saturated``: the
    slope stopped growing with m. ``log_r``/``local_slopes``: the curves behind it, (R',)
    and (M, R'). ``by_dimension``: the estimate per m (mean slope over the region, or,
    without a region, the median slope over the radii with enough pairs), with the spread
    over r in ``by_dimension_uncertainty``.
    """

    value: float | None
    uncertainty: float | None
    embedding_dimension: int | None
    scaling_region: tuple[float, float] | None
    saturated: bool
    dimensions: np.ndarray
    log_r: np.ndarray
    local_slopes: np.ndarray
    by_dimension: np.ndarray
    by_dimension_uncertainty: np.ndarray
    growth_per_dimension: float | None
    warnings: tuple[str, ...]
    statistical_uncertainty: float | None = None


def correlation_dimension(
    cs: CorrelationSum,
    *,
    region: ScalingRegion | None = None,
    n_samples: int | None = None,
    min_region_factor: float = MIN_REGION_FACTOR,
) -> DimensionEstimate:
    """Estimate D2 from correlation sums (Grassberger & Procaccia 1983) on the plateau of
    the local slopes found by ``region`` (default :class:`ScalingRegion`).

    ``n_samples`` (default: the number of delay vectors) is the record length used for the
    Eckmann & Ruelle (1992) bound D2 <= 2 log10 N, beyond which an estimate reflects the
    record length rather than the attractor. A region narrower than ``min_region_factor``
    in r is warned about (the pipeline passes ``VerdictRules.min_region_factor``).
    """
    region = ScalingRegion() if region is None else region
    dims = np.asarray(cs.dimensions)
    n_samples = cs.n_vectors if n_samples is None else int(n_samples)
    log_r, slopes = correlation_slopes(cs, region.window)
    warnings: list[str] = []
    empty = np.full(dims.size, np.nan)
    if log_r.size == 0:
        warnings.append(
            f"fewer than {region.window} radii contain pairs in m = {dims[-1]}: no local "
            "slopes; use a longer record or a lower maximum embedding dimension"
        )
        return DimensionEstimate(
            None, None, None, None, False, dims, log_r, slopes, empty[:0], empty[:0], None,
            tuple(warnings),
        )  # fmt: skip

    # the binding values in each window: fewest pairs at its low edge, largest C at its top
    supported = _supported(cs)
    top_counts = cs.support[-1, supported][: log_r.size]
    top_c = cs.C[-1, supported][region.window - 1 :]
    # counts above a reference-point subsample radius are estimates: no slope window may
    # reach them, so the scaling region always rests on exact counts (issue 3)
    admissible = None
    if cs.subsample_radius is not None:
        window_top = cs.radii[supported][region.window - 1 :]
        admissible = window_top <= cs.subsample_radius
    found = region.find(log_r, slopes, top_counts, top_c, dims, admissible)

    k = min(region.top_dimensions, dims.size)
    if found is None:
        reliable = (top_counts >= region.min_pairs) & (top_c < region.max_correlation)
        use = reliable if reliable.any() else np.ones(log_r.size, bool)
        by_dim = np.median(slopes[:, use], axis=1)
        by_dim_unc = np.std(slopes[:, use], axis=1)
        growth = _growth(dims[-k:], by_dim[-k:])
        warnings.append(
            "no scaling region: the local slopes of the top "
            f"{k} embedding dimensions do not agree within {region.tolerance:.0%} over any "
            f"range of r spanning a factor {region.min_span:g}"
        )
        return DimensionEstimate(
            None, None, None, None, False, dims, log_r, slopes, by_dim, by_dim_unc, growth,
            tuple(warnings),
        )  # fmt: skip

    lo, hi = found
    in_region = slice(lo, hi + 1)
    top = slopes[-k:, in_region]
    value = float(top.mean())
    # spread of the slopes over m and r, and the statistical error of C(r) carried
    # through the slope over the whole region (the mean local slope is, to first order,
    # log(C_hi / C_lo) / log(r_hi / r_lo) between the region's outermost radii), rms over
    # the top dimensions, added in quadrature
    spread = float(top.std())
    across = _increment_errors(cs, supported, hi - lo + region.window - 1)[-k:, lo]
    statistical = float(np.sqrt(np.mean(across**2)))
    uncertainty = float(np.hypot(spread, statistical))
    by_dim = slopes[:, in_region].mean(axis=1)
    by_dim_unc = slopes[:, in_region].std(axis=1)
    growth = _growth(dims[-k:], by_dim[-k:])
    # smallest m from which every estimate stays within the tolerance band of D2
    close = np.abs(by_dim - value) <= region.tolerance * value
    embedding_dimension = None
    for a in range(dims.size):
        if close[a:].all():
            embedding_dimension = int(dims[a])
            break
    saturated = embedding_dimension is not None
    r_lo, r_hi = float(np.exp(log_r[lo])), float(np.exp(log_r[hi]))
    if r_hi / r_lo < min_region_factor:
        warnings.append(
            f"the scaling region spans only a factor {r_hi / r_lo:.1f} in r "
            f"(< {min_region_factor:g}): "
            "D2 is poorly constrained; a longer or less noisy record would help"
        )
    bound = eckmann_ruelle_bound(n_samples)
    if value > bound:
        warnings.append(
            f"D2 = {value:.2f} exceeds the Eckmann-Ruelle bound 2 log10 N = {bound:.2f} "
            f"for N = {n_samples}: the record is too short to support this dimension"
        )
    return DimensionEstimate(
        value=value,
        uncertainty=uncertainty,
        embedding_dimension=embedding_dimension,
        scaling_region=(r_lo, r_hi),
        saturated=saturated,
        dimensions=dims,
        log_r=log_r,
        local_slopes=slopes,
        by_dimension=by_dim,
        by_dimension_uncertainty=by_dim_unc,
        growth_per_dimension=growth,
        warnings=tuple(warnings),
        statistical_uncertainty=statistical,
    )


def eckmann_ruelle_bound(n_samples: int) -> float:
    """Largest D2 a record of ``n_samples`` points can support, 2 log10 N (Eckmann &
    Ruelle 1992, Physica D 56, 185): beyond it the estimate measures the record length."""
    return 2.0 * float(np.log10(max(int(n_samples), 1)))


def _growth(dims: np.ndarray, estimates: np.ndarray) -> float | None:
    """Least-squares increase of the slope per added dimension (about 1 for white noise,
    about 0 on a saturated plateau)."""
    if dims.size < 2:
        return None
    return float(np.polyfit(dims.astype(float), estimates, 1)[0])


# d ln erf(u) / d ln u = 1/2 at u = 0.990: where Gaussian noise of std sigma has halved its
# contribution to the slope growth, r = 2 * 0.990 * sigma (max norm: each coordinate adds a
# factor P(|dx| < r) = erf(r / (2 sigma)) to C_m; Schreiber 1993, PRE 48, R13, reads the
# noise level from this m-dependence of C_m(r); Kantz & Schreiber 2004, sec. 6.7).
# Measured with the pipeline (N = 2*10^4): Lorenz x + 1, 2, 5, 10 %, five seeds,
# sigma / truth = 0.97-1.11; Henon x + the same, three seeds, 1.005-1.056
HALF_GROWTH_U = 0.98994

# a crossover counts only when the growth stays >= 1/2 down to this factor below it: the
# noise's share rises monotonically below r_c (to 0.75 at r_c / 1.5, u = 0.66), while the
# Poisson scatter of the few pairs near the smallest usable radius makes brief excursions.
# Measured: Lorenz x, N = 2*10^4, five seeds, 1-2 % noise keeps >= 1/2 over a factor
# 1.5-2.1 below r_c; the clean excursions (Lorenz seed 2; labelled set: model_b_D0.04,
# beam_c_fig15c, plate_d_rim at level 0, read as 0.2-1.2 % with 1.25) end within 1.4
CONFIRM_FACTOR = 1.5


@dataclass(frozen=True)
class NoiseLevel:
    """Observational noise read from the two-region picture of the local slopes (section 5
    of Popp & Stelter 1990; Kantz & Schreiber 2004, sec. 6.7): below the noise level the
    slopes grow with m (C_m ~ r^m, noise fills every dimension), above it they saturate.

    ``crossover``: the radius where the growth per added dimension falls through 1/2 and
    stays at or above 1/2 down to a factor ``CONFIRM_FACTOR`` below it (None when the
    slopes are saturated down to the smallest radius resolved, ``resolved``: the smallest
    radius with ``min_pairs`` pairs in the highest dimension used, times
    ``CONFIRM_FACTOR``). The dimensions used are the ``top_dimensions`` from the embedding
    dimension m* on (without saturation: from the first m above the top dimension's
    median slope plus one, since below m ~ D2 the attractor's own slopes grow with m).
    ``sigma``/``uncertainty``: the Gaussian noise standard deviation that puts the
    crossover there, sigma = crossover / (2 u), d ln erf(u)/d ln u = 1/2 (u = 0.990), and
    its spread over the pairs of consecutive top dimensions (at least half a radius step).
    """

    sigma: float | None
    uncertainty: float | None
    crossover: float | None
    resolved: float | None


def noise_level(
    dimension: DimensionEstimate, cs: CorrelationSum, region: ScalingRegion | None = None
) -> NoiseLevel:
    """The noise level of :class:`NoiseLevel` from the local slopes of ``dimension``."""
    region = ScalingRegion() if region is None else region
    log_r, slopes = dimension.log_r, dimension.local_slopes
    dims = np.asarray(dimension.dimensions, dtype=float)
    # the dimensions just above saturation: every one of them sees the noise, and the
    # lower they are the more pairs they have at small r
    k = min(region.top_dimensions, dims.size)
    first = 0
    if dimension.embedding_dimension is not None:
        first = int(np.searchsorted(dims, max(dimension.embedding_dimension, 2)))
    elif dimension.by_dimension.size and np.isfinite(dimension.by_dimension[-1]):
        # no saturation: below m ~ D the slopes grow by ~1 per dimension at every r (the
        # attractor's own), so start above the top dimension's median slope, an upper
        # bound of D (noise only raises it); measured Lorenz + 10 %, N = 2*10^4, no
        # region: rows m = 1..4 put sigma 1.6x too high, m = 4..7 within 3 %
        first = int(np.searchsorted(dims, dimension.by_dimension[-1] + 1.0))
    first = min(first, dims.size - k)
    rows = slice(first, first + k)
    if log_r.size < 2 or k < 2:
        return NoiseLevel(None, None, None, None)
    supported = _supported(cs)
    top_counts = cs.support[first + k - 1, supported][: log_r.size]
    usable = top_counts >= region.min_pairs
    if not usable.any():
        return NoiseLevel(None, None, None, None)
    # the smallest crossover that could be confirmed (CONFIRM_FACTOR above the smallest
    # usable radius): "below the smallest radius resolved" means below this
    resolved = float(CONFIRM_FACTOR * np.exp(log_r[usable][0]))
    # search below the scaling region (or everywhere without one)
    top = log_r.size - 1
    if dimension.scaling_region is not None:
        top = int(np.searchsorted(log_r, np.log(dimension.scaling_region[0]) + 1e-12))
    m = dims[rows]
    weights = (m - m.mean()) / np.sum((m - m.mean()) ** 2)
    growth = weights @ slopes[rows]  # least-squares growth per dimension, per abscissa
    pairs = np.diff(slopes[rows], axis=0) / np.diff(m)[:, None]  # consecutive dimensions

    def crossing(g: np.ndarray) -> float | None:
        # from the top of the search range down: the first fall of g through 1/2 that
        # stays fallen (g >= 1/2 at every usable radius down to CONFIRM_FACTOR below it)
        for i in range(min(top, log_r.size - 1), 0, -1):
            if not usable[i - 1]:
                return None
            if g[i] < 0.5 <= g[i - 1]:
                t = (0.5 - g[i]) / (g[i - 1] - g[i])
                log_c = log_r[i] + t * (log_r[i - 1] - log_r[i])
                below = np.arange(i - 1, -1, -1)
                below = below[: np.searchsorted(-log_r[below], np.log(CONFIRM_FACTOR) - log_c) + 1]
                reach = log_r[below[-1]] <= log_c - np.log(CONFIRM_FACTOR)
                if reach and usable[below].all() and (g[below] >= 0.5).all():
                    return float(np.exp(log_c))
        return None

    r_c = crossing(growth)
    if r_c is None:
        return NoiseLevel(None, None, None, resolved)
    sigma = r_c / (2.0 * HALF_GROWTH_U)
    others = [c for c in (crossing(p) for p in pairs) if c is not None]
    step = float(np.median(np.diff(log_r)))
    spread = float(np.std(np.array(others) / (2.0 * HALF_GROWTH_U))) if len(others) > 1 else 0.0
    uncertainty = max(spread, 0.5 * step * sigma)
    return NoiseLevel(sigma, uncertainty, r_c, resolved)
