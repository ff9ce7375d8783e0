"""Takens-Theiler maximum-likelihood estimate of D2 from the correlation counts.

Takens (1985) showed that for pair distances distributed as C(r) ~ r^nu below a cut-off
r, the maximum-likelihood estimate of nu is nu = -1 / <ln(r_ij / r)> over the pairs
closer than r. Theiler (Phys. Rev. A 38, 3569 (1988)) wrote it in terms of the
correlation sum itself,

    D_TT(r) = C(r) / int_0^r C(s) / s ds,

which needs no distances, only C at the radii we already count
(:class:`~chaosmeas.analysis.correlation.CorrelationSum`). Between two radii C is
interpolated as a power law, so each interval contributes (C_(k+1) - C_k) / a_k with
a_k its local exponent (Kantz & Schreiber, *Nonlinear Time Series Analysis*, sec. 6.3,
as TISEAN's ``c2t``); below the first radius with pairs the first exponent is continued
to r = 0.

The statistical error of the ML estimate is D / sqrt(N_pairs(r)) for independent
distances (Theiler 1988); pairs of one attractor are not independent, so the reported
uncertainty also includes the spread of D_TT over the scaling region and over the top
embedding dimensions, as for the slope fit of :mod:`chaosmeas.analysis.dimension`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chaosmeas.analysis.correlation import CorrelationSum
from chaosmeas.analysis.dimension import ScalingRegion, correlation_dimension
from chaosmeas.errors import InputError

__all__ = ["TakensEstimate", "takens_curves", "takens_theiler"]


@dataclass(frozen=True)
class TakensEstimate:
    """Takens-Theiler D2 with its error.

    ``value``: mean of D_TT(r) over the radii of ``scaling_region`` and the
    ``top_dimensions`` highest m (None without a region); ``uncertainty``: the spread of
    those values combined with ``statistical_error`` (D / sqrt(pairs below the region's
    lower edge), Theiler 1988). ``radii``/``estimates``: the curves D_TT,m(r), shape (R,)
    and (M, R), NaN where a dimension has no pairs or the counts are estimates.
    """

    value: float | None
    uncertainty: float | None
    statistical_error: float | None
    scaling_region: tuple[float, float] | None
    dimensions: np.ndarray
    radii: np.ndarray
    estimates: np.ndarray
    top_dimensions: int
    warnings: tuple[str, ...]


def takens_curves(cs: CorrelationSum) -> np.ndarray:
    """D_TT,m(r_k) = C_m(r_k) / int_0^{r_k} C_m(s)/s ds for every m and radius, shape
    (M, R); NaN where C_m(r_k) = 0 or the count is a reference-point estimate."""
    counts = np.asarray(cs.counts, dtype=np.float64)
    radii = np.asarray(cs.radii, dtype=np.float64)
    out = np.full(counts.shape, np.nan)
    exact = (
        np.ones(radii.size, bool) if cs.subsample_radius is None else radii <= cs.subsample_radius
    )
    log_r = np.log(radii)
    for a in range(counts.shape[0]):
        c = counts[a]
        use = np.nonzero((c > 0) & exact)[0]
        if use.size < 2:
            continue
        c_use, lr = c[use], log_r[use]
        # local power-law exponents between consecutive supported radii
        dlog = np.diff(lr)
        grow = np.diff(c_use)
        exponent = np.log(c_use[1:] / c_use[:-1]) / dlog
        # int C/s ds over [r_k, r_k+1] for C = C_k (s/r_k)^a: (C_k+1 - C_k)/a, or C_k dlog
        flat = exponent <= 1e-12
        piece = np.where(flat, c_use[:-1] * dlog, grow / np.where(flat, 1.0, exponent))
        # below the first radius with pairs the first exponent is continued to r = 0
        head = c_use[0] / exponent[0] if exponent[0] > 1e-12 else np.inf
        integral = head + np.concatenate([[0.0], np.cumsum(piece)])
        out[a, use] = c_use / integral
    return out


def takens_theiler(
    cs: CorrelationSum,
    *,
    scaling_region: tuple[float, float] | None = None,
    region: ScalingRegion | None = None,
    top_dimensions: int | None = None,
) -> TakensEstimate:
    """Takens-Theiler D2 (Takens 1985; Theiler 1988) over a scaling region.

    ``scaling_region`` (r_lo, r_hi): the radii to average over; by default the region the
    slope fit finds (:func:`chaosmeas.analysis.dimension.correlation_dimension` with
    ``region``), so the two estimates are read on the same scales and can be compared.
    ``top_dimensions`` defaults to ``region.top_dimensions``.
    """
    region = ScalingRegion() if region is None else region
    k = int(region.top_dimensions if top_dimensions is None else top_dimensions)
    if k < 1:
        raise InputError(f"top_dimensions must be >= 1, got {k}")
    k = min(k, cs.dimensions.size)
    curves = takens_curves(cs)
    warnings: list[str] = []
    if scaling_region is None:
        scaling_region = correlation_dimension(cs, region=region).scaling_region
    if scaling_region is None:
        warnings.append("no scaling region: no Takens-Theiler estimate")
        return TakensEstimate(
            None, None, None, None, cs.dimensions, cs.radii, curves, k, tuple(warnings)
        )
    r_lo, r_hi = (float(v) for v in scaling_region)
    if not 0.0 < r_lo < r_hi:
        raise InputError(f"scaling region must satisfy 0 < r_lo < r_hi, got {scaling_region}")
    # the radii inside the region (a hair of slack: the region's edges are window centres)
    inside = (cs.radii >= r_lo * (1 - 1e-9)) & (cs.radii <= r_hi * (1 + 1e-9))
    values = curves[-k:, inside]
    values = values[np.isfinite(values)]
    if values.size == 0:
        warnings.append("no radius with exact pair counts inside the scaling region")
        return TakensEstimate(
            None, None, None, scaling_region, cs.dimensions, cs.radii, curves, k,
            tuple(warnings),
        )  # fmt: skip
    value = float(values.mean())
    # fewest pairs: the top dimension at the region's lowest radius
    first = int(np.nonzero(inside)[0][0])
    pairs = float(cs.counts[-1, first])
    statistical = value / np.sqrt(pairs) if pairs > 0 else np.inf
    uncertainty = float(np.hypot(values.std(), statistical))
    return TakensEstimate(
        value=value,
        uncertainty=uncertainty,
        statistical_error=float(statistical),
        scaling_region=(r_lo, r_hi),
        dimensions=cs.dimensions,
        radii=cs.radii,
        estimates=curves,
        top_dimensions=k,
        warnings=tuple(warnings),
    )
