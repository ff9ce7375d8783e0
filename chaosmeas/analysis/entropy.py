"""Correlation entropy K2 from the correlation sums (Grassberger & Procaccia, Phys. Rev. A
28, 2591 (1983)).

In the scaling region C_m(r) ~ r^D2 exp(-m T K2) (eq. (9) of the paper, with the delay T
the time step between coordinates), so

    K2,m(r) = ln(C_m(r) / C_(m+1)(r)) / T

tends to K2, a lower bound of the Kolmogorov-Sinai entropy, as m grows. It is read from
the same :class:`~chaosmeas.analysis.correlation.CorrelationSum` as D2, at the radii of
the slope fit's scaling region and the top pairs of consecutive dimensions. Its unit is
per sample (per iteration for a map) or, given the sampling rate, 1/s. Grassberger &
Procaccia (1983) give K2 = 0.325 +- 0.02 per iteration for the Hénon map.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chaosmeas.analysis.correlation import CorrelationSum
from chaosmeas.analysis.dimension import ScalingRegion, correlation_dimension
from chaosmeas.errors import InputError

__all__ = ["EntropyEstimate", "correlation_entropy", "entropy_curves"]


@dataclass(frozen=True)
class EntropyEstimate:
    """K2 with its uncertainty and unit.

    ``value``/``uncertainty``: mean and standard deviation of K2,m(r) over the radii of
    ``scaling_region`` and the ``top_pairs`` highest pairs (m, m+1), in ``unit``
    ("1/sample", or "1/s" when a sampling rate was given). ``by_dimension``: the mean over
    the region for each m of ``pair_dimensions`` (the lower m of each pair), to show the
    convergence in m. ``curves`` (P, R): K2,m(r) at every radius, NaN without pairs.
    """

    value: float | None
    uncertainty: float | None
    unit: str
    scaling_region: tuple[float, float] | None
    pair_dimensions: np.ndarray
    by_dimension: np.ndarray
    radii: np.ndarray
    curves: np.ndarray
    top_pairs: int
    warnings: tuple[str, ...]


def entropy_curves(cs: CorrelationSum, sampling_rate: float | None = None) -> np.ndarray:
    """K2,m(r) = ln(C_m / C_(m+1)) / (T dt) for each consecutive pair of ``cs.dimensions``,
    shape (P, R); rows only for pairs with m+1 = m + 1; NaN where a count is zero or a
    reference-point estimate."""
    dims = np.asarray(cs.dimensions)
    consecutive = np.nonzero(np.diff(dims) == 1)[0]
    step = cs.delay / (1.0 if sampling_rate is None else float(sampling_rate))
    counts = np.asarray(cs.counts, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        curves = np.log(counts[consecutive] / counts[consecutive + 1]) / step
    curves[~np.isfinite(curves)] = np.nan
    if cs.subsample_radius is not None:
        curves[:, cs.radii > cs.subsample_radius] = np.nan
    return curves


def correlation_entropy(
    cs: CorrelationSum,
    sampling_rate: float | None = None,
    *,
    scaling_region: tuple[float, float] | None = None,
    region: ScalingRegion | None = None,
    top_pairs: int = 3,
) -> EntropyEstimate:
    """K2 (Grassberger & Procaccia 1983) over the scaling region of the correlation sums.

    ``scaling_region`` (r_lo, r_hi) defaults to the one the slope fit finds
    (:func:`chaosmeas.analysis.dimension.correlation_dimension` with ``region``);
    ``top_pairs``: how many of the highest pairs (m, m+1) are averaged. The unit is
    1/sample (1/iteration for a map) without ``sampling_rate``, 1/s with it.
    """
    if sampling_rate is not None and not (np.isfinite(sampling_rate) and sampling_rate > 0):
        raise InputError(f"sampling rate must be a positive number of Hz, got {sampling_rate!r}")
    unit = "1/sample" if sampling_rate is None else "1/s"
    dims = np.asarray(cs.dimensions)
    consecutive = np.nonzero(np.diff(dims) == 1)[0]
    pair_dims = dims[consecutive]
    curves = entropy_curves(cs, sampling_rate)
    warnings: list[str] = []
    empty = np.full(pair_dims.size, np.nan)
    if pair_dims.size == 0:
        raise InputError("K2 needs correlation sums of consecutive dimensions m and m + 1")
    if scaling_region is None:
        scaling_region = correlation_dimension(cs, region=region).scaling_region
    if scaling_region is None:
        warnings.append("no scaling region: no K2 estimate")
        return EntropyEstimate(
            None, None, unit, None, pair_dims, empty, cs.radii, curves, top_pairs,
            tuple(warnings),
        )  # fmt: skip
    r_lo, r_hi = (float(v) for v in scaling_region)
    inside = (cs.radii >= r_lo * (1 - 1e-9)) & (cs.radii <= r_hi * (1 + 1e-9))
    region_curves = curves[:, inside]
    with np.errstate(invalid="ignore"):
        by_dim = np.array(
            [np.nanmean(row) if np.isfinite(row).any() else np.nan for row in region_curves]
        )
    k = min(int(top_pairs), pair_dims.size)
    values = region_curves[-k:]
    values = values[np.isfinite(values)]
    if values.size == 0:
        warnings.append("no radius inside the scaling region has pairs in every dimension")
        return EntropyEstimate(
            None, None, unit, (r_lo, r_hi), pair_dims, by_dim, cs.radii, curves, k,
            tuple(warnings),
        )  # fmt: skip
    value = float(values.mean())
    uncertainty = float(values.std())
    # K2,m still falling at the top dimensions: the estimate is an upper bound
    if (
        k >= 2
        and np.isfinite(by_dim[-k])
        and by_dim[-k] - by_dim[-1] > max(uncertainty, 0.05 * value)
    ):
        warnings.append(
            f"K2,m still decreases over the top m ({by_dim[-k]:.3g} -> {by_dim[-1]:.3g} {unit}): "
            "the value is an upper bound; higher m (and a longer record) would lower it"
        )
    return EntropyEstimate(
        value=value,
        uncertainty=uncertainty,
        unit=unit,
        scaling_region=(r_lo, r_hi),
        pair_dimensions=pair_dims,
        by_dimension=by_dim,
        radii=cs.radii,
        curves=curves,
        top_pairs=k,
        warnings=tuple(warnings),
    )
