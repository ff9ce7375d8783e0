"""Test oracles: slow, obviously correct versions of what the library computes fast."""

import numpy as np


def brute_force_counts(x, dimensions, delay: int, radii, theiler: int, norm: str) -> np.ndarray:
    """Test oracle: the same counts from full distance matrices (O(N^2) memory).

    Written independently of the kernel: one matrix per dimension, masks for the pair
    set, and a plain comparison ``d < r`` per radius. Only for small inputs.
    """
    x = np.asarray(x, dtype=np.float64)
    dims = np.unique(np.asarray(list(dimensions), dtype=np.int64))
    radii = np.asarray(radii, dtype=np.float64)
    max_m = int(dims[-1])
    n = x.size - (max_m - 1) * delay
    i, j = np.triu_indices(n, k=theiler + 1)
    out = np.zeros((dims.size, radii.size), dtype=np.int64)
    for a, m in enumerate(dims):
        # accumulate coordinate by coordinate in the order the definition reads
        acc = np.zeros(i.size)
        for k in range(int(m)):
            diff = np.abs(x[i + k * delay] - x[j + k * delay])
            acc = acc + diff * diff if norm == "euclidean" else np.maximum(acc, diff)
        d = np.sqrt(acc) if norm == "euclidean" else acc
        out[a] = (d[:, None] < radii[None, :]).sum(axis=0)
    return out
