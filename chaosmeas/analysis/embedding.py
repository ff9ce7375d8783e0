"""Delay embedding of a scalar series: the pseudo-state space of eq. (22) of
Popp & Stelter (1990), after Packard et al. (1980) and Takens (1981).

A vector of embedding dimension m and delay T is ``[x_i, x_{i+T}, ..., x_{i+(m-1)T}]``.
The matrix of all such vectors is returned as a strided view of the series itself, so
embedding a long record for m = 1..10 costs no memory at all.
"""

from __future__ import annotations

import numpy as np
from numpy.lib.stride_tricks import as_strided

from chaosmeas.errors import InputError


def minimum_length(dimension: int, delay: int, n_vectors: int = 1) -> int:
    """Shortest series that yields ``n_vectors`` delay vectors of this dimension and delay,
    (m-1)T + n_vectors: the one definition every stage's length check is written with."""
    return (dimension - 1) * delay + n_vectors


def as_series(x, what: str = "series") -> np.ndarray:
    """The one check of a measured series: one-dimensional and finite, as contiguous,
    writable float64 (no copy when it already is; a read-only array, as the readers
    return, is copied, so that the compiled kernels see one array type and are compiled
    once, not once more for read-only input). ``what`` names it in the messages."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    if not x.flags.writeable:
        x = x.copy()
    if x.ndim != 1:
        raise InputError(f"the {what} must be one-dimensional, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        bad = int(np.count_nonzero(~np.isfinite(x)))
        raise InputError(
            f"the {what} contains {bad} NaN or infinite samples; remove or interpolate them"
        )
    return x


def check_embedding_parameters(dimension: int, delay: int) -> None:
    """Refuse a dimension or delay that is not a positive integer."""
    if int(dimension) != dimension or dimension < 1:
        raise InputError(f"embedding dimension must be a positive integer, got {dimension!r}")
    if int(delay) != delay or delay < 1:
        raise InputError(f"delay must be a positive integer number of samples, got {delay!r}")


def delay_embed(x: np.ndarray, dimension: int, delay: int) -> np.ndarray:
    """Delay vectors of eq. (22): row i is ``[x_i, x_{i+T}, ..., x_{i+(m-1)T}]``.

    Returns a read-only view of shape ``(N - (m-1)T, m)`` on ``x`` (no copy: the rows
    overlap in memory). Raises :class:`InputError` when ``x`` is not one-dimensional or
    is shorter than ``(m-1)T + 1`` samples.
    """
    x = np.asarray(x)
    if x.ndim != 1:
        raise InputError(f"delay embedding needs a one-dimensional series, got shape {x.shape}")
    check_embedding_parameters(dimension, delay)
    dimension, delay = int(dimension), int(delay)
    n_vectors = x.size - (dimension - 1) * delay
    if n_vectors < 1:
        raise InputError(
            f"series of {x.size} samples is too short to embed in m = {dimension} with "
            f"delay T = {delay}: it needs at least (m-1)T + 1 = "
            f"{minimum_length(dimension, delay)} samples; use a longer record, a smaller "
            "dimension or a shorter delay"
        )
    step = x.strides[0]
    return as_strided(
        x, shape=(n_vectors, dimension), strides=(step, delay * step), writeable=False
    )
