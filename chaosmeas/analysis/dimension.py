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
    "ScalingRegion",
    "correlation_dimension",
    "correlation_slopes",
    "eckmann_ruelle_bound",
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
    positive = np.all(cs.counts > 0, axis=0)
    log_r = np.log(cs.radii[positive])
    log_c = np.log(cs.C[:, positive])
    return log_r, log_c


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

    ``value``/``uncertainty``: mean and standard deviation of the local slopes of the top
    embedding dimensions over the scaling region (spread over both m and r), None when no
    region was found. ``embedding_dimension``: the smallest m from which on the slope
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
    supported = np.all(cs.counts > 0, axis=0)
    top_counts = cs.counts[-1, supported][: log_r.size]
    top_c = cs.C[-1, supported][region.window - 1 :]
    # counts above a reference-point subsample radius are estimates: no slope window may
    # reach them, so the scaling region always rests on exact counts (issue 3)
    admissible = None
    if cs.subsample_radius is not None:
        window_top = cs.radii[np.all(cs.counts > 0, axis=0)][region.window - 1 :]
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
    uncertainty = float(top.std())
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
