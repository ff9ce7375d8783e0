"""Correlation sums C(r) of a delay-embedded series for many embedding dimensions at once.

Grassberger & Procaccia (1983): C_m(r) is the fraction of pairs of delay vectors (eq. (22)
of Popp & Stelter 1990) closer than r. Here, for every m in ``dimensions``,

    C_m(r) = #{(i, j): i < j, j - i > W, ||y_i - y_j||_m < r} / n_pairs,

with a Theiler (1986) window W that drops pairs of vectors close in time, the maximum norm
by default (Euclidean on request) and *strict* inequality. Every m uses the SAME
N - (M-1)T vectors (M = max of ``dimensions``): vector i of dimension m is the first m
coordinates of vector i of dimension M, so the curves differ only by the dimension and
n_pairs is common to all of them.

The counts are exact integers. One pass over a pair serves every m: adding a coordinate
can only increase the distance (for the max norm d_m = max(d_{m-1},
|x_{i+(m-1)T} - x_{j+(m-1)T}|)), so once d reaches the largest radius r_top the pair is
out for every higher m and its walk stops. The vectors are sorted by their first
coordinate, so a vector's walk over its partners stops at the first one more than r_top
away in that coordinate: pairs that are far apart are never visited. Capping the radii at
the top of the scaling region therefore makes the sums far cheaper than all-pair distance
matrices, in time and in memory (one sorted copy of the vectors, 8 N M bytes).

For long records, a random subsample of reference points (as TISEAN ``d2`` does) may be
used *only* above ``subsample_radius``: counts at radii up to it stay exact, and the
increments above it are estimated without bias from the reference points.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from itertools import pairwise

import numpy as np
from numba import njit, prange, types
from numba.extending import intrinsic

from chaosmeas.analysis.embedding import check_embedding_parameters, delay_embed
from chaosmeas.analysis.neighbours import nearest_neighbours
from chaosmeas.errors import InputError

NORMS = ("max", "euclidean")


@dataclass(frozen=True)
class CorrelationSum:
    """Pair counts of a delay-embedded series at log-spaced radii, for several dimensions.

    ``counts[a, k]`` is the number of admissible pairs (i < j, j - i > ``theiler``) of the
    ``n_vectors`` common delay vectors whose distance in dimension ``dimensions[a]`` is
    strictly less than ``radii[k]``. When ``n_reference`` is not None, counts at radii
    above ``subsample_radius`` are unbiased estimates from that many reference points,
    rounded to integers; all counts at or below it are exact.
    """

    radii: np.ndarray
    dimensions: np.ndarray
    counts: np.ndarray
    n_pairs: int
    n_vectors: int
    delay: int
    theiler: int
    norm: str
    n_reference: int | None = None
    subsample_radius: float | None = None

    @property
    def C(self) -> np.ndarray:
        """Correlation sum C_m(r) = counts / n_pairs, shape (M, R)."""
        return self.counts / float(self.n_pairs)


# distances below this many ulps of max|x| are round-off of repeated points, not geometry
ROUND_OFF_DISTANCE = 1e3


def default_theiler(delay: int) -> int:
    """Default Theiler window W = 2T samples.

    The delay (first ACF zero or first MI minimum) is of the order of the decorrelation
    time, so pairs closer in time than two delays are the ones whose closeness is due to
    temporal correlation rather than to the geometry of the attractor (Theiler 1986).
    """
    return 2 * int(delay)


def admissible_pairs(n_vectors: int, theiler: int) -> int:
    """Number of pairs i < j among ``n_vectors`` with j - i > ``theiler``."""
    k = n_vectors - theiler - 1
    return k * (k + 1) // 2 if k > 0 else 0


def minimum_length(max_dimension: int, delay: int, theiler: int) -> int:
    """Shortest series with at least one admissible pair at the top dimension."""
    return (max_dimension - 1) * delay + theiler + 2


# ---------------------------------------------------------------------------------------
# numba kernels
#
# The pair walk runs over the delay vectors sorted by their first coordinate, copied into
# a contiguous (n, M) array Y (8 N M bytes). For vector p only the q > p with
# Y[q, 0] - Y[p, 0] < r_top can be closer than r_top in ANY dimension (the first
# coordinate is part of every m), so the walk over q stops at the first q beyond it.
# Binning a distance d means finding b = #radii <= d (then d < r_k exactly when b <= k).
# A binary search mispredicts a branch at almost every level, which made it the cost of
# the whole kernel; instead the float's bit pattern (monotone in d for d >= 0) indexes a
# table of cells finer than the radii spacing, and one comparison finishes the job.


@intrinsic
def _float_bits(typingctx, value):
    """Reinterpret a float64 as int64 (its IEEE-754 bit pattern)."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return sig, codegen


@dataclass(frozen=True)
class _BinTable:
    table: np.ndarray  # table[c] = #radii below the lower edge of cell c
    base: int  # cell of radii[0]
    shift: int  # cell = (bits of d) >> shift


def _bin_table(radii: np.ndarray) -> _BinTable:
    """Cells of 2^-s octave, with s chosen so that no cell holds two radii.

    Within an octave the float's top mantissa bits grow linearly with d, so a cell spans
    a ratio of at most 1 + 2^-s; when consecutive radii differ by more than that ratio a
    cell contains at most one radius and a single comparison completes the bin index.
    (The kernel still loops on that comparison, so any radii stay exact.)
    """
    # logs, not ratios: radii may span from subnormal to huge floats
    steps = np.diff(np.log2(radii))
    smallest = float(np.min(steps)) if steps.size else 1.0
    if smallest >= 1.0:
        s = 0
    elif smallest > 2.0**-30:
        s = int(np.ceil(-np.log2(np.expm1(smallest * np.log(2.0)))))
    else:
        s = 20
    bits = radii.view(np.int64)
    octaves = int(bits[-1] >> 52) - int(bits[0] >> 52) + 1
    # at most ~2^20 cells (8 MB); the loop in _bin keeps finer radii exact
    s = int(min(s, 20, max(0, int(np.log2(2**20 / octaves)))))
    shift = 52 - s
    base = int(bits[0] >> shift)
    cells = np.arange(base, int(bits[-1] >> shift) + 1, dtype=np.int64)
    low = (cells << shift).view(np.float64)
    table = np.searchsorted(radii, low, side="left").astype(np.int64)
    return _BinTable(table=table, base=base, shift=shift)


@njit(cache=True, inline="always")
def _bin(d, radii, table, base, shift):
    """Number of radii <= d (d >= 0, d < radii[-1])."""
    b = table[max((_float_bits(d) >> shift) - base, 0)]
    # branch-free for the one radius a cell may hold; the loop only runs for radii
    # closer than the finest table allows
    b += radii[b] <= d
    while radii[b] <= d:
        b += 1
    return b


@njit(cache=True, inline="always")
def _pair(Y, p, q, max_m, euclidean, gap, radii, r_top, table, base, shift, hist, row0):
    """Add pair (p, q) to hist[row0 + m - 1, bin(d_m)] for m = 1, 2, ... while d_m < r_top.

    ``gap`` is |Y[p, 0] - Y[q, 0]| (< r_top), the distance in m = 1 for both norms.
    Adding a coordinate never decreases the distance, so the first m with d_m >= r_top
    ends the pair for all higher m.
    """
    if euclidean:
        # sqrt(gap * gap), not gap: the same float operations as the definition
        acc = gap * gap
        d = np.sqrt(acc)
        if d >= r_top:
            return
        hist[row0, _bin(d, radii, table, base, shift)] += 1
        for k in range(1, max_m):
            diff = Y[p, k] - Y[q, k]
            acc += diff * diff
            d = np.sqrt(acc)
            if d >= r_top:
                return
            hist[row0 + k, _bin(d, radii, table, base, shift)] += 1
    else:
        d = gap
        hist[row0, _bin(d, radii, table, base, shift)] += 1
        for k in range(1, max_m):
            d = max(d, abs(Y[p, k] - Y[q, k]))
            if d >= r_top:
                return
            hist[row0 + k, _bin(d, radii, table, base, shift)] += 1


@njit(cache=True)
def _walk(Y, order, p, step, q_stop, radii, theiler, euclidean, table, base, shift, hist, row0):
    """Pairs (p, q) with q running from p + step towards q_stop (step = +1 or -1), up to
    the first q more than r_top away from p in the first coordinate."""
    r_top = radii[radii.size - 1]
    max_m = Y.shape[1]
    y0 = Y[p, 0]
    i = order[p]
    for q in range(p + step, q_stop, step):
        gap = abs(Y[q, 0] - y0)
        if gap >= r_top:
            break
        if abs(order[q] - i) > theiler:
            _pair(Y, p, q, max_m, euclidean, gap, radii, r_top, table, base, shift, hist, row0)


@njit(cache=True, parallel=True)
def _exact_histogram(Y, order, radii, theiler, euclidean, table, base, shift, first, last, hist):
    """Histogram of all admissible pairs with the first (sorted) index p in [first, last).

    ``hist`` has shape (n_blocks * M, R): rows are dealt round-robin to the blocks, each
    with its own M rows (no atomics); round-robin balances the uneven row lengths. The
    walk itself is a plain compiled function: inside ``prange`` the same loop ran ~25 %
    slower.
    """
    n, max_m = Y.shape
    n_blocks = hist.shape[0] // max_m
    for blk in prange(n_blocks):
        for p in range(first + blk, last, n_blocks):
            _walk(Y, order, p, 1, n, radii, theiler, euclidean, table, base, shift, hist,
                  blk * max_m)  # fmt: skip


@njit(cache=True, parallel=True)
def _reference_histogram(Y, order, radii, theiler, euclidean, table, base, shift, refs, hist):
    """Histogram of ordered pairs (p, q), p in ``refs`` (sorted positions), q any vector
    outside p's Theiler window; ``hist`` as in :func:`_exact_histogram`."""
    n, max_m = Y.shape
    n_blocks = hist.shape[0] // max_m
    for blk in prange(n_blocks):
        for a in range(blk, refs.size, n_blocks):
            _walk(Y, order, refs[a], 1, n, radii, theiler, euclidean, table, base, shift,
                  hist, blk * max_m)  # fmt: skip
            _walk(Y, order, refs[a], -1, -1, radii, theiler, euclidean, table, base, shift,
                  hist, blk * max_m)  # fmt: skip


# ---------------------------------------------------------------------------------------
# input checks


def _as_series(x) -> np.ndarray:
    x = np.ascontiguousarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"correlation sums need a one-dimensional series, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = int(np.count_nonzero(~np.isfinite(x)))
        raise InputError(
            f"series contains {bad} non-finite values (NaN or inf); remove or interpolate "
            "them before the analysis"
        )
    return x


def _as_dimensions(dimensions) -> np.ndarray:
    dims = np.atleast_1d(
        np.asarray(list(dimensions) if not np.isscalar(dimensions) else dimensions)
    )
    if dims.size == 0 or dims.ndim != 1:
        raise InputError("give at least one embedding dimension, e.g. dimensions=range(1, 11)")
    if not np.all(dims == np.round(dims)) or np.any(dims < 1):
        raise InputError(f"embedding dimensions must be positive integers, got {dims.tolist()}")
    return np.unique(dims.astype(np.int64))


def _as_radii(radii) -> np.ndarray:
    radii = np.ascontiguousarray(np.atleast_1d(np.asarray(radii, dtype=np.float64)))
    hint = "; or pass radii=None for log-spaced radii that follow the data"
    if radii.ndim != 1 or radii.size == 0:
        raise InputError("radii must be a non-empty one-dimensional sequence" + hint)
    if not np.all(np.isfinite(radii)) or np.any(radii <= 0):
        raise InputError("radii must be finite and positive (log C(r) needs r > 0)" + hint)
    if np.any(np.diff(radii) <= 0):
        raise InputError("radii must be strictly increasing" + hint)
    return radii


def _check_norm(norm: str) -> None:
    if norm not in NORMS:
        raise InputError(f"norm must be one of {NORMS}, got {norm!r}")


def _check_length(n: int, max_m: int, delay: int, theiler: int) -> None:
    need = minimum_length(max_m, delay, theiler)
    if n < need:
        raise InputError(
            f"series of {n} samples is too short for m = {max_m}, delay {delay} and Theiler "
            f"window {theiler}: at least (m-1)T + W + 2 = {need} samples are needed; use a "
            "longer record or smaller dimension, delay or window"
        )


# ---------------------------------------------------------------------------------------
# public functions


def default_radii(
    x,
    n_radii: int = 100,
    *,
    dimension: int = 10,
    delay: int = 1,
    theiler: int | None = None,
    norm: str = "max",
    r_min: float | None = None,
    r_max: float | None = None,
    seed: int | None = None,
) -> np.ndarray:
    """Log-spaced radii that follow the embedded data (not the raw series' spread).

    ``r_max`` defaults to the diameter of the common vector set in ``dimension`` (exact
    for the max norm, an upper bound for the Euclidean norm), nudged up one ulp so that
    C(r_max) = 1. ``r_min`` defaults to the 5 % quantile of the positive nearest-neighbour
    distances (outside the Theiler window) of up to 500 random reference vectors in the
    top dimension: at that scale a few per cent of the points still have a neighbour in
    the highest dimension. Zero distances (quantised data) are ignored, so r_min > 0; when
    every neighbour distance is zero the quantisation step is used. Distances below
    ``ROUND_OFF_DISTANCE`` ulps of max|x| count as zero (round-off, not geometry).
    """
    x = _as_series(x)
    _check_norm(norm)
    check_embedding_parameters(dimension, delay)
    if n_radii < 2:
        raise InputError(f"n_radii must be at least 2, got {n_radii}")
    theiler = default_theiler(delay) if theiler is None else int(theiler)
    _check_length(x.size, dimension, delay, theiler)
    vectors = delay_embed(x, dimension, delay)
    n_vectors = vectors.shape[0]
    euclidean = norm == "euclidean"
    if r_max is None:
        spans = np.ptp(vectors, axis=0)
        diameter = float(np.sqrt(np.sum(spans**2)) if euclidean else np.max(spans))
        if diameter == 0.0:
            raise InputError("series is constant: there is no attractor to measure")
        r_max = float(np.nextafter(diameter, np.inf))
    if r_min is None:
        rng = np.random.default_rng(seed)
        n_ref = min(n_vectors, 500)
        refs = np.sort(rng.choice(n_vectors, size=n_ref, replace=False)).astype(np.int64)
        nearest = nearest_neighbours(vectors, 1, theiler=theiler, queries=refs, norm=norm)
        nn = nearest.distances[:, 0]
        # distances at the level of float64 round-off of the data are zero distances: an
        # exactly periodic signal repeats its points up to ~1e-15, and radii there would
        # measure the rounding, not the attractor (a spurious "plateau")
        resolution = ROUND_OFF_DISTANCE * np.finfo(np.float64).eps * float(np.max(np.abs(x)))
        nn = nn[np.isfinite(nn) & (nn > resolution)]
        if nn.size:
            r_min = float(np.quantile(nn, 0.05))
        else:
            steps = np.diff(np.unique(x))
            steps = steps[steps > resolution]
            r_min = float(steps.min()) if steps.size else 0.0
        # (a periodic orbit of a map repeats exactly: its one step between values can
        # be the diameter itself, leaving no range of radii; below it C is flat, D2 = 0)
        if not 0.0 < 2.0 * r_min < r_max:
            r_min = r_max * 1e-3
    if not 0.0 < r_min < r_max:
        raise InputError(f"need 0 < r_min < r_max, got r_min = {r_min}, r_max = {r_max}")
    return np.geomspace(r_min, r_max, int(n_radii))


def correlation_sum(
    x,
    dimensions: Iterable[int] | int,
    delay: int,
    *,
    radii=None,
    n_radii: int = 100,
    r_min: float | None = None,
    r_max: float | None = None,
    theiler: int | None = None,
    norm: str = "max",
    n_reference: int | None = None,
    subsample_radius: float | None = None,
    seed: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> CorrelationSum:
    """Exact correlation sums C_m(r) (Grassberger & Procaccia 1983) for all m at once.

    Parameters
    ----------
    x : 1-D series (finite).
    dimensions : embedding dimensions m (e.g. ``range(1, 11)``); sorted and de-duplicated.
    delay : delay T in samples.
    radii : increasing positive radii; default :func:`default_radii` with ``n_radii``,
        ``r_min``, ``r_max``. The work shrinks sharply when the largest radius is the top
        of the scaling region rather than the diameter.
    theiler : Theiler window W; pairs with j - i <= W are excluded (default 2T).
    norm : ``"max"`` (default) or ``"euclidean"``.
    n_reference, subsample_radius : when both are given and ``n_reference`` is below the
        number of vectors, radii <= ``subsample_radius`` are counted exactly over all pairs,
        and the counts above it are the exact count at the last such radius plus the
        increment estimated from ``n_reference`` random reference vectors (scaled by
        n_vectors / (2 n_reference), which makes it unbiased), rounded to integers.
        Otherwise every count is exact and ``n_reference`` is recorded as None.
    seed : seed of the reference-point (and default-radius) subsample.
    progress : optional callable receiving the fraction of work done, in [0, 1].
    """
    x = _as_series(x)
    dims = _as_dimensions(dimensions)
    check_embedding_parameters(int(dims[-1]), delay)
    _check_norm(norm)
    delay = int(delay)
    max_m = int(dims[-1])
    theiler = default_theiler(delay) if theiler is None else int(theiler)
    if theiler < 0:
        raise InputError(f"Theiler window must be >= 0 samples, got {theiler}")
    _check_length(x.size, max_m, delay, theiler)
    if radii is None:
        radii = default_radii(
            x, n_radii, dimension=max_m, delay=delay, theiler=theiler, norm=norm,
            r_min=r_min, r_max=r_max, seed=seed,
        )  # fmt: skip
    radii = _as_radii(radii)
    n_vectors = x.size - (max_m - 1) * delay
    n_pairs = admissible_pairs(n_vectors, theiler)
    euclidean = norm == "euclidean"

    subsample = (
        n_reference is not None
        and subsample_radius is not None
        and int(n_reference) < n_vectors
        and subsample_radius < radii[-1]
    )
    if subsample and int(n_reference) < 1:
        raise InputError(f"n_reference must be at least 1, got {n_reference}")
    # radii[:n_exact] are counted over all pairs, the rest from the reference points
    n_exact = (
        int(np.searchsorted(radii, subsample_radius, side="right")) if subsample else radii.size
    )

    # the common vector set, sorted by its first coordinate (stable: ties keep time order)
    vectors = delay_embed(x, max_m, delay)
    order = np.argsort(vectors[:, 0], kind="stable")
    Y = np.ascontiguousarray(vectors[order])
    # one histogram per block of rows (no atomics); 64 blocks balance 2..64 threads
    n_blocks = int(min(64, n_vectors))
    counts = np.zeros((max_m, radii.size), dtype=np.int64)
    if n_exact > 0:
        exact_radii = radii[:n_exact]
        bins = _bin_table(exact_radii)
        hist = np.zeros((n_blocks * max_m, n_exact), dtype=np.int64)
        n_chunks = 1 if progress is None else int(min(50, max(1, n_vectors // 512)))
        edges = np.linspace(0, n_vectors, n_chunks + 1).astype(np.int64)
        for chunk, (first, last) in enumerate(pairwise(edges)):
            _exact_histogram(
                Y, order, exact_radii, theiler, euclidean, bins.table, bins.base, bins.shift,
                first, last, hist,
            )  # fmt: skip
            if progress is not None:
                progress((chunk + 1) / n_chunks * (0.9 if subsample else 1.0))
        per_m = hist.reshape(n_blocks, max_m, n_exact).sum(axis=0)
        counts[:, :n_exact] = np.cumsum(per_m, axis=1)

    if subsample:
        n_reference = int(n_reference)
        rng = np.random.default_rng(seed)
        refs = np.sort(rng.choice(n_vectors, size=n_reference, replace=False)).astype(np.int64)
        bins = _bin_table(radii)
        hist = np.zeros((n_blocks * max_m, radii.size), dtype=np.int64)
        _reference_histogram(
            Y, order, radii, theiler, euclidean, bins.table, bins.base, bins.shift, refs, hist
        )
        per_m = hist.reshape(n_blocks, max_m, radii.size).sum(axis=0)
        # ordered pairs from a uniform sample of reference points: E[sum] = (n_ref/n) 2 P(r),
        # so the scaled increment above the last exact radius is unbiased
        estimate = np.cumsum(per_m, axis=1) * (n_vectors / (2.0 * n_reference))
        base = counts[:, n_exact - 1] - estimate[:, n_exact - 1] if n_exact > 0 else 0.0
        upper = estimate[:, n_exact:] + np.reshape(base, (-1, 1))
        counts[:, n_exact:] = np.rint(upper).astype(np.int64)
        if progress is not None:
            progress(1.0)
    else:
        n_reference = None
        subsample_radius = None
    counts = counts[dims - 1]

    return CorrelationSum(
        radii=radii,
        dimensions=dims,
        counts=counts,
        n_pairs=int(n_pairs),
        n_vectors=int(n_vectors),
        delay=delay,
        theiler=theiler,
        norm=norm,
        n_reference=n_reference,
        subsample_radius=None if subsample_radius is None else float(subsample_radius),
    )
