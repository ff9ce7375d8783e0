"""Minimum embedding dimension from neighbours that are false: FNN and Cao's E1/E2.

False nearest neighbours (Kennel, Brown & Abarbanel, Phys. Rev. A 45, 3403 (1992)): the
nearest neighbour y_j of y_i in dimension m is *false* when adding the coordinate
x_{.+mT} separates them by much more than their distance R_m(i) (eq. (4) of the paper,
|x_{i+mT} - x_{j+mT}| / R_m(i) > R_tol), or when their distance in m + 1 is large on the
scale R_A of the attractor (eq. (5), R_{m+1}(i) / R_A > A_tol). The fraction of false
neighbours falls to zero at the dimension that unfolds the attractor and stays large for
noise.

Cao (Physica D 110, 43 (1997)) replaces the thresholds by ratios. With the max norm and
n(i, d) the nearest neighbour of y_i in dimension d,

    a(i, d) = ||y_i(d+1) - y_n(d+1)|| / ||y_i(d) - y_n(d)||,      E(d) = <a(i, d)>_i,
    E1(d) = E(d+1) / E(d)                                          (eqs. (1)-(3)),
    E*(d) = <|x_{i+dT} - x_{n+dT}|>_i,   E2(d) = E*(d+1) / E*(d)     (eqs. (4)-(5)).

E1 stops changing (near 1) from the minimum embedding dimension on. E2 tells determinism
from noise: for a random series the next value is independent of the past and E2 = 1 for
every d, for deterministic data E2 differs from 1 at some d.

Both use the shared neighbour search :func:`chaosmeas.analysis.neighbours.nearest_neighbours`
with a Theiler window; a neighbour at distance zero (repeated points of quantised data)
is skipped for the next one, as Cao prescribes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chaosmeas.analysis.embedding import check_embedding_parameters, delay_embed
from chaosmeas.analysis.neighbours import nearest_neighbours
from chaosmeas.errors import InputError

__all__ = [
    "CaoEstimate",
    "FalseNeighbours",
    "cao",
    "e2_deviation",
    "false_nearest_neighbours",
]

# a neighbour farther than this many candidates down the list is not looked for: with a
# handful of exact repeats the first positive distance is always among them
ZERO_DISTANCE_CANDIDATES = 4


@dataclass(frozen=True)
class FalseNeighbours:
    """Fraction of false nearest neighbours against m (Kennel et al. 1992).

    ``fraction[a]``: false neighbours / vectors with a neighbour in ``dimensions[a]``;
    ``embedding_dimension``: the smallest m whose fraction is below ``threshold``, None if
    none is. ``r_tol``/``a_tol``: the two criteria's thresholds (eqs. (4) and (5)).
    """

    dimensions: np.ndarray
    fraction: np.ndarray
    embedding_dimension: int | None
    threshold: float
    r_tol: float
    a_tol: float
    delay: int
    theiler: int
    n_vectors: int


@dataclass(frozen=True)
class CaoEstimate:
    """Cao's (1997) E1(d) and E2(d) for d in ``dimensions``.

    ``embedding_dimension``: the smallest d from which on E1 stays within
    ``saturation_tolerance`` of 1 (Cao's d0 + 1) up to ``max_dim``, over at least three
    dimensions; None if E1 never gets there.
    ``e2_deviation``: max over d of |1 - E2(d)|, the evidence for determinism (about 0
    for noise).
    """

    dimensions: np.ndarray
    E1: np.ndarray
    E2: np.ndarray
    embedding_dimension: int | None
    saturation_tolerance: float
    e2_deviation: float
    delay: int
    theiler: int
    n_vectors: int


def _series(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"an embedding-dimension test needs a 1-D series, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the series contains NaN or infinite values; clean or fill them first")
    if np.ptp(x) == 0.0:
        raise InputError("the series is constant: there is no attractor to unfold")
    return x


def _check(x: np.ndarray, max_dim: int, delay: int, theiler: int) -> None:
    check_embedding_parameters(max_dim, delay)
    if theiler < 0:
        raise InputError(f"the Theiler window must be >= 0 samples, got {theiler}")
    # the top dimension needs its (m+1)-th coordinate and a neighbour outside the window
    need = max_dim * delay + 2 * theiler + 10
    if x.size < need:
        raise InputError(
            f"series of {x.size} samples is too short for m up to {max_dim} with delay "
            f"{delay} and Theiler window {theiler}: at least {need} are needed; use a "
            "longer record or a lower maximum dimension"
        )


def first_nonzero_neighbour(x: np.ndarray, m: int, delay: int, theiler: int, norm: str):
    """Vectors of dimension m that have an (m+1)-th coordinate, with their nearest
    neighbour at a positive distance: ``(indices i, neighbours j, distances)``.

    Vectors whose first ``ZERO_DISTANCE_CANDIDATES`` neighbours are all exact repeats are
    left out.
    """
    n = x.size - m * delay
    points = delay_embed(x, m, delay)[:n]
    found = nearest_neighbours(points, ZERO_DISTANCE_CANDIDATES, theiler=theiler, norm=norm)
    positive = (found.indices >= 0) & (found.distances > 0.0)
    has = positive.any(axis=1)
    first = np.argmax(positive, axis=1)
    rows = np.nonzero(has)[0]
    return rows, found.indices[rows, first[rows]], found.distances[rows, first[rows]]


def false_nearest_neighbours(
    x,
    max_dim: int = 10,
    delay: int = 1,
    *,
    theiler: int = 0,
    r_tol: float = 15.0,
    a_tol: float = 2.0,
    threshold: float = 0.01,
) -> FalseNeighbours:
    """Fraction of false nearest neighbours for m = 1..``max_dim`` (Kennel, Brown &
    Abarbanel 1992, Euclidean norm as in the paper).

    A neighbour is false when |x_{i+mT} - x_{j+mT}| > ``r_tol`` R_m(i) (eq. (4)) or
    R_{m+1}(i) > ``a_tol`` R_A (eq. (5)), R_A the standard deviation of the series.
    ``theiler``: neighbours closer in time than this many samples are not considered
    (0 for maps; about the autocorrelation time for sampled flows).
    """
    x = _series(x)
    max_dim, delay, theiler = int(max_dim), int(delay), int(theiler)
    _check(x, max_dim, delay, theiler)
    r_a = float(np.std(x))
    dims = np.arange(1, max_dim + 1)
    fraction = np.empty(dims.size)
    n_vectors = x.size - max_dim * delay
    for a, m in enumerate(dims):
        i, j, r_m = first_nonzero_neighbour(x, int(m), delay, theiler, "euclidean")
        gap = np.abs(x[i + m * delay] - x[j + m * delay])
        r_next = np.sqrt(r_m**2 + gap**2)
        false = (gap > r_tol * r_m) | (r_next > a_tol * r_a)
        fraction[a] = np.count_nonzero(false) / max(i.size, 1)
    below = np.nonzero(fraction < threshold)[0]
    return FalseNeighbours(
        dimensions=dims,
        fraction=fraction,
        embedding_dimension=int(dims[below[0]]) if below.size else None,
        threshold=float(threshold),
        r_tol=float(r_tol),
        a_tol=float(a_tol),
        delay=delay,
        theiler=theiler,
        n_vectors=int(n_vectors),
    )


def cao(
    x,
    max_dim: int = 10,
    delay: int = 1,
    *,
    theiler: int = 0,
    saturation_tolerance: float = 0.15,
) -> CaoEstimate:
    """Cao's (1997) E1(d) and E2(d) for d = 1..``max_dim`` (max norm, as in the paper).

    E(d) and E*(d) are needed up to d = max_dim + 1. ``theiler`` excludes temporal
    neighbours (0 for maps). The minimum embedding dimension is the smallest d with
    |1 - E1(d')| <= ``saturation_tolerance`` for every d' >= d, on a plateau of at least
    three dimensions. Measured: E1(3) = 0.87-0.92 for Lorenz x (delays 8-19 samples at
    dt = 0.01, N = 5000 and 2*10^4), E1(2) = 0.96 for Hénon; white and AR(1) noise creep
    up to 0.83-0.90 at d = 6-8, which is why E2, not E1, separates noise.
    """
    x = _series(x)
    max_dim, delay, theiler = int(max_dim), int(delay), int(theiler)
    _check(x, max_dim + 1, delay, theiler)
    E = np.empty(max_dim + 1)
    E_star = np.empty(max_dim + 1)
    for d in range(1, max_dim + 2):
        i, j, r_d = first_nonzero_neighbour(x, d, delay, theiler, "max")
        gap = np.abs(x[i + d * delay] - x[j + d * delay])
        # for the max norm ||y_i(d+1) - y_n(d+1)|| = max(R_d, gap)
        E[d - 1] = np.mean(np.maximum(r_d, gap) / r_d)
        E_star[d - 1] = np.mean(gap)
    dims = np.arange(1, max_dim + 1)
    E1 = E[1:] / E[:-1]
    E2 = E_star[1:] / E_star[:-1]
    close = np.abs(1.0 - E1) <= saturation_tolerance
    embedding_dimension = None
    # a plateau needs three points: noise's E1 creeps towards 1 at the top dimensions
    for a in range(dims.size - 2):
        if close[a:].all():
            embedding_dimension = int(dims[a])
            break
    return CaoEstimate(
        dimensions=dims,
        E1=E1,
        E2=E2,
        embedding_dimension=embedding_dimension,
        saturation_tolerance=float(saturation_tolerance),
        e2_deviation=e2_deviation(E2),
        delay=delay,
        theiler=theiler,
        n_vectors=int(x.size - (max_dim + 1) * delay),
    )


def e2_deviation(E2: np.ndarray) -> float:
    """max_d |1 - E2(d)|: how far Cao's E2 strays from the value 1 of a random series."""
    return float(np.max(np.abs(1.0 - np.asarray(E2, dtype=float))))
