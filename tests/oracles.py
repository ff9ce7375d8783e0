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


def stick_reactions(model, t, y, modes) -> np.ndarray:
    """Test oracle: reaction frictions lambda_S of the stuck contacts (mode 0) at many
    states y (N, 2n) and times t (N,), from the definition (Popp & Stelter 1990, eqs. 1-4)
    with numpy: lambda_S = -(G_S M^-1 G_S^T)^-1 G_S M^-1 f_free, where f_free = -K q - C p
    + u cos(eta t) - G^T F_off - sum over slipping contacts of G_i^T s_i F_N,i mu(s_i v_r,i).
    Returns (N, k), zero for contacts that slip."""
    y = np.atleast_2d(np.asarray(y, dtype=np.float64))
    t = np.broadcast_to(np.asarray(t, dtype=np.float64), (y.shape[0],))
    modes = np.asarray(modes)
    q, p = y[:, 0::2], y[:, 1::2]
    g = model.contacts
    f = -q @ model.stiffness.T - p @ model.damping.T
    if model.forced:
        f = f + np.cos(model.eta * t)[:, None] * model.forcing[None, :]
    f = f - model.friction_offset_force @ g
    law = model.friction
    v_r = model.velocity_scale * (p @ g.T) - model.v0
    for i, s in enumerate(modes):
        if s == 0:
            continue
        speed = s * v_r[:, i]
        if hasattr(law, "lam"):
            mu = (law.mu0 - law.mu1) / (1.0 + law.lam * speed) + law.mu1 + law.alpha * speed**2
        else:
            mu = np.full_like(speed, law.mu)
        f = f - np.outer(s * model.normal_load[i] * mu, g[i])
    stuck = np.flatnonzero(modes == 0)
    out = np.zeros((y.shape[0], g.shape[0]))
    if stuck.size:
        minv = np.linalg.inv(model.mass)
        gs = g[stuck]
        a = np.linalg.inv(gs @ minv @ gs.T)
        out[:, stuck] = -(f @ minv.T @ gs.T) @ a.T
    return out


def phase_rhs(model, t, y, modes) -> np.ndarray:
    """Test oracle: the vector field of one mode combination, p' = M^-1 (f_free + G_S^T
    lambda_S), with f_free and lambda_S as in :func:`stick_reactions` (single state)."""
    y = np.asarray(y, dtype=np.float64)
    lam = stick_reactions(model, np.array([t]), y[None, :], modes)[0]
    q, p = y[0::2], y[1::2]
    g = model.contacts
    f = -model.stiffness @ q - model.damping @ p - g.T @ model.friction_offset_force
    if model.forced:
        f = f + model.forcing * np.cos(model.eta * t)
    law = model.friction
    v_r = model.velocity_scale * (g @ p) - model.v0
    for i, s in enumerate(np.asarray(modes)):
        if s == 0:
            continue
        speed = s * v_r[i]
        if hasattr(law, "lam"):
            mu = (law.mu0 - law.mu1) / (1.0 + law.lam * speed) + law.mu1 + law.alpha * speed**2
        else:
            mu = law.mu
        f = f - g[i] * s * model.normal_load[i] * mu
    dy = np.empty_like(y)
    dy[0::2] = p
    dy[1::2] = np.linalg.solve(model.mass, f + g.T @ lam)
    return dy
