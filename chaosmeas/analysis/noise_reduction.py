"""Nonlinear noise reduction: the simple method and the locally projective one.

- :func:`simple_noise_reduction` (Schreiber, Phys. Rev. E 47, 2401 (1993)): the middle
  coordinate of each delay vector is replaced by its mean over the vector's
  neighbourhood, a locally constant fit of the dynamics.
- :func:`projective_noise_reduction` (Grassberger, Hegger, Kantz, Schaffrath & Schreiber,
  Chaos 3, 127 (1993)): in each neighbourhood the covariance matrix (weighted by a
  diagonal R that keeps the first and last coordinates nearly fixed, their eq. (14))
  splits into the q directions of the local manifold and m - q noise directions; each
  delay vector is moved back onto the manifold by its projection on the noise directions,
  and each sample receives the mean of the corrections of the m vectors it belongs to.
  A few passes, each with fresh neighbourhoods, converge.

Neighbourhoods are the ``neighbours`` nearest delay vectors outside a Theiler window
(the shared search :func:`chaosmeas.analysis.neighbours.nearest_neighbours`, max norm),
optionally limited to a ``radius``; a vector with fewer than ``min_neighbours`` is left as
it is.

The trap. Both methods make any series smoother in the embedding, including pure noise:
a denoised white-noise record is no longer white (its samples are averages), and a
statistic computed on it alone can "find" structure. :func:`noise_level` (a
leave-the-middle-out interpolation error relative to the standard deviation) is about
the noise fraction for low-dimensional chaos with 1-10 % noise (<= 0.13) and >= 0.25 for
white, AR(1) and phase-randomised records; ``NoiseReduction.suspect`` flags a record
above ``SUSPECT_NOISE`` = 0.2. A fair significance test runs the surrogates through the
same denoising: :func:`denoised_surrogate_test`.

Settings that pass the checks of ``tests/test_noise_reduction.py`` (distance to the clean
series down >= 3x at 5 % noise, N = 5000): Hénon m = 7, q = 2, 15 neighbours (the
defaults); Lorenz x at dt = 0.01, delay 1, m = 15, q = 3, 40 neighbours, Theiler window
15. More neighbours or passes over-smooth (the neighbourhood outgrows the curvature).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chaosmeas.analysis.embedding import check_embedding_parameters, delay_embed
from chaosmeas.analysis.neighbours import nearest_neighbours
from chaosmeas.analysis.surrogates import SurrogateTest, prediction_error, surrogate_test
from chaosmeas.errors import InputError

__all__ = [
    "NoiseReduction",
    "denoised_surrogate_test",
    "noise_level",
    "projective_noise_reduction",
    "reduce_noise",
    "simple_noise_reduction",
]

METHODS = ("projective", "simple")

# noise level (relative to std) above which the record is noise-dominated rather than an
# attractor with observational noise (measured: <= 0.13 for Hénon and Lorenz at 10 %
# noise, >= 0.25 for white, AR(1) phi=0.95 and phase-randomised records, docs/toolbox.md)
SUSPECT_NOISE = 0.2
# the first and last coordinates are nearly fixed by a large weight (GHKSS eq. (14))
END_WEIGHT = 1000.0
# queries per block: bounds the (block, k, m) neighbourhood arrays to a few tens of MB
BLOCK = 4096


@dataclass(frozen=True)
class NoiseReduction:
    """A cleaned series and what it cost.

    ``cleaned``: the series after ``passes`` passes of ``method``; ``correction`` =
    cleaned - original; ``correction_rms`` its rms relative to std(original);
    ``noise_before``/``noise_after``: :func:`noise_level` of the original and the cleaned
    series (same estimator, so their ratio is meaningful); ``suspect``: the correction is so
    large that the record is noise-dominated, and any structure in ``cleaned`` may be made
    by the method; ``corrected_fraction``: samples that had a usable neighbourhood.
    """

    cleaned: np.ndarray
    correction: np.ndarray
    correction_rms: float
    noise_before: float
    noise_after: float
    suspect: bool
    method: str
    dimension: int
    delay: int
    manifold_dimension: int | None
    neighbours: int
    passes: int
    theiler: int
    corrected_fraction: float
    warnings: tuple[str, ...]


def _series(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"noise reduction needs a 1-D series, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the series contains NaN or infinite values; clean or fill them first")
    if np.ptp(x) == 0.0:
        raise InputError("the series is constant: there is nothing to clean")
    return x


def _check(x, dimension, delay, neighbours, theiler, min_neighbours) -> None:
    check_embedding_parameters(dimension, delay)
    if neighbours < 1 or min_neighbours < 1:
        raise InputError("the neighbourhood needs at least 1 neighbour")
    if theiler < 0:
        raise InputError(f"the Theiler window must be >= 0 samples, got {theiler}")
    need = (dimension - 1) * delay + 2 * theiler + neighbours + 2
    if x.size < need:
        raise InputError(
            f"series of {x.size} samples is too short for noise reduction in m = {dimension} "
            f"with delay {delay}, {neighbours} neighbours and Theiler window {theiler}: at "
            f"least {need} are needed"
        )


def _neighbourhoods(points, neighbours, theiler, radius, min_neighbours, queries):
    """(Q, k+1) indices of each query and its neighbours, a validity mask, and which
    queries have at least ``min_neighbours``."""
    found = nearest_neighbours(points, neighbours, theiler=theiler, queries=queries, radius=radius)
    idx = np.concatenate([queries[:, None], found.indices], axis=1)
    valid = idx >= 0
    usable = found.found >= min_neighbours
    return np.where(valid, idx, queries[:, None]), valid, usable


def _simple_pass(x, m, delay, neighbours, theiler, radius, min_neighbours):
    points = delay_embed(x, m, delay)
    n = points.shape[0]
    middle = m // 2
    cleaned = x.copy()
    corrected = 0
    for start in range(0, n, BLOCK):
        queries = np.arange(start, min(start + BLOCK, n))
        idx, valid, usable = _neighbourhoods(
            points, neighbours, theiler, radius, min_neighbours, queries
        )
        values = x[idx + middle * delay]
        mean = np.sum(values * valid, axis=1) / np.sum(valid, axis=1)
        target = queries[usable] + middle * delay
        cleaned[target] = mean[usable]
        corrected += int(np.count_nonzero(usable))
    return cleaned, corrected / max(n, 1)


def _projective_pass(x, m, delay, q, neighbours, theiler, radius, min_neighbours):
    points = delay_embed(x, m, delay)
    n = points.shape[0]
    weights = np.ones(m)
    weights[0] = weights[-1] = END_WEIGHT
    total = np.zeros(x.size)
    votes = np.zeros(x.size)
    offsets = np.arange(m) * delay
    corrected = 0
    for start in range(0, n, BLOCK):
        queries = np.arange(start, min(start + BLOCK, n))
        idx, valid, usable = _neighbourhoods(
            points, neighbours, theiler, radius, min_neighbours, queries
        )
        w = valid.astype(np.float64)
        hood = points[idx]  # (Q, k+1, m)
        count = w.sum(axis=1)
        centre = np.einsum("qk,qki->qi", w, hood) / count[:, None]
        spread = (hood - centre[:, None, :]) * w[:, :, None]
        cov = np.einsum("qki,qkj->qij", spread, spread) / count[:, None, None]
        # eigenvectors of the weighted covariance R C R (ascending eigenvalues): the
        # first m - q span the noise directions
        _, vectors = np.linalg.eigh(cov * weights[:, None] * weights[None, :])
        noise = vectors[:, :, : m - q]
        z = (points[queries] - centre) * weights
        theta = -np.einsum("qia,qja,qj->qi", noise, noise, z) / weights
        theta[~usable] = 0.0
        rows = queries[usable]
        for c in range(m):
            np.add.at(total, rows + offsets[c], theta[usable, c])
            np.add.at(votes, rows + offsets[c], 1.0)
        corrected += int(np.count_nonzero(usable))
    cleaned = x + np.where(votes > 0, total / np.maximum(votes, 1.0), 0.0)
    return cleaned, corrected / max(n, 1)


def noise_level(
    x, dimension: int = 5, delay: int = 1, *, neighbours: int = 10, theiler: int = 0
) -> float:
    """Observational noise estimate relative to std(x), needing no clean reference.

    The middle coordinate x_{i+hT} (h = m//2) of each delay vector is interpolated from
    the ``neighbours`` nearest neighbours found *without* that coordinate (a locally
    constant fit, as in Schreiber 1993, but leave-the-middle-out so that the sample's own
    noise is not averaged into its estimate); the rms interpolation error / std(x) is
    returned. For an attractor sampled densely enough it is about the noise fraction
    (measured 0.024, 0.061, 0.13 for Hénon with 2, 5, 10 % noise); for white or
    phase-randomised noise it is about 1, for AR(1) with phi = 0.95 about 0.25.
    """
    x = _series(x)
    m, delay, k, theiler = int(dimension), int(delay), int(neighbours), int(theiler)
    if m < 2:
        raise InputError(f"the noise level needs a dimension of at least 2, got {m}")
    _check(x, m, delay, k, theiler, 1)
    points = delay_embed(x, m, delay)
    middle = m // 2
    reduced = np.delete(points, middle, axis=1)
    found = nearest_neighbours(reduced, k, theiler=theiler)
    valid = found.indices >= 0
    values = points[np.where(valid, found.indices, 0), middle]
    count = valid.sum(axis=1)
    ok = count > 0
    estimate = np.sum(values * valid, axis=1)[ok] / count[ok]
    residual = estimate - points[ok, middle]
    return float(np.sqrt(np.mean(residual**2)) / np.std(x))


def _finish(x, cleaned, method, m, delay, q, k, passes, theiler, fraction, noise_args):
    correction = cleaned - x
    rms = float(np.sqrt(np.mean(correction**2)) / np.std(x))
    before = noise_level(x, **noise_args)
    after = noise_level(cleaned, **noise_args)
    suspect = bool(before > SUSPECT_NOISE)
    warnings = []
    if suspect:
        warnings.append(
            f"the record looks noise-dominated (noise level {before:.2f} of its standard "
            f"deviation > {SUSPECT_NOISE}): noise reduction would manufacture structure; "
            "analyse the original, or judge the cleaned record only against surrogates "
            "cleaned the same way"
        )
    if fraction < 0.9:
        warnings.append(
            f"only {fraction:.0%} of the delay vectors had {k} usable neighbours; a larger "
            "radius (or none) corrects more"
        )
    return NoiseReduction(
        cleaned=cleaned,
        correction=correction,
        correction_rms=rms,
        noise_before=before,
        noise_after=after,
        suspect=suspect,
        method=method,
        dimension=int(m),
        delay=int(delay),
        manifold_dimension=None if q is None else int(q),
        neighbours=int(k),
        passes=int(passes),
        theiler=int(theiler),
        corrected_fraction=float(fraction),
        warnings=tuple(warnings),
    )


def simple_noise_reduction(
    x,
    dimension: int = 5,
    delay: int = 1,
    *,
    neighbours: int = 20,
    radius: float | None = None,
    min_neighbours: int = 5,
    passes: int = 3,
    theiler: int = 0,
) -> NoiseReduction:
    """Schreiber's (1993) simple nonlinear noise reduction.

    Each pass replaces the middle coordinate x_{i+(m//2)T} of every delay vector by its
    mean over the vector and its ``neighbours`` nearest neighbours (within ``radius`` when
    given). ``passes`` passes with fresh neighbourhoods; ``theiler`` excludes temporal
    neighbours (0 for maps, about the delay for sampled flows).
    """
    x = _series(x)
    m, delay, k, theiler = int(dimension), int(delay), int(neighbours), int(theiler)
    _check(x, m, delay, k, theiler, min_neighbours)
    cleaned, fraction = x, 1.0
    for _ in range(int(passes)):
        cleaned, fraction = _simple_pass(cleaned, m, delay, k, theiler, radius, min_neighbours)
    noise_args = {"delay": delay, "theiler": theiler}
    return _finish(x, cleaned, "simple", m, delay, None, k, passes, theiler, fraction, noise_args)


def projective_noise_reduction(
    x,
    dimension: int = 7,
    delay: int = 1,
    manifold_dimension: int = 2,
    *,
    neighbours: int = 15,
    radius: float | None = None,
    min_neighbours: int = 10,
    passes: int = 3,
    theiler: int = 0,
) -> NoiseReduction:
    """Locally projective noise reduction (Grassberger et al. 1993).

    Each delay vector of dimension ``dimension`` is projected onto the
    ``manifold_dimension`` leading directions of its neighbourhood's weighted covariance;
    each sample takes the mean correction of the vectors containing it. ``passes`` passes
    with fresh neighbourhoods. ``manifold_dimension`` is the dimension of the local
    manifold: 2 for the Hénon map (m = 7), 2-3 for a flow like Lorenz.
    """
    x = _series(x)
    m, delay, q, k, theiler = (int(v) for v in (dimension, delay, manifold_dimension,
                                                  neighbours, theiler))  # fmt: skip
    _check(x, m, delay, k, theiler, min_neighbours)
    if not 1 <= q < m:
        raise InputError(
            f"the manifold dimension must satisfy 1 <= q < m = {m}, got {manifold_dimension}"
        )
    if min_neighbours < q + 1:
        raise InputError(f"a {q}-dimensional fit needs at least {q + 1} neighbours")
    cleaned, fraction = x, 1.0
    for _ in range(int(passes)):
        cleaned, fraction = _projective_pass(
            cleaned, m, delay, q, k, theiler, radius, min_neighbours
        )
    noise_args = {"delay": delay, "theiler": theiler}
    return _finish(x, cleaned, "projective", m, delay, q, k, passes, theiler, fraction, noise_args)


def reduce_noise(x, method: str = "projective", **options) -> NoiseReduction:
    """:func:`projective_noise_reduction` (``method="projective"``) or
    :func:`simple_noise_reduction` (``"simple"``) with ``options``; the one entry point
    for the command line and the pipeline."""
    if method == "projective":
        return projective_noise_reduction(x, **options)
    if method == "simple":
        return simple_noise_reduction(x, **options)
    raise InputError(f"unknown noise reduction {method!r}; use one of {', '.join(METHODS)}")


def denoised_surrogate_test(
    x,
    denoise: Callable[[np.ndarray], np.ndarray],
    *,
    dimension: int = 3,
    delay: int = 1,
    n_surrogates: int = 19,
    kind: str = "iaaft",
    seed: int | None = 0,
) -> SurrogateTest:
    """The surrogate test (:func:`chaosmeas.analysis.surrogates.surrogate_test`) of the
    prediction error of the *denoised* record, with every surrogate denoised the same way,
    so that structure made by the denoising counts for data and surrogates alike.

    ``denoise`` maps a series to its cleaned version, e.g.
    ``lambda s: projective_noise_reduction(s).cleaned``.
    """

    def statistic(series: np.ndarray) -> float:
        return prediction_error(denoise(series), dimension, delay, seed=seed)

    statistic.__name__ = "prediction_error_after_denoising"
    return surrogate_test(x, statistic, n_surrogates, seed=seed, kind=kind, alternative="less")
