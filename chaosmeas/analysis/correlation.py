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

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from itertools import pairwise
from typing import NamedTuple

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
      statistics, ``partners[k]`` the vectors the m >= 2 counts at radius k compared them
      with (the whole record, or a random subset of it at large radii).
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
    partners: np.ndarray | None = None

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

# a fixed-mass block stops after the pilot once its visits reach this many times the cap
WORK_LIMIT = 5

# work charged to a fixed-mass reference point besides the vectors it visits
REFERENCE_COST = 100

# reference points whose cost decides a fixed-mass block's partner subset
PROBE_REFERENCES = 5
# partners of those reference points (a random subset of the record when it is longer; 8192
# cost ~1.2 ms more a block at the large radii for the same D2 errors over 120 seeds)
PROBE_PARTNERS = 1 << 11
# delay coordinates of the space-filling curve the reference points are stratified along
ORDER_COORDINATES = 3
# reference points stratified: more than any block uses (the rest follow at random)
STRATIFIED_REFERENCES = 1 << 16

# radii per fixed-mass block from the smallest radius on, the last width repeated. A block
# shares its reference points and its visit cap among its radii: at the smallest radii the
# cap binds before the target (pair-limited blocks), where a narrow block gives its
# smallest radius more reference points (the noise level's crossover and the plateau's
# start need them); above, a wide block spends one budget on twice the radii. Hénon 5*10^4 /
# Lorenz 2*10^4 (100 default radii, 40 seeds, single thread, one run on an idle machine:
# benchmarks/bench_fixed_mass_seeds.py): blocks of 8 throughout 292 / 273 ms, D2 rms / max
# error against all pairs 0.0031 / 0.0082 and 0.0063 / 0.017; these 214 / 233 ms, 0.0030 /
# 0.0072 and 0.0060 / 0.017. Wider from the 17th radius on (8, 8, 16) loses Lorenz accuracy
# (0.0080 / 0.026), 16 throughout the 1 % noise level of a Lorenz record
# (docs/accuracy_vs_time.md). With the dense walk, the cheaper probe and the m = 1 pass, 120
# seeds: 114 / 130 ms, 0.0032 / 0.0078 and 0.0080 / 0.038 (40 seeds had not seen Lorenz's tail)
DEFAULT_BLOCKS = (8, 8, 8, 8, 16)

# a block whose probe's reference points visited at least DENSE_VISITS vectors each (scaled
# to the record) counts its m >= 2 pairs box by box (:func:`_dense_walk`) when its partners'
# delay vectors fit in DENSE_FLOATS floats (64 MB); the others pair by pair (a short run
# does not repay the dense walk's fixed work: Henon 5*10^4, single thread, per block of
# radii, one run: at 8-77 visits a reference point 7-19 ms pair by pair, 16-20 ms dense; at
# 434 24 -> 17 ms; with partner subsets, ~900, 15-20 -> 8-16 ms). Read at each call: 0
# counts every block densely, inf none (the tests' check that both give the same counts)
DENSE_VISITS = 200.0
DENSE_FLOATS = 1 << 23

# m = 1 counts: scan the sorted run of values closer than a block's largest radius when it
# holds at most this many values per radius of the block (else binary searches)
SCAN_PER_RADIUS = 32

# chunks the m = 1 counts of a fixed-mass sum deal their reference points to
FIRST_COORDINATE_CHUNKS = 16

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
# Radii are processed in blocks, the blocks in parallel. For each block the vectors are
# dealt (a counting sort, O(N), 4 bytes a vector) into a 2-D grid of boxes of side eps =
# the block's largest radius on the first two coordinates (x_i, x_{i+T}), wrapped modulo
# ``bs`` boxes per axis as TISEAN's make_box does: a reference point visits its own box and
# the 8 around it, which hold every vector closer than eps in m >= 2 (max and Euclidean
# norm alike), so its cost is its neighbourhood in the plane, ~N C_2(eps), not N C_1. The
# m = 1 counts need no boxes: the sorted first coordinate gives them (a scan of the run
# closer than the block's largest radius, or two binary searches per radius). A block
# whose first PROBE_REFERENCES reference points visit many vectors each (large radii) then
# deals only a random subset of the vectors into its boxes (the partners of m >= 2).
# A block stops taking reference points once its smallest radius has
# ``target`` pairs in the top dimension (and ``min_refs`` reference points were used),
# or once its reference points have visited ``max_visits`` vectors (after a floor of
# PILOT_REFERENCES).


@njit(cache=True)
def _box_grid(x, delay, vectors, n_vectors, lo, eps, bs):
    """The partners ``vectors`` (indices in time order; empty: all ``n_vectors`` vectors)
    dealt into boxes of side ``eps`` on (x_v, x_{v+T}), box indices modulo ``bs`` (a power
    of two): members[start[c]:start[c+1]] are the partners in box c, in time order, and
    first[...] their x_v. O(partners + bs^2): a subset costs its own size, not the
    record's."""
    ib = bs - 1
    whole = vectors.size == 0
    n = n_vectors if whole else vectors.size
    start = np.zeros(bs * bs + 1, dtype=np.int64)
    cell = np.empty(n, dtype=np.int32)
    for s in range(n):
        v = s if whole else vectors[s]
        cx = int((x[v] - lo) / eps) & ib
        cy = int((x[v + delay] - lo) / eps) & ib
        c = cx * bs + cy
        cell[s] = c
        start[c + 1] += 1
    for c in range(bs * bs):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(max(n, 1), dtype=np.int32)
    first = np.empty(max(n, 1))
    for s in range(n):
        c = cell[s]
        v = s if whole else vectors[s]
        members[fill[c]] = v
        first[fill[c]] = x[v]
        fill[c] += 1
    return start, members, first


@njit(cache=True)
def _in_subset(rank, limit):
    """The vectors v with rank[v] < ``limit``, in time order (one sequential pass)."""
    out = np.empty(limit, dtype=np.int64)
    n = 0
    for v in range(rank.size):
        if rank[v] < limit:
            out[n] = v
            n += 1
    return out[:n]


@njit(cache=True)
def _subset_partners(rank, limit, n_vectors, i, theiler):
    """#{partners j of reference i}: vectors with rank[j] < ``limit`` outside i's Theiler
    window |i - j| <= W."""
    count = min(limit, n_vectors)
    for j in range(max(0, i - theiler), min(n_vectors, i + theiler + 1)):
        if rank[j] < limit:
            count -= 1
    return count


def _sorted_cuts(sorted_first: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Buckets of equal width over the sorted first coordinate: cuts[u] = #values below
    lo + u w (u = 0..U, cuts[U] = n), with (lo, 1 / w), for :func:`_search`. About two
    values a bucket (at most 2^16 buckets)."""
    n = sorted_first.size
    n_buckets = int(max(1, min(n // 2, 1 << 16)))
    lo = float(sorted_first[0]) if n else 0.0
    width = (float(sorted_first[-1]) - lo) / n_buckets if n else 0.0
    inv_width = 1.0 / width if width > 0 else 0.0
    edges = lo + width * np.arange(n_buckets + 1)
    cuts = np.searchsorted(sorted_first, edges, side="left").astype(np.int64)
    cuts[-1] = n
    return cuts, lo, inv_width


@njit(cache=True, inline="always")
def _bucket(v, lo, inv_width, n_buckets):
    """The bucket of :func:`_sorted_cuts` that v falls in (clamped to 0 .. n_buckets - 1)."""
    u = (v - lo) * inv_width
    if u >= n_buckets - 1:
        return n_buckets - 1
    if u >= 1.0:
        return int(u)
    return 0


@njit(cache=True, inline="always")
def _search(sorted_first, cuts, lo, inv_width, v, right):
    """np.searchsorted(sorted_first, v, side="right" if right else "left"), searched in
    the buckets around v (:func:`_sorted_cuts`) instead of the whole array: a binary search
    over a whole record mispredicts a branch at each of its ~log2 N levels. Exact for any
    v: a position at the edge of the buckets searched is checked, and the whole array
    searched when it may lie beyond them."""
    n_buckets = cuts.size - 1
    k = _bucket(v, lo, inv_width, n_buckets)
    a0 = cuts[max(k - 1, 0)]
    b0 = cuts[min(k + 2, n_buckets)]
    n = sorted_first.size
    if right:
        p = a0 + np.searchsorted(sorted_first[a0:b0], v, side="right")
        if (p == a0 and a0 > 0 and sorted_first[a0 - 1] > v) or (
            p == b0 and b0 < n and sorted_first[b0] <= v
        ):
            p = np.searchsorted(sorted_first, v, side="right")
    else:
        p = a0 + np.searchsorted(sorted_first[a0:b0], v, side="left")
        if (p == a0 and a0 > 0 and sorted_first[a0 - 1] >= v) or (
            p == b0 and b0 < n and sorted_first[b0] < v
        ):
            p = np.searchsorted(sorted_first, v, side="left")
    return p


@njit(cache=True, inline="always")
def _sorted_run(index, n_vectors, x0, r):
    """(a, b): sorted_first[a:b] are the values v with |v - x0| < r (the same comparison as
    the pair walk, so counts from it are exact), by two bucketed binary searches (``index``
    = (sorted first coordinate, its :func:`_sorted_cuts`))."""
    sorted_first, cuts, lo, inv_width = index
    a = _search(sorted_first, cuts, lo, inv_width, x0 - r, False)
    while a > 0 and abs(sorted_first[a - 1] - x0) < r:
        a -= 1
    while a < n_vectors and not abs(sorted_first[a] - x0) < r:
        a += 1
    b = _search(sorted_first, cuts, lo, inv_width, x0 + r, True)
    while b < n_vectors and abs(sorted_first[b] - x0) < r:
        b += 1
    while b > a and not abs(sorted_first[b - 1] - x0) < r:
        b -= 1
    return a, b


@njit(cache=True)
def _first_coordinate_counts(x, index, n_vectors, i, theiler, block, bins, hist, counts):
    """counts[b] = #{j outside i's Theiler window: |x_j - x_i| < block[b]} for the block's
    radii: the values closer than its largest radius are one run of the sorted first
    coordinate; a short run is scanned and binned (``hist``, by the bit table as the pair
    walk bins, ``bins`` as in :func:`_count_pair`), a long one gets two binary searches
    per radius (:func:`_sorted_run`). The Theiler window is binned once for all radii."""
    sorted_first = index[0]
    radii, table, base, shift, e0 = bins
    rb = block.size
    r_top = block[rb - 1]
    x0 = x[i]
    for k in range(rb + 1):
        hist[k] = 0
    for j in range(max(0, i - theiler), min(n_vectors, i + theiler + 1)):
        d = abs(x[j] - x0)
        if d < r_top:
            hist[max(_bin(d, radii, table, base, shift) - e0, 0)] -= 1
    a, b = _sorted_run(index, n_vectors, x0, r_top)
    if b - a > SCAN_PER_RADIUS * rb:
        acc = 0
        for k in range(rb):
            acc += hist[k]
            a_k, b_k = _sorted_run(index, n_vectors, x0, block[k])
            counts[k] = b_k - a_k + acc
        return
    for s in range(a, b):
        d = abs(sorted_first[s] - x0)
        if d < r_top:
            hist[max(_bin(d, radii, table, base, shift) - e0, 0)] += 1
    acc = 0
    for k in range(rb):
        acc += hist[k]
        counts[k] = acc


@njit(cache=True, inline="always")
def _count_pair(x, delay, max_m, i, j, g0, g1, euclidean, bins, r_top, local, weight):
    """local[k, b] += weight for the pair (i, j) of first-coordinate gaps g0, g1 (both < r_top),
    with d_{k+1}(i, j) in bin b (b = #radii of the block <= d), for m = 2, 3, ... while
    d_m < r_top. ``bins`` = (radii, table, base, shift, e0): all radii, their
    :class:`_BinTable` and the block's first radius index; a distance is binned by the
    table (:func:`_bin`), not by stepping along the radii, whose data-dependent exit
    mispredicted branches (Henon 5e4, 1000 reference points of a large-radius block, one
    run: 15.7 -> 13.6 ns a visit at m = 2, 33.9 -> 27.8 at m = 10; counts identical)."""
    radii, table, base, shift, e0 = bins
    if euclidean:
        acc = g0 * g0 + g1 * g1
        d = np.sqrt(acc)
        if d >= r_top:
            return
        local[1, max(_bin(d, radii, table, base, shift) - e0, 0)] += weight
        for k in range(2, max_m):
            diff = x[i + k * delay] - x[j + k * delay]
            acc += diff * diff
            d = np.sqrt(acc)
            if d >= r_top:
                break
            local[k, max(_bin(d, radii, table, base, shift) - e0, 0)] += weight
    else:
        # every level is binned: looking the bin up only when the distance grows (a
        # data-dependent branch) was slower, 39.5 -> 50.4 ns a pair at large radii
        d = max(g0, g1)
        local[1, max(_bin(d, radii, table, base, shift) - e0, 0)] += weight
        for k in range(2, max_m):
            d = max(d, abs(x[i + k * delay] - x[j + k * delay]))
            if d >= r_top:
                break
            local[k, max(_bin(d, radii, table, base, shift) - e0, 0)] += weight


@njit(cache=True)
def _box_walk(x, delay, max_m, i, theiler, euclidean, bins, r_top, lo, eps, bs, start,
              members, first, local):  # fmt: skip
    """local[k, b] += pairs (i, j), j outside i's Theiler window, with d_{k+1}(i, j) in bin b
    (b = #radii <= d), for m = 2, 3, ... while d_m < r_top (<= eps), j from the 9 boxes
    around i. Returns the vectors visited."""
    ib = bs - 1
    x0 = x[i]
    x1 = x[i + delay]
    cx = int((x0 - lo) / eps)
    cy = int((x1 - lo) / eps)
    visited = 0
    for ax in range(cx - 1, cx + 2):
        for ay in range(cy - 1, cy + 2):
            c = (ax & ib) * bs + (ay & ib)
            visited += start[c + 1] - start[c]
            for s in range(start[c], start[c + 1]):
                g0 = abs(first[s] - x0)
                if g0 >= r_top:
                    continue
                j = members[s]
                g1 = abs(x[j + delay] - x1)
                if g1 >= r_top or abs(j - i) <= theiler:
                    continue
                _count_pair(x, delay, max_m, i, j, g0, g1, euclidean, bins, r_top, local, 1)
    return visited


@njit(cache=True, inline="always")
def _near_box(v, lo, eps, ib, c):
    """Whether value v's box index (side ``eps``, modulo ib + 1, as :func:`_box_grid` deals
    them) is one of c - 1, c, c + 1."""
    return ((int((v - lo) / eps) & ib) - (c - 1)) & ib <= 2


@njit(cache=True)
def _scan_walk(x, delay, max_m, vectors, n_vectors, i, theiler, euclidean, bins, r_top, lo, eps,
               bs, local):  # fmt: skip
    """:func:`_box_walk` without a grid: every partner in ``vectors`` (time order; empty:
    all ``n_vectors``) is tested for the 9 boxes around i (the same box arithmetic as
    :func:`_box_grid`, so the same pairs and visits), in one sequential pass. Cheaper than
    dealing the partners into boxes for a few reference points (a block's probe, before
    it knows whether its partners will be a subset)."""
    ib = bs - 1
    x0 = x[i]
    x1 = x[i + delay]
    cx = int((x0 - lo) / eps)
    cy = int((x1 - lo) / eps)
    whole = vectors.size == 0
    n = n_vectors if whole else vectors.size
    visited = 0
    for s in range(n):
        j = s if whole else vectors[s]
        if not (_near_box(x[j], lo, eps, ib, cx) and _near_box(x[j + delay], lo, eps, ib, cy)):
            continue
        visited += 1
        g0 = abs(x[j] - x0)
        if g0 >= r_top:
            continue
        g1 = abs(x[j + delay] - x1)
        if g1 >= r_top or abs(j - i) <= theiler:
            continue
        _count_pair(x, delay, max_m, i, j, g0, g1, euclidean, bins, r_top, local, 1)
    return visited


@njit(cache=True)
def _box_embedding(x, delay, max_m, members, n):
    """Y[k, s] = x[members[s] + k T] for the first ``n`` partners in box order: the delay
    vectors of a box grid's partners as contiguous rows, for :func:`_dense_run`."""
    Y = np.empty((max_m, max(n, 1)))
    for k in range(max_m):
        offset = k * delay
        for s in range(n):
            Y[k, s] = x[members[s] + offset]
    return Y


@njit(cache=True, inline="always")
def _count_below(d, t, block, local, k):
    """local[k, q] += #{u < t: r_{q-1} <= d[u] < r_q} for the block's radii r_q (every d < its
    largest radius): one count per radius, loops the compiler vectorises."""
    rb = block.size
    below = 0
    for q in range(rb - 1):
        r = block[q]
        c = 0
        for u in range(t):
            c += d[u] < r
        local[k, q] += c - below
        below = c
    local[k, rb - 1] += t - below


@njit(cache=True)
def _dense_run(Y, a, b, y, max_m, euclidean, block, local, d, acc, idx):
    """local[k, q] += pairs (i, s), s in [a, b) of the box-ordered partners ``Y``, whose
    d_{k+1} lies in bin q of the block, dimension by dimension: the partners still closer
    than the block's largest radius are kept in a list (appended to without a branch), their
    next coordinate added and the list shortened, and each dimension's distances counted
    radius by radius (:func:`_count_below`): no branch per pair on where it stops, as in
    the pair walk (:func:`_count_pair`), whose cost at large neighbourhoods that was. The
    same float operations as :func:`_count_pair`, so the same counts."""
    r_top = block[block.size - 1]
    y0 = y[0]
    y1 = y[1]
    t = 0
    if euclidean:
        for s in range(a, b):
            g0 = Y[0, s] - y0
            g1 = Y[1, s] - y1
            sq = g0 * g0 + g1 * g1
            dist = np.sqrt(sq)
            idx[t] = s
            acc[t] = sq
            d[t] = dist
            t += dist < r_top
    else:
        for s in range(a, b):
            dist = max(abs(Y[0, s] - y0), abs(Y[1, s] - y1))
            idx[t] = s
            d[t] = dist
            t += dist < r_top
    for k in range(1, max_m):
        if k >= 2:
            yk = y[k]
            kept = 0
            if euclidean:
                for u in range(t):
                    s = idx[u]
                    diff = Y[k, s] - yk
                    sq = acc[u] + diff * diff
                    dist = np.sqrt(sq)
                    idx[kept] = s
                    acc[kept] = sq
                    d[kept] = dist
                    kept += dist < r_top
            else:
                for u in range(t):
                    s = idx[u]
                    dist = max(d[u], abs(Y[k, s] - yk))
                    idx[kept] = s
                    d[kept] = dist
                    kept += dist < r_top
            t = kept
        if t == 0:
            return
        _count_below(d, t, block, local, k)


@njit(cache=True)
def _dense_walk(x, Y, delay, max_m, i, theiler, euclidean, bins, block, lo, eps, bs, start,
                rank, limit, n_vectors, local, y, d, acc, idx):  # fmt: skip
    """:func:`_box_walk` by :func:`_dense_run`: the 9 boxes around i as at most 3 runs of
    consecutive boxes, each counted whole, then the partners inside i's Theiler window
    (i itself among them) taken out again pair by pair. Returns the vectors visited."""
    ib = bs - 1
    for k in range(max_m):
        y[k] = x[i + k * delay]
    cx = int((y[0] - lo) / eps)
    cy = int((y[1] - lo) / eps)
    visited = 0
    for ax in range(cx - 1, cx + 2):
        row = (ax & ib) * bs
        c0 = (cy - 1) & ib
        if c0 + 2 <= ib:  # the three boxes (ax, cy - 1 .. cy + 1) are consecutive
            a, b = start[row + c0], start[row + c0 + 3]
            visited += b - a
            if b > a:
                _dense_run(Y, a, b, y, max_m, euclidean, block, local, d, acc, idx)
        else:
            for ay in range(cy - 1, cy + 2):
                c = row + (ay & ib)
                a, b = start[c], start[c + 1]
                visited += b - a
                if b > a:
                    _dense_run(Y, a, b, y, max_m, euclidean, block, local, d, acc, idx)
    r_top = block[block.size - 1]
    for j in range(max(0, i - theiler), min(n_vectors, i + theiler + 1)):
        if limit < n_vectors and rank[j] >= limit:
            continue  # not a partner
        if not (_near_box(x[j], lo, eps, ib, cx) and _near_box(x[j + delay], lo, eps, ib, cy)):
            continue  # not in the boxes visited
        g0 = abs(x[j] - y[0])
        g1 = abs(x[j + delay] - y[1])
        if g0 < r_top and g1 < r_top:
            _count_pair(x, delay, max_m, i, j, g0, g1, euclidean, bins, r_top, local, -1)
    return visited


class _FixedMassData(NamedTuple):
    """The arrays a fixed-mass sum reads: the series, its sorted first coordinate, the
    reference points in drawing order (``refs``), the random order partner subsets are
    drawn in (``pool``) and each vector's place in it (``rank``), the radii, the radii the
    box grids are sided with, and the blocks of radii
    [lows[c], highs[c])."""

    x: np.ndarray
    sorted_first: np.ndarray
    cuts: np.ndarray
    refs: np.ndarray
    pool: np.ndarray
    rank: np.ndarray
    radii: np.ndarray
    grid_radii: np.ndarray
    lows: np.ndarray
    highs: np.ndarray
    bin_table: np.ndarray


class _FixedMassRules(NamedTuple):
    """The embedding and the stop rules of a fixed-mass sum (see
    :func:`fixed_mass_correlation_sum`)."""

    delay: int
    max_m: int
    n_vectors: int
    theiler: int
    euclidean: bool
    lo: float
    bs: int
    target: int
    min_refs: int
    max_visits: int
    work_limit: int
    pilot: int
    saturation: float
    ref_visits: float
    min_partners: int
    bin_base: int
    bin_shift: int
    cut_lo: float
    cut_inv_width: float
    dense_visits: float


class _FixedMassSums(NamedTuple):
    """What a fixed-mass sum accumulates, per (m, radius): pairs found, the sums of each
    reference point's C and C^2; per radius: reference points used; per (row, radius) the
    partners they were compared with (row 0: m = 1, row 1: m >= 2) and the size of the
    m >= 2 partner set."""

    found: np.ndarray
    mean: np.ndarray
    square: np.ndarray
    used: np.ndarray
    tested: np.ndarray
    subset: np.ndarray


@njit(cache=True, parallel=True)
def _fixed_mass(data, rules, out):
    """Per block [lows[c], highs[c]) of radii: add reference points refs[0], refs[1], ...
    until found[M-1] at the block's smallest radius reaches ``target`` (and at least
    ``min_refs`` were used; ``pilot`` once C_M there exceeds ``saturation``), or until the
    block's reference points have visited ``max_visits`` vectors (after at least
    ``pilot`` of them). After the ``pilot`` reference points, a block whose reference
    points visit more than ``ref_visits`` vectors each takes its partners in m >= 2 from the
    first ``limit`` vectors of ``pool`` only (a random subset, at least
    ``min_partners``), so that each later reference point costs ~``ref_visits``."""
    x, refs, rank = data.x, data.refs, data.rank
    index = (data.sorted_first, data.cuts, rules.cut_lo, rules.cut_inv_width)
    pool = data.pool
    radii, grid_radii, lows, highs = data.radii, data.grid_radii, data.lows, data.highs
    delay, max_m, n_vectors, theiler = rules.delay, rules.max_m, rules.n_vectors, rules.theiler
    euclidean, lo, bs = rules.euclidean, rules.lo, rules.bs
    target, min_refs, pilot = rules.target, rules.min_refs, rules.pilot
    saturation = rules.saturation
    max_visits, work_limit = rules.max_visits, rules.work_limit
    ref_visits, min_partners = rules.ref_visits, rules.min_partners
    found, mean, square, used, tested = out.found, out.mean, out.square, out.used, out.tested
    subsets = out.subset
    for c in prange(lows.size):
        e0, e1 = lows[c], highs[c]
        rb = e1 - e0
        block = radii[e0:e1].copy()
        eps = grid_radii[e1 - 1]
        eps_top = block[rb - 1]
        bins = (radii, data.bin_table, rules.bin_base, rules.bin_shift, e0)
        # the m >= 2 partners: the vectors of rank < limit. The probe's reference points
        # take the first PROBE_PARTNERS of them, found by a sequential scan (no grid); their
        # cost, scaled to the whole record, then decides whether the grid holds every
        # vector or a subset (a probe over every vector cost 5 N visits a block at the
        # large radii, a third of the time of a Henon record of 5e4)
        probe = min(n_vectors, PROBE_PARTNERS) if max_m > 1 else n_vectors
        limit = probe
        probe_partners = np.sort(pool[:probe]) if probe < n_vectors else pool[:0]
        gridded = False
        dense = False
        Y = np.zeros((1, 1))
        y_buf = np.empty(max_m)
        d_buf = np.empty(1)
        acc_buf = np.empty(1)
        idx_buf = np.empty(1, dtype=np.int64)
        start = np.zeros(2, dtype=np.int64)
        members = np.zeros(1, dtype=np.int32)
        first = np.zeros(1)
        local = np.zeros((max_m, rb + 1), dtype=np.int64)
        hist1 = np.zeros(rb + 1, dtype=np.int64)
        counts1 = np.zeros(rb, dtype=np.int64)
        # the block's own sums (written back at the end: no two threads share a line)
        f_found = np.zeros((max_m, rb), dtype=np.int64)
        f_mean = np.zeros((max_m, rb))
        f_square = np.zeros((max_m, rb))
        f_used = np.zeros(rb, dtype=np.int64)
        f_tested1 = np.zeros(rb, dtype=np.int64)
        f_tested = np.zeros(rb, dtype=np.int64)
        visits = 0
        floor = min(min_refs, pilot)
        need = min_refs
        for a in range(refs.size):
            if a == PROBE_REFERENCES and max_m > 1:
                # the first reference points' cost decides the partner subset
                per_ref = (visits - REFERENCE_COST * a) / a * (n_vectors / probe)
                limit = n_vectors
                if per_ref > ref_visits:
                    limit = min(limit, max(min_partners, int(n_vectors * ref_visits / per_ref)))
                if limit >= n_vectors:
                    partners_now = np.empty(0, dtype=np.int64)  # every vector
                elif 16 * limit < n_vectors:
                    partners_now = np.sort(pool[:limit])  # a small subset: sort it
                else:
                    partners_now = _in_subset(rank, limit)  # a large one: filter in order
                start, members, first = _box_grid(x, delay, partners_now, n_vectors, lo, eps, bs)
                gridded = True
                # large neighbourhoods: their pairs counted box by box, dimension by dimension
                n_members = start[start.size - 1]
                dense = per_ref >= rules.dense_visits and n_members * max_m <= DENSE_FLOATS
                if dense:
                    Y = _box_embedding(x, delay, max_m, members, n_members)
                    d_buf = np.empty(max(n_members, 1))
                    acc_buf = np.empty(max(n_members, 1) if euclidean else 1)
                    idx_buf = np.empty(max(n_members, 1), dtype=np.int64)
            if a >= floor:
                # above any scaling region (C_M already large at the block's smallest
                # radius) the pilot's reference points suffice
                if f_found[max_m - 1, 0] >= saturation * f_tested[0]:
                    need = floor
                # the visit cap stops the pursuit of the target once ``need`` reference
                # points were used, and ``work_limit`` visits after the pilot
                if visits >= max_visits and (a >= need or visits >= work_limit):
                    break
            # the block's radii stop together, when its smallest radius has its target:
            # every radius of a block then rests on the same reference points, so the
            # local slopes between them carry no extra noise from differing samples (a
            # per-radius stop made them ragged enough to lose the scaling region of
            # noisy Henon and model B records of the labelled set)
            if f_used[0] >= need and f_found[max_m - 1, 0] >= target:
                break
            i = refs[a]
            partners1 = n_vectors - (min(i, theiler) + min(n_vectors - 1 - i, theiler) + 1)
            partners = partners1
            if limit < n_vectors:
                partners = _subset_partners(rank, limit, n_vectors, i, theiler)
            # a reference point's fixed cost (its 9 boxes, binary searches, sums) counts
            # as REFERENCE_COST visits, so that the cap bounds the work at small radii too
            visits += REFERENCE_COST
            if max_m > 1:
                if dense:
                    visits += _dense_walk(x, Y, delay, max_m, i, theiler, euclidean, bins,
                                          block, lo, eps, bs, start, rank, limit, n_vectors,
                                          local, y_buf, d_buf, acc_buf, idx_buf)  # fmt: skip
                elif gridded:
                    visits += _box_walk(x, delay, max_m, i, theiler, euclidean, bins,
                                        eps_top, lo, eps, bs, start, members, first,
                                        local)  # fmt: skip
                else:
                    visits += _scan_walk(x, delay, max_m, probe_partners, n_vectors, i,
                                         theiler, euclidean, bins, eps_top, lo, eps, bs,
                                         local)  # fmt: skip
            for b in range(rb):
                f_used[b] += 1
                f_tested1[b] += partners1
                f_tested[b] += partners
            if partners1 > 0 and max_m == 1:
                # (with m >= 2 the m = 1 counts follow the blocks: _first_coordinate_sums)
                inv = 1.0 / partners1
                _first_coordinate_counts(x, index, n_vectors, i, theiler, block, bins, hist1,
                                         counts1)  # fmt: skip
                for b in range(rb):
                    n1 = counts1[b]
                    f_found[0, b] += n1
                    f = n1 * inv
                    f_mean[0, b] += f
                    f_square[0, b] += f * f
            if partners <= 0:
                continue  # no partner outside the window: the walk wrote nothing
            # the walk's counts, summed over the radii and cleared for the next reference
            # point; a pair closer than the block's top radius in m is so in m - 1 too, so
            # the first m without one ends the rows it wrote
            inv = 1.0 / partners
            for m in range(1, max_m):
                acc = 0
                for b in range(rb):
                    acc += local[m, b]
                    local[m, b] = 0
                    f_found[m, b] += acc
                    f = acc * inv
                    f_mean[m, b] += f
                    f_square[m, b] += f * f
                if acc == 0:
                    break
        for b in range(rb):
            subsets[e0 + b] = limit
            used[e0 + b] = f_used[b]
            tested[0, e0 + b] = f_tested1[b]
            tested[1, e0 + b] = f_tested[b]
            for m in range(max_m):
                found[m, e0 + b] = f_found[m, b]
                mean[m, e0 + b] = f_mean[m, b]
                square[m, e0 + b] = f_square[m, b]


@njit(cache=True, parallel=True)
def _first_coordinate_sums(data, rules, used, found, mean, square):
    """The m = 1 counts of a fixed-mass sum with m >= 2, once its blocks have stopped
    (``used``: their reference points): reference point refs[a] serves every block that
    used more than a of them, and where those blocks' runs of the sorted first coordinate
    are short, one scan of the longest (binned over all radii, as the pair walk bins)
    gives the counts of all of them; the other blocks count theirs as inside a block
    (:func:`_first_coordinate_counts`).
    Inside a block each reference point scanned its run at the block's largest radius: the
    runs of the small-radius blocks, nested, were scanned once per block. The m = 1
    counts do not steer the blocks' stops (the top dimension's do), so they can wait.
    Writes found[0], mean[0], square[0]; the reference points are dealt to
    FIRST_COORDINATE_CHUNKS chunks (a fixed number: the sums do not depend on the threads)."""
    x, refs = data.x, data.refs
    index = (data.sorted_first, data.cuts, rules.cut_lo, rules.cut_inv_width)
    sorted_first, cuts = data.sorted_first, data.cuts
    radii, lows, highs, table = data.radii, data.lows, data.highs, data.bin_table
    base, shift = rules.bin_base, rules.bin_shift
    n_vectors, theiler = rules.n_vectors, rules.theiler
    n_radii = radii.size
    n_blocks = lows.size
    k_block = np.empty(n_blocks, dtype=np.int64)
    for c in range(n_blocks):
        k_block[c] = used[lows[c]]
    k_max = k_block.max()
    n_chunks = FIRST_COORDINATE_CHUNKS
    c_found = np.zeros((n_chunks, n_radii), dtype=np.int64)
    c_mean = np.zeros((n_chunks, n_radii))
    c_square = np.zeros((n_chunks, n_radii))
    n_buckets = cuts.size - 1
    widest = 0
    for c in range(n_blocks):
        widest = max(widest, highs[c] - lows[c])
    for ch in prange(n_chunks):
        hist = np.zeros(n_radii + 1, dtype=np.int64)
        hist1 = np.zeros(widest + 1, dtype=np.int64)
        counts1 = np.zeros(widest, dtype=np.int64)
        for a in range(ch, k_max, n_chunks):
            i = refs[a]
            partners1 = n_vectors - (min(i, theiler) + min(n_vectors - 1 - i, theiler) + 1)
            if partners1 <= 0:
                continue
            x0 = x[i]
            # the radii below scan_hi: those of the blocks served whose run is short (the
            # bucket table bounds a run's length without a search), counted by one scan
            scan_hi = 0
            for c in range(n_blocks):
                if k_block[c] <= a:
                    continue
                r = radii[highs[c] - 1]
                ua = _bucket(x0 - r, rules.cut_lo, rules.cut_inv_width, n_buckets)
                ub = _bucket(x0 + r, rules.cut_lo, rules.cut_inv_width, n_buckets)
                if cuts[ub + 1] - cuts[ua] > SCAN_PER_RADIUS * (highs[c] - lows[c]):
                    break
                scan_hi = highs[c]
            if scan_hi > 0:
                r_scan = radii[scan_hi - 1]
                for k in range(scan_hi):
                    hist[k] = 0
                # the run closer than r_scan, less the Theiler window, binned over all radii
                for j in range(max(0, i - theiler), min(n_vectors, i + theiler + 1)):
                    d = abs(x[j] - x0)
                    if d < r_scan:
                        hist[_bin(d, radii, table, base, shift)] -= 1
                sa, sb = _sorted_run(index, n_vectors, x0, r_scan)
                for s in range(sa, sb):
                    hist[_bin(abs(sorted_first[s] - x0), radii, table, base, shift)] += 1
                for k in range(1, scan_hi):
                    hist[k] += hist[k - 1]  # counts at radius k
            inv = 1.0 / partners1
            for c in range(n_blocks):
                if k_block[c] <= a:
                    continue
                e0, e1 = lows[c], highs[c]
                if e1 > scan_hi:
                    bins = (radii, table, base, shift, e0)
                    _first_coordinate_counts(x, index, n_vectors, i, theiler, radii[e0:e1],
                                             bins, hist1, counts1)  # fmt: skip
                for k in range(e0, e1):
                    n1 = hist[k] if e1 <= scan_hi else counts1[k - e0]
                    c_found[ch, k] += n1
                    f = n1 * inv
                    c_mean[ch, k] += f
                    c_square[ch, k] += f * f
    for k in range(n_radii):
        total = 0
        sum_f = 0.0
        sum_f2 = 0.0
        for ch in range(n_chunks):
            total += c_found[ch, k]
            sum_f += c_mean[ch, k]
            sum_f2 += c_square[ch, k]
        found[0, k] = total
        mean[0, k] = sum_f
        square[0, k] = sum_f2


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


def _checked_sum_arguments(x, dimensions, delay, theiler, norm):
    """The series, dimensions, delay and Theiler window of a correlation sum, checked
    (the window defaults to :func:`default_theiler`)."""
    x = as_series(x)
    dims = _as_dimensions(dimensions)
    check_embedding_parameters(int(dims[-1]), delay)
    _check_norm(norm)
    delay = int(delay)
    theiler = default_theiler(delay) if theiler is None else int(theiler)
    if theiler < 0:
        raise InputError(f"Theiler window must be >= 0 samples, got {theiler}")
    return x, dims, delay, theiler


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
    x, dims, delay, theiler = _checked_sum_arguments(x, dimensions, delay, theiler, norm)
    max_m = int(dims[-1])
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


@njit(cache=True, inline="always")
def _spread_bits(q, coordinates):
    """q with its bit b moved to bit b * ``coordinates``: masks and shifts for 1, 2 or 3
    coordinates (q below 2^(64 // coordinates)), a loop over the bits beyond."""
    if coordinates == 1:
        return q
    if coordinates == 2:
        q &= np.uint64(0xFFFFFFFF)
        q = (q | (q << np.uint64(16))) & np.uint64(0x0000FFFF0000FFFF)
        q = (q | (q << np.uint64(8))) & np.uint64(0x00FF00FF00FF00FF)
        q = (q | (q << np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
        q = (q | (q << np.uint64(2))) & np.uint64(0x3333333333333333)
        return (q | (q << np.uint64(1))) & np.uint64(0x5555555555555555)
    if coordinates == 3:
        q &= np.uint64(0x1FFFFF)
        q = (q | (q << np.uint64(32))) & np.uint64(0x001F00000000FFFF)
        q = (q | (q << np.uint64(16))) & np.uint64(0x001F0000FF0000FF)
        q = (q | (q << np.uint64(8))) & np.uint64(0x100F00F00F00F00F)
        q = (q | (q << np.uint64(4))) & np.uint64(0x10C30C30C30C30C3)
        return (q | (q << np.uint64(2))) & np.uint64(0x1249249249249249)
    out = np.uint64(0)
    for b in range(64 // coordinates):
        out |= ((q >> np.uint64(b)) & np.uint64(1)) << np.uint64(b * coordinates)
    return out


@njit(cache=True)
def _morton_keys(x, head, delay, coordinates, levels, lo, scale):
    """Morton (Z-order) keys of the delay vectors ``head``: bit b of coordinate k's
    ``levels``-bit grid index goes to bit k + b * coordinates of the key (one pass, the
    bits spread by masks: the numpy version, a vector operation per bit, was most of the
    order's 21 ms at 5e4, a loop over the bits 3 ms)."""
    key = np.zeros(head.size, dtype=np.uint64)
    for s in range(head.size):
        v = head[s]
        out = np.uint64(0)
        for k in range(coordinates):
            q = np.uint64((x[v + k * delay] - lo) * scale)
            out |= _spread_bits(q, coordinates) << np.uint64(k)
        key[s] = out
    return key


@njit(cache=True)
def _van_der_corput_order(n, shift, bits):
    """The positions 0..n-1 ordered by the bit reversal (over ``bits`` bits) of
    (position + shift) mod n: distinct values below 2^bits, placed by value (a stable
    argsort of them gives the same order)."""
    slot = np.full(1 << bits, -1, dtype=np.int64)
    for s in range(n):
        place = (s + shift) % n
        reversed_place = 0
        for b in range(bits):
            reversed_place |= ((place >> b) & 1) << (bits - 1 - b)
        slot[reversed_place] = s
    out = np.empty(n, dtype=np.int64)
    k = 0
    for value in range(slot.size):
        if slot[value] >= 0:
            out[k] = slot[value]
            k += 1
    return out


def reference_order(
    x: np.ndarray,
    delay: int,
    pool: np.ndarray,
    order: str = "stratified",
    coordinates: int = ORDER_COORDINATES,
) -> np.ndarray:
    """The order reference points are drawn in, from ``pool`` (a random permutation of the
    delay vectors, which also gives the partner subsets).

    ``"random"``: ``pool`` itself. ``"stratified"``: its first ``STRATIFIED_REFERENCES``
    vectors are reordered by systematic sampling along a space-filling (Morton) curve
    through their first ``coordinates`` delay coordinates, the rest follow in pool order.
    Any first K reference points are then spread over the attractor in proportion to its
    measure: the scatter of the reference points' own C between regions of different
    density drops out of the estimate's variance (stratified sampling, Cochran, Sampling
    Techniques, 3rd ed., ch. 8), which at large radii is most of it. The vectors sorted
    by their curve key are taken in bit-reversed order of their rank (van der Corput)
    after a random cyclic shift, so that the first 2^j form a systematic sample of
    stride S / 2^j with a random start and each vector of the random subset is equally
    likely to come early: the estimate stays unbiased. The errors (the reference points'
    scatter) stay as faithful as with the random order: over 40 seeds of a Henon record
    the rms of (C - exact) / error at five radii from the smallest to above the scaling
    region was 1.04, 0.73, 0.41, 1.04, 1.43 (random order: 0.83, 0.87, 0.90, 1.34, 1.88).
    """
    if order == "random":
        return pool
    if order != "stratified":
        raise InputError(f"order must be 'random' or 'stratified', not {order!r}")
    head = pool[: min(pool.size, STRATIFIED_REFERENCES)]
    # bits a coordinate: its share of the 64-bit key, and no more than a double resolves
    # (with one coordinate, 64 bits would cast the maximum 2^64 beyond uint64)
    # 48 bits of curve and below them 16 of the place in ``head`` (at most 2^16 vectors): one
    # sort of distinct keys orders by the curve and ties by ``head``, as a stable argsort
    # would, and is cheaper (Henon 5*10^4, one run: the whole order 8.0 -> 3.1 ms)
    levels = 48 // coordinates
    lo, span = float(x.min()), float(np.ptp(x))
    scale = (2.0**levels - 1.0) / span if span > 0 else 0.0
    key = _morton_keys(x, head, int(delay), int(coordinates), int(levels), lo, scale)
    tagged = np.sort((key << np.uint64(16)) | np.arange(head.size, dtype=np.uint64))
    by_key = head[(tagged & np.uint64(0xFFFF)).astype(np.int64)]
    bits = max(1, int(np.ceil(np.log2(head.size))))
    shift = int(pool[-1]) % head.size  # a random start (pool is a random permutation)
    stratified = by_key[_van_der_corput_order(head.size, shift, bits)]
    return np.concatenate([stratified, pool[head.size :]])


def _block_widths(block) -> tuple[int, ...]:
    """``block`` (a width, or the successive widths of the blocks, the last one repeated) as
    a tuple of positive integers."""
    widths = (block,) if np.isscalar(block) else tuple(block)
    if not widths or any(int(w) != w or int(w) < 1 for w in widths):
        raise InputError(f"block must be a positive integer or a sequence of them, got {block!r}")
    return tuple(int(w) for w in widths)


def block_edges(n_radii: int, block: int | Sequence[int]) -> np.ndarray:
    """Edges [e_0 = 0, e_1, ..., n_radii] of the fixed-mass blocks of radii: block c holds
    radii e_c .. e_{c+1} - 1; ``block`` is a width, or the widths of the first blocks
    from the smallest radius on, the last width repeated (the last block may be shorter)."""
    widths = _block_widths(block)
    edges = [0]
    while edges[-1] < n_radii:
        width = widths[min(len(edges) - 1, len(widths) - 1)]
        edges.append(min(int(n_radii), edges[-1] + width))
    return np.asarray(edges, dtype=np.int64)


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
    max_visits: int = 1_000_000,
    saturation: float = 0.2,
    block: int | Sequence[int] = DEFAULT_BLOCKS,
    seed: int | None = None,
    progress: Callable[[float], None] | None = None,
    order: str = "stratified",
) -> CorrelationSum:
    """Correlation sums over the whole record at a cost set by the statistics wanted.

    TISEAN ``d2``'s strategy (Hegger, Kantz & Schreiber 1999; Grassberger 1990): every
    delay vector outside the Theiler window is a partner, but reference points (drawn in
    one order, ``order``: stratified over the attractor by default, see
    :func:`reference_order`, or ``"random"``) are added per block of radii (``block``: a
    width, or the widths of the blocks from the smallest radius on, the last one repeated,
    :func:`block_edges`; default :data:`DEFAULT_BLOCKS`) only
    until the top dimension has ``target_pairs`` pairs at the block's smallest radius and at least
    ``min_references`` were used (all radii of a block share their reference points, so
    the local slopes between them are smooth; a per-radius stop, tried, made them ragged
    enough to lose scaling regions of the labelled set). A block's partners are found by
    TISEAN's box-assisted search, a 2-D grid of boxes of side the block's largest radius
    on the first two delay coordinates
    (x_i, x_{i+T}), so a reference point visits ~N C_2(r) vectors, not N C_1(r) (where it
    visits many, :data:`DENSE_VISITS`, its boxes are counted dimension by dimension in
    vectorised loops instead of pair by pair: the same counts, :func:`_dense_walk`); the
    m = 1 counts come from the sorted series (a scan of the run closer than the block's
    largest radius, or binary searches when that run is long). At large radii that
    neighbourhood is most of the record, so a block whose first ``PROBE_REFERENCES``
    reference points visited more than max_visits / min_references vectors each (counted
    on the first ``PROBE_PARTNERS`` vectors of the random order and scaled to N) takes
    its m >= 2 partners from a random subset only (the first P vectors of the random
    order, P >= min_references, so that the partners' sampling adds no more variance than
    the reference points'; TISEAN's d2 likewise pairs a growing random subset with
    itself), sized so that a reference point costs ~max_visits / min_references; the m = 1
    counts keep every vector. Blocks where C at the
    top dimension already exceeds ``saturation`` at the block's smallest radius (near the
    attractor's diameter, above any scaling region) need only ``PILOT_REFERENCES``. The
    pursuit of the target stops once a block's reference points (at least the
    ``min_references``) have visited ``max_visits`` vectors, and the block stops in any
    case (after ``PILOT_REFERENCES``) at ``WORK_LIMIT`` x ``max_visits``; each reference
    point is also charged ``REFERENCE_COST`` visits for its fixed work. That bounds long
    records, small radii (where the target would take most of the record) and noise-like
    data, whose top dimension has few pairs even where m = 1 has many; such radii keep
    fewer pairs and ``errors`` say so. At radius r_k with K_k reference points i,

        C_m(r_k) = sum_i #{j in P: |i - j| > W, ||y_i - y_j||_m < r_k}
                   / sum_i #{j in P: |i - j| > W}

    (P the block's partners: every vector, or its subset), an unbiased estimate of the
    all-pairs C of :func:`correlation_sum`. Its standard error
    (``errors``) is the larger of the scatter of the reference points' own C over
    sqrt(K_k) and the Poisson floor C / sqrt(pairs) (Theiler 1990). ``counts`` holds
    C * n_pairs rounded, so every consumer of :class:`CorrelationSum` reads it as usual;
    ``support`` holds the pairs found. Cost: at most ``max_visits`` per block, and
    ~target_pairs * C_2(r) / C_M(r) below it, independent of N at fixed statistics, plus
    an O(N) box sort per block and one sort of the series.
    """
    x, dims, delay, theiler = _checked_sum_arguments(x, dimensions, delay, theiler, norm)
    max_m = int(dims[-1])
    widths = _block_widths(block)
    if int(target_pairs) < 1 or int(min_references) < 1:
        raise InputError("target_pairs and min_references must be positive integers")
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

    # the box grid covers both coordinates it is built on (x_i and x_{i+T})
    lo = float(x.min())
    # boxes per axis: a power of two, ~2 sqrt(N) (TISEAN: 1024), so that an attractor of
    # dimension ~1-2 puts O(1) vectors of its own in a box; indices wrap modulo bs
    bs = int(min(1024, max(16, 1 << int(np.ceil(np.log2(2.0 * np.sqrt(n_vectors)))))))
    # box sides no finer than 2^-40 of the range (the integer box index stays exact)
    grid_floor = max(float(np.ptp(x)) * 2.0**-40, np.finfo(float).tiny)
    sorted_first = np.sort(x[:n_vectors])
    cuts, cut_lo, cut_inv_width = _sorted_cuts(sorted_first)
    rng = np.random.default_rng(seed)
    pool = rng.permutation(n_vectors).astype(np.int64)
    refs = reference_order(x, delay, pool, order, min(ORDER_COORDINATES, max_m))
    edges = block_edges(radii.size, widths)
    lows, highs = edges[:-1], edges[1:]
    shape = (max_m, radii.size)
    found = np.zeros(shape, dtype=np.int64)
    mean = np.zeros(shape)
    square = np.zeros(shape)
    used = np.zeros(radii.size, dtype=np.int64)
    euclidean = norm == "euclidean"
    # the kernel sides the grid with the block's largest radius (raised to the floor)
    grid_radii = np.maximum(radii, grid_floor)

    rank = np.empty(n_vectors, dtype=np.int64)
    rank[pool] = np.arange(n_vectors)
    table = _bin_table(radii)
    data = _FixedMassData(
        x, sorted_first, cuts, refs, pool, rank, radii, grid_radii, lows, highs, table.table
    )
    ref_visits = float(max_visits) / float(min_references)
    rules = _FixedMassRules(
        int(delay), max_m, int(n_vectors), int(theiler), euclidean, lo, bs, int(target_pairs),
        int(min_references), int(max_visits), int(WORK_LIMIT * max_visits), PILOT_REFERENCES,
        float(saturation), ref_visits, int(min(n_vectors, min_references)), table.base,
        table.shift, cut_lo, cut_inv_width, float(DENSE_VISITS),
    )  # fmt: skip
    sums = _FixedMassSums(
        found, mean, square, used, np.zeros((2, radii.size), dtype=np.int64),
        np.zeros(radii.size, dtype=np.int64),
    )  # fmt: skip
    _fixed_mass(data, rules, sums)
    if max_m > 1:
        _first_coordinate_sums(data, rules, used, found, mean, square)
    # m = 1 is compared with every vector, m >= 2 with the block's partner subset
    tested = np.vstack([sums.tested[0], np.repeat(sums.tested[1:], max_m - 1, axis=0)])
    k_refs = used.astype(np.float64)
    C = found / np.maximum(tested.astype(np.float64), 1.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        f_mean = mean / k_refs
        scatter = np.sqrt(np.maximum(square / k_refs - f_mean**2, 0.0) / np.maximum(k_refs - 1, 1))
        poisson = np.where(found > 0, C / np.sqrt(found), np.inf)
        # a partner subset of P of the N vectors is shared by all K reference points of its
        # block: its sampling error is common to them (absent from their scatter), of the
        # same size per point, so the scatter of the mean grows by sqrt(1 + K (1/P - 1/N))
        # (finite-population correction: none for the whole record)
        subset = sums.subset.astype(np.float64)
        shared = np.sqrt(1.0 + k_refs * (1.0 / subset - 1.0 / n_vectors))
        scatter[1:] *= shared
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
        references=used.copy(),
        method="fixed_mass",
        partners=sums.subset.copy(),
    )
