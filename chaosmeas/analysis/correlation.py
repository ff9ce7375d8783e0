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

from chaosmeas.analysis.embedding import (
    as_series,
    check_embedding_parameters,
    delay_embed,
    minimum_length,
)
from chaosmeas.analysis.neighbours import nearest_neighbours
from chaosmeas.errors import InputError

NORMS = ("max", "euclidean")


@dataclass(frozen=True)
class CorrelationSum:
    """Pair counts of a delay-embedded series at log-spaced radii, for several dimensions.

    ``counts[a, k]`` is the number of admissible pairs (i < j, j - i > ``theiler``) of the
    ``n_vectors`` common delay vectors whose distance in dimension ``dimensions[a]`` is
    strictly less than ``radii[k]``. ``method`` says how they were obtained:

    - ``"exact"``: every admissible pair counted;
    - ``"subsample"``: counts at radii above ``subsample_radius`` are unbiased estimates
      from ``n_reference`` reference points, rounded to integers; below they are exact;
    - ``"fixed_mass"`` (:func:`fixed_mass_correlation_sum`): every count is the estimate
      C_m(r) * n_pairs from reference points added until ``pairs`` at the top dimension
      reached the target; ``references[k]`` reference points were used at radius k
      (``n_reference`` is the largest of them), ``pairs`` and ``errors`` carry the
      statistics.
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
    pairs: np.ndarray | None = None
    c_errors: np.ndarray | None = None
    references: np.ndarray | None = None
    method: str = "exact"

    @property
    def C(self) -> np.ndarray:
        """Correlation sum C_m(r) = counts / n_pairs, shape (M, R)."""
        return self.counts / float(self.n_pairs)

    @property
    def support(self) -> np.ndarray:
        """Pairs actually found at each (m, r), shape (M, R): the statistical weight of
        C_m(r). Equal to ``counts`` for exact sums; for fixed-mass sums the number of
        (reference, partner) pairs closer than r (ordered pairs)."""
        return self.counts if self.pairs is None else self.pairs

    @property
    def errors(self) -> np.ndarray:
        """Standard error of C_m(r), shape (M, R). Fixed-mass sums: the larger of the
        scatter of the reference points' own C (standard error of their mean) and the
        Poisson floor C / sqrt(pairs); exact sums: the Poisson floor C / sqrt(counts)
        (Theiler 1990, sec. 3.5: the error of C is set by the number of pairs)."""
        if self.c_errors is not None:
            return self.c_errors
        with np.errstate(divide="ignore", invalid="ignore"):
            err = self.C / np.sqrt(self.support)
        return np.where(self.support > 0, err, np.inf)


# default_radii reads the neighbour scale from at most this many vectors
RADII_VECTORS = 200_000

# reference points of the fixed-mass pilot (and of blocks above any scaling region)
PILOT_REFERENCES = 20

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
# fixed-mass sums (TISEAN d2's strategy, Hegger, Kantz & Schreiber 1999)
#
# The first coordinates of the vectors are dealt into boxes of equal width (a counting
# sort, O(N), 20 bytes a vector with the first two coordinates copied into box order); a
# reference point visits the boxes within r_top of its
# first coordinate, so it costs its neighbourhood in m = 1, not N. The other coordinates
# are read from the series itself (no (N, M) copy). Radii are processed in blocks, the
# blocks in parallel; within a block reference points are added in one random order
# until the top dimension has ``target`` pairs at the block's smallest radius.


@njit(cache=True)
def _box_sort(x0, lo, width, n_boxes):
    """Vectors dealt into boxes of their first coordinate: members[start[b]:start[b+1]]
    are the vectors (in time order) with first coordinate in box b."""
    n = x0.size
    start = np.zeros(n_boxes + 1, dtype=np.int64)
    boxes = np.empty(n, dtype=np.int32)
    for v in range(n):
        b = min(max(int((x0[v] - lo) / width), 0), n_boxes - 1)
        boxes[v] = b
        start[b + 1] += 1
    for b in range(n_boxes):
        start[b + 1] += start[b]
    fill = start[:-1].copy()
    members = np.empty(n, dtype=np.int32)
    for v in range(n):
        b = boxes[v]
        members[fill[b]] = v
        fill[b] += 1
    return start, members


@njit(cache=True)
def _reference_walk(x, delay, max_m, i, theiler, euclidean, radii, lo, width, start, members,
                    first, second, local):  # fmt: skip
    """local[k, b] += pairs (i, j), j outside i's Theiler window, with d_{k+1}(i, j) in bin b
    (b = #radii <= d), for every m while d_m < radii[-1]. ``first``/``second`` are the
    first two coordinates in box order (read in sequence; only the pairs close in both
    read the series at random). Returns the vectors visited."""
    r_top = radii[radii.size - 1]
    n_boxes = start.size - 1
    x0 = x[i]
    x1 = x[i + delay] if max_m > 1 else 0.0
    b_lo = min(max(int((x0 - r_top - lo) / width), 0), n_boxes - 1)
    b_hi = min(max(int((x0 + r_top - lo) / width), 0), n_boxes - 1)
    visited = start[b_hi + 1] - start[b_lo]
    for s in range(start[b_lo], start[b_hi + 1]):
        gap = abs(first[s] - x0)
        if gap >= r_top:
            continue
        j = members[s]
        if abs(j - i) <= theiler:
            continue
        if euclidean:
            acc = gap * gap
            d = np.sqrt(acc)
            if d >= r_top:
                continue
            local[0, np.searchsorted(radii, d, side="right")] += 1
            for k in range(1, max_m):
                diff = (second[s] - x1) if k == 1 else (x[i + k * delay] - x[j + k * delay])
                acc += diff * diff
                d = np.sqrt(acc)
                if d >= r_top:
                    break
                local[k, np.searchsorted(radii, d, side="right")] += 1
        else:
            d = gap
            local[0, np.searchsorted(radii, d, side="right")] += 1
            for k in range(1, max_m):
                diff = abs(second[s] - x1) if k == 1 else abs(x[i + k * delay] - x[j + k * delay])
                d = max(d, diff)
                if d >= r_top:
                    break
                local[k, np.searchsorted(radii, d, side="right")] += 1
    return visited


@njit(cache=True, parallel=True)
def _fixed_mass(x, delay, max_m, n_vectors, theiler, euclidean, radii, lows, highs, lo, width,
                start, members, first, second, refs, target, min_refs, max_visits, found, mean,
                square, used, tested):  # fmt: skip
    """Per block [lows[c], highs[c]) of radii: add reference points refs[0], refs[1], ...
    until ``found`` at the top dimension and the block's smallest radius reaches
    ``target`` (and at least ``min_refs`` were used), or until the reference points have
    visited ``max_visits`` candidate vectors (after at least 20 of them). ``found`` gets the
    cumulative pair counts, ``mean``/``square`` the sums of each reference's C and C^2,
    ``used[c]`` the
    reference points and ``tested[c]`` the partners they were compared with."""
    for c in prange(lows.size):
        e0, e1 = lows[c], highs[c]
        block = radii[e0:e1]
        rb = e1 - e0
        local = np.zeros((max_m, rb), dtype=np.int64)
        n_used = 0
        n_tested = 0
        visits = 0
        floor = min(min_refs, 20)
        for a in range(refs.size):
            if n_used >= min_refs and found[max_m - 1, e0] >= target:
                break
            if n_used >= floor and visits >= max_visits:
                break
            i = refs[a]
            local[:, :] = 0
            visits += _reference_walk(x, delay, max_m, i, theiler, euclidean, block, lo, width,
                                      start, members, first, second, local)  # fmt: skip
            partners = n_vectors - (min(i, theiler) + min(n_vectors - 1 - i, theiler) + 1)
            n_used += 1
            n_tested += partners
            if partners <= 0:
                continue
            for k in range(max_m):
                acc = 0
                for b in range(rb):
                    acc += local[k, b]
                    found[k, e0 + b] += acc
                    f = acc / partners
                    mean[k, e0 + b] += f
                    square[k, e0 + b] += f * f
        used[c] = n_used
        tested[c] = n_tested


# ---------------------------------------------------------------------------------------
# input checks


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
    # one admissible pair: W + 2 vectors
    need = minimum_length(max_m, delay, theiler + 2)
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
    """Log-spaced radii that follow the embedded data (not the raw series' spread). ``r_max``
    defaults to the diameter of the common vector set in ``dimension`` (exact for the max
    norm, an upper bound for the Euclidean norm), nudged up one ulp so that C(r_max) = 1.
    ``r_min`` defaults to the 5 % quantile of the positive nearest-neighbour distances
    (outside the Theiler window) of up to 500 random reference vectors in the top dimension
    (among the first ``RADII_VECTORS`` vectors of a long record): at that scale a few per
    cent of the points still have a neighbour in the highest dimension. Zero distances
    (quantised data) are ignored, so r_min > 0; when every neighbour distance is zero the
    quantisation step is used. Distances below ``ROUND_OFF_DISTANCE`` ulps of max|x| count
    as zero (round-off, not geometry).
    """
    x = as_series(x)
    _check_norm(norm)
    check_embedding_parameters(dimension, delay)
    if n_radii < 2:
        raise InputError(f"n_radii must be at least 2, got {n_radii}")
    theiler = default_theiler(delay) if theiler is None else int(theiler)
    _check_length(x.size, dimension, delay, theiler)
    vectors = delay_embed(x, dimension, delay)
    euclidean = norm == "euclidean"
    if r_max is None:
        spans = np.ptp(vectors, axis=0)
        diameter = float(np.sqrt(np.sum(spans**2)) if euclidean else np.max(spans))
        if diameter == 0.0:
            raise InputError("series is constant: there is no attractor to measure")
        r_max = float(np.nextafter(diameter, np.inf))
    if r_min is None:
        rng = np.random.default_rng(seed)
        # a long record: the neighbour scale of its first RADII_VECTORS vectors (a tree of
        # 10^7 vectors would cost more than the sums); more data only resolve smaller r
        pool = vectors[:RADII_VECTORS]
        n_ref = min(pool.shape[0], 500)
        refs = np.sort(rng.choice(pool.shape[0], size=n_ref, replace=False)).astype(np.int64)
        nearest = nearest_neighbours(pool, 1, theiler=theiler, queries=refs, norm=norm)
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
    x = as_series(x)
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


def fixed_mass_correlation_sum(
    x,
    dimensions: Iterable[int] | int,
    delay: int,
    *,
    radii=None,
    n_radii: int = 100,
    theiler: int | None = None,
    norm: str = "max",
    target_pairs: int = 1000,
    min_references: int = 1000,
    max_visits: int = 20_000_000,
    saturation: float = 0.2,
    block: int = 8,
    seed: int | None = None,
    progress: Callable[[float], None] | None = None,
) -> CorrelationSum:
    """Correlation sums over the whole record at a cost set by the statistics wanted.

    TISEAN ``d2``'s strategy (Hegger, Kantz & Schreiber 1999; Grassberger 1990): every
    delay vector outside the Theiler window is a partner, but reference points (drawn in
    one random order) are added per block of ``block`` radii only until the top dimension
    has ``target_pairs`` pairs at the block's smallest radius, and at least
    ``min_references`` were used; blocks where C at the top dimension already exceeds
    ``saturation`` at the block's smallest radius (near the attractor's diameter, above
    any scaling region) stop at ``PILOT_REFERENCES``. A block also stops once its
    reference points (at least ``PILOT_REFERENCES``) have visited ``max_visits``
    candidate vectors: the work bound for long records, where a reference point at large
    r visits ~N C_1(r) vectors, and for noise-like data, whose top dimension has few pairs
    even where m = 1 has many; ``errors`` then reflect the fewer reference points. At
    radius r_k with K_k reference points i,

        C_m(r_k) = sum_i #{j: |i - j| > W, ||y_i - y_j||_m < r_k} / sum_i #{j: |i - j| > W},

    an unbiased estimate of the all-pairs C of :func:`correlation_sum`. Its standard error
    (``errors``) is the larger of the scatter of the reference points' own C over
    sqrt(K_k) and the Poisson floor C / sqrt(pairs) (Theiler 1990). ``counts`` holds
    C * n_pairs rounded, so every consumer of :class:`CorrelationSum` reads it as usual;
    ``support`` holds the pairs found. Cost ~ target_pairs * C_1(r) / C_M(r) per block:
    independent of N at fixed statistics, plus an O(N) box sort of the first coordinate.
    """
    x = as_series(x)
    dims = _as_dimensions(dimensions)
    check_embedding_parameters(int(dims[-1]), delay)
    _check_norm(norm)
    delay = int(delay)
    max_m = int(dims[-1])
    theiler = default_theiler(delay) if theiler is None else int(theiler)
    if theiler < 0:
        raise InputError(f"Theiler window must be >= 0 samples, got {theiler}")
    if int(target_pairs) < 1 or int(min_references) < 1 or int(block) < 1:
        raise InputError("target_pairs, min_references and block must be positive integers")
    _check_length(x.size, max_m, delay, theiler)
    if radii is None:
        radii = default_radii(
            x, n_radii, dimension=max_m, delay=delay, theiler=theiler, norm=norm, seed=seed
        )
    radii = _as_radii(radii)
    n_vectors = x.size - (max_m - 1) * delay
    n_pairs = admissible_pairs(n_vectors, theiler)
    if n_vectors >= 2**31:
        raise InputError(f"{n_vectors} delay vectors exceed the 2^31 the box sort indexes")

    first = x[:n_vectors]
    lo, hi = float(first.min()), float(first.max())
    n_boxes = int(max(1, min(n_vectors, 1 << 22)))
    width = max((hi - lo) / n_boxes, float(radii[0]) * 1e-3, np.finfo(float).tiny)
    width *= 1 + 1e-12
    n_boxes = int(min(n_boxes, (hi - lo) / width + 1))
    start, members = _box_sort(first, lo, width, n_boxes)
    # the first two coordinates in box order: the walk reads them in sequence
    box_first = first[members]
    box_second = x[members + delay] if max_m > 1 else box_first
    rng = np.random.default_rng(seed)
    refs = rng.permutation(n_vectors).astype(np.int64)
    edges = np.unique(np.r_[np.arange(0, radii.size, int(block)), radii.size]).astype(np.int64)
    lows, highs = edges[:-1], edges[1:]
    shape = (max_m, radii.size)
    found = np.zeros(shape, dtype=np.int64)
    mean = np.zeros(shape)
    square = np.zeros(shape)
    used = np.zeros(lows.size, dtype=np.int64)
    tested = np.zeros(lows.size, dtype=np.int64)
    euclidean = norm == "euclidean"

    def run(blocks, min_refs):
        sub_used = np.zeros(blocks.size, dtype=np.int64)
        sub_tested = np.zeros(blocks.size, dtype=np.int64)
        for e0, e1 in zip(lows[blocks], highs[blocks], strict=True):
            found[:, e0:e1] = 0
            mean[:, e0:e1] = 0.0
            square[:, e0:e1] = 0.0
        _fixed_mass(
            x, delay, max_m, n_vectors, theiler, euclidean, radii, lows[blocks],
            highs[blocks], lo, width, start, members, box_first, box_second, refs,
            int(target_pairs), int(min_refs),
            int(max_visits), found, mean, square, sub_used, sub_tested,
        )  # fmt: skip
        used[blocks] = sub_used
        tested[blocks] = sub_tested

    # pilot: a few reference points everywhere; then the full statistics wherever the
    # top dimension is below saturation (where a scaling region can lie)
    every = np.arange(lows.size)
    run(every, min(PILOT_REFERENCES, int(min_references)))
    if progress is not None:
        progress(0.2)
    top_c = found[-1, lows] / np.maximum(tested, 1)
    more = every[(top_c < saturation) & (used < n_vectors)]
    if more.size and int(min_references) > PILOT_REFERENCES:
        run(more, int(min_references))
    per_radius = np.repeat(np.arange(lows.size), highs - lows)
    k_refs = used[per_radius].astype(np.float64)
    n_tested = tested[per_radius].astype(np.float64)
    C = found / np.maximum(n_tested, 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_mean = mean / k_refs
        scatter = np.sqrt(np.maximum(square / k_refs - f_mean**2, 0.0) / np.maximum(k_refs - 1, 1))
        poisson = np.where(found > 0, C / np.sqrt(found), np.inf)
    errors = np.maximum(scatter, poisson)
    counts = np.minimum(np.rint(C * n_pairs), n_pairs).astype(np.int64)
    keep = dims - 1
    if progress is not None:
        progress(1.0)
    return CorrelationSum(
        radii=radii,
        dimensions=dims,
        counts=counts[keep],
        n_pairs=int(n_pairs),
        n_vectors=int(n_vectors),
        delay=delay,
        theiler=theiler,
        norm=norm,
        n_reference=int(used.max()),
        subsample_radius=None,
        pairs=found[keep],
        c_errors=errors[keep],
        references=used[per_radius],
        method="fixed_mass",
    )
