"""Nearest neighbours of delay vectors outside a Theiler window: the one search every
estimator shares (Lyapunov divergence, prediction error, false nearest neighbours, noise
reduction, ...).

A k-d tree (scipy's ``cKDTree``) knows nothing of time. On a densely sampled flow a
vector's nearest neighbours are its own temporal neighbours, which carry no information
about the attractor's geometry (Theiler, Phys. Rev. A 34, 2427 (1986)); so neighbours
``j`` of vector ``i`` with ``|i - j| <= theiler`` are excluded. The search asks the tree
for a few more neighbours than wanted and doubles that number only for the vectors whose
candidates all fell inside the window, so a large Theiler window costs only where it
bites (Kantz & Schreiber, *Nonlinear Time Series Analysis*, appendix on neighbour search).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from chaosmeas.errors import InputError

__all__ = ["Neighbours", "minkowski_p", "nearest_in", "nearest_neighbours", "neighbour_tree"]

# candidate (index, distance) entries requested from the tree in one call: ~64 MB
MAX_CANDIDATES = 1 << 22


@dataclass(frozen=True)
class Neighbours:
    """Result of :func:`nearest_neighbours` for ``Q`` query vectors.

    ``indices`` (Q, k): row indices into the searched points, sorted by distance, ``-1``
    where fewer than k admissible neighbours exist (within ``radius`` when one was given);
    ``distances`` (Q, k): the matching distances, ``inf`` where ``indices`` is -1;
    ``queries`` (Q,): the query indices into the points.
    """

    queries: np.ndarray
    indices: np.ndarray
    distances: np.ndarray

    @property
    def found(self) -> np.ndarray:
        """Number of admissible neighbours found for each query, shape (Q,)."""
        return np.sum(self.indices >= 0, axis=1)


def minkowski_p(norm: str) -> float:
    """The Minkowski exponent of a norm name: ``"max"`` -> inf, ``"euclidean"`` -> 2."""
    if norm == "max":
        return np.inf
    if norm == "euclidean":
        return 2.0
    raise InputError(f"norm must be 'max' or 'euclidean', got {norm!r}")


def neighbour_tree(points: np.ndarray) -> cKDTree:
    """A k-d tree over the rows of ``points`` (n, m), to be reused across searches.

    Split at the sliding midpoint rather than the median (``balanced_tree=False``): the
    search is exact either way, and the build, most of the cost of a search with a few
    hundred queries, is 25 % faster (28800 Hénon vectors, m = 3: 6.4 ms against 8.2 ms).
    """
    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[0] < 2:
        raise InputError(f"a neighbour search needs at least 2 vectors, got shape {points.shape}")
    return cKDTree(points, balanced_tree=False)


def nearest_neighbours(
    points: np.ndarray,
    k: int = 1,
    *,
    theiler: int = 0,
    queries: np.ndarray | None = None,
    radius: float | None = None,
    norm: str = "max",
    tree: cKDTree | None = None,
    times: np.ndarray | None = None,
) -> Neighbours:
    """The ``k`` nearest neighbours of each query vector among the rows of ``points``,
    excluding the vector itself and every row ``j`` with ``|t_i - t_j| <= theiler``.

    ``queries``: indices of the query rows (default: every row). ``radius``: only
    neighbours at distance <= radius count (a fixed-size neighbourhood, Kantz 1994).
    ``norm``: "max" (the default of the correlation sums) or "euclidean". ``tree``: a tree
    from :func:`neighbour_tree` over the same ``points`` to avoid building it again.
    ``times``: the record time (sample index, increasing) of each row, when the rows are a
    subsample of the record's vectors; default the row index.
    """
    points = np.asarray(points, dtype=np.float64)
    n = points.shape[0]
    k = int(k)
    theiler = int(theiler)
    if k < 1:
        raise InputError(f"the number of neighbours must be >= 1, got {k}")
    if theiler < 0:
        raise InputError(f"the Theiler window must be >= 0, got {theiler}")
    p = minkowski_p(norm)
    tree = neighbour_tree(points) if tree is None else tree
    queries = np.arange(n) if queries is None else np.asarray(queries, dtype=np.int64)
    times = np.arange(n) if times is None else np.asarray(times, dtype=np.int64)
    if times.shape != (n,):
        raise InputError(f"times must give one time per point ({n}), got shape {times.shape}")
    # a sentinel time for the tree's "missing" index n
    times = np.append(times, np.iinfo(np.int64).min // 2)
    bound = np.inf if radius is None else float(radius) * (1 + 1e-12)
    indices = np.full((queries.size, k), -1, dtype=np.int64)
    distances = np.full((queries.size, k), np.inf)
    # at most 2 * theiler + 1 candidates (the query and its window) can be inadmissible
    k_max = min(k + 2 * theiler + 1, n)

    def search(todo: np.ndarray, k_query: int) -> np.ndarray:
        """Ask the tree for ``k_query`` candidates of the query rows ``todo``; fill the
        finished rows in place and return the unfinished ones."""
        dist, idx = tree.query(points[queries[todo]], k=k_query, p=p, distance_upper_bound=bound)
        dist = dist.reshape(todo.size, k_query)
        idx = idx.reshape(todo.size, k_query)
        valid = (idx < n) & (np.abs(times[idx] - times[queries[todo], None]) > theiler)
        # a row is finished when it has k admissible neighbours, when the tree ran out of
        # points within the radius (a missing entry, idx == n), or when no larger query
        # could add any
        exhausted = np.any(idx >= n, axis=1) | (k_query >= k_max)
        done = (valid.sum(axis=1) >= k) | exhausted
        rows = todo[done]
        if rows.size:
            keep = valid[done] & (np.cumsum(valid[done], axis=1) <= k)
            col = np.cumsum(keep, axis=1) - 1
            r, c = np.nonzero(keep)
            indices[rows[r], col[r, c]] = idx[done][r, c]
            distances[rows[r], col[r, c]] = dist[done][r, c]
        return todo[~done]

    todo = np.arange(queries.size)
    k_query = min(k + 1 + min(theiler, 15), k_max)
    while todo.size:
        # rows per tree query bounded, so that a wide window (k_query in the 10^4) never
        # asks for gigabytes of candidate lists at once
        n_calls = -(-todo.size * k_query // MAX_CANDIDATES)
        todo = np.concatenate([search(rows, k_query) for rows in np.array_split(todo, n_calls)])
        k_query = min(2 * k_query, k_max)
    return Neighbours(queries, indices, distances)


def nearest_in(
    points: np.ndarray,
    query_points: np.ndarray,
    k: int = 1,
    *,
    norm: str = "max",
    tree: cKDTree | None = None,
) -> Neighbours:
    """The ``k`` nearest rows of ``points`` to each row of ``query_points``, vectors of
    another stretch of record (no Theiler window: none of them is among ``points``).

    The cross-prediction of one segment from another (Schreiber, Phys. Rev. Lett. 78, 843
    (1997)) asks this. ``queries`` of the result is ``arange(len(query_points))``.
    """
    points = np.asarray(points, dtype=np.float64)
    query_points = np.asarray(query_points, dtype=np.float64)
    k = int(k)
    if k < 1:
        raise InputError(f"the number of neighbours must be >= 1, got {k}")
    tree = neighbour_tree(points) if tree is None else tree
    n = points.shape[0]
    dist, idx = tree.query(query_points, k=min(k, n), p=minkowski_p(norm))
    dist = dist.reshape(query_points.shape[0], -1)
    idx = idx.reshape(query_points.shape[0], -1)
    indices = np.full((query_points.shape[0], k), -1, dtype=np.int64)
    distances = np.full((query_points.shape[0], k), np.inf)
    indices[:, : idx.shape[1]] = idx
    distances[:, : dist.shape[1]] = dist
    return Neighbours(np.arange(query_points.shape[0]), indices, distances)
