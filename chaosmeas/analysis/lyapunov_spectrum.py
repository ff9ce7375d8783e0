"""The Lyapunov spectrum from a time series: local linear tangent maps and QR.

Sano & Sawada (Phys. Rev. Lett. 55, 1082 (1985)) and Eckmann, Kamphorst, Ruelle &
Ciliberto (Phys. Rev. A 34, 4971 (1986)): along the embedded trajectory y_i, the tangent
map over ``evolve`` samples is estimated from the neighbours y_j of y_i (outside a
Theiler window) by the least-squares fit

    y_{j+s} - c_{i+s} = J_i (y_j - c_i),        c = neighbourhood means,

and the product J_{i_K} ... J_{i_1} along the chain i_{k+1} = i_k + s is accumulated with
QR decompositions (Benettin et al. 1980): lambda_a = sum_k ln |R_aa^(k)| / (K s dt).

Embedding in m dimensions yields m exponents, of which only as many as the attractor has
are real; the others are *spurious*. They are identified by the time-reversal check of
Parlitz (Int. J. Bifurcation Chaos 2, 155 (1992)): the spectrum of the reversed series
has the true exponents with reversed sign, the spurious ones do not reverse. Negative
exponents from data are known to be poor (the fits see the contracting directions only
through noise and curvature): the result says so.

The Kaplan-Yorke dimension D_KY = j + (lambda_1 + ... + lambda_j) / |lambda_{j+1}|
(Kaplan & Yorke 1979), j the largest with a non-negative partial sum, is reported beside
D2 for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from chaosmeas.analysis.embedding import delay_embed
from chaosmeas.analysis.neighbours import nearest_neighbours, neighbour_tree
from chaosmeas.errors import InputError

__all__ = ["LyapunovSpectrum", "kaplan_yorke_dimension", "lyapunov_spectrum"]

# a forward exponent lambda is confirmed by the reversed series when some -lambda_rev lies
# within max(REVERSAL_TOLERANCE |lambda|, 3 combined standard errors) of it (Parlitz 1992;
# measured on Henon m = 2..4: true exponents agree to 0.001-0.04, spurious ones differ by
# 0.07-0.25)
REVERSAL_TOLERANCE = 0.05
NEGATIVE_NOTE = (
    "negative exponents from data are biased (the local fits see the contracting "
    "directions through noise and curvature): trust the positive and the zero exponent"
)


@dataclass(frozen=True)
class LyapunovSpectrum:
    """Lyapunov exponents from data, largest first, per ``time_unit``.

    ``exponents`` (m,) with ``uncertainty`` (m,) (standard error over ``blocks`` blocks
    of the chain); ``spurious`` (m,) True where the time-reversal check did not confirm
    the exponent (None when it was not run or was inconclusive: the reversed series
    confirmed no exponent at all, as for strongly dissipative flows like Lorenz, whose
    reversal expands faster than the local fits follow); ``reversed_exponents`` the
    spectrum of the reversed series; ``kaplan_yorke`` D_KY of the confirmed exponents (of
    all when there is no conclusive check); ``n_steps`` tangent maps in the chain.
    """

    exponents: np.ndarray
    uncertainty: np.ndarray
    spurious: np.ndarray | None
    reversed_exponents: np.ndarray | None
    reversed_uncertainty: np.ndarray | None
    kaplan_yorke: float
    dimension: int
    delay: int
    evolve: int
    neighbours: int
    theiler: int
    time_unit: str
    n_steps: int
    notes: tuple[str, ...]


def kaplan_yorke_dimension(exponents) -> float:
    """D_KY = j + sum_{a<=j} lambda_a / |lambda_{j+1}| (Kaplan & Yorke 1979); 0 when
    lambda_1 < 0, the number of exponents when the whole sum is non-negative."""
    lam = np.sort(np.asarray(exponents, dtype=np.float64))[::-1]
    partial = np.cumsum(lam)
    if lam.size == 0 or partial[0] < 0:
        return 0.0
    j = int(np.nonzero(partial >= 0)[0][-1]) + 1  # number of exponents with sum >= 0
    if j == lam.size:
        return float(lam.size)
    return float(j + partial[j - 1] / abs(lam[j]))


def _tangent_maps(points, chain, evolve, neighbours, theiler):
    """J_i (K, m, m) for the chain's reference indices, from affine least-squares fits."""
    usable = points.shape[0] - evolve
    base = points[:usable]
    tree = neighbour_tree(base)
    found = nearest_neighbours(base, neighbours, theiler=theiler, queries=chain, tree=tree)
    idx = found.indices
    if np.any(idx < 0):
        raise InputError(
            f"some delay vectors have fewer than {neighbours} neighbours outside the "
            f"Theiler window of {theiler}: use a longer record or fewer neighbours"
        )
    hood = np.concatenate([chain[:, None], idx], axis=1)  # (K, k+1)
    now = points[hood]  # (K, k+1, m)
    later = points[hood + evolve]
    dx = now - now.mean(axis=1, keepdims=True)
    dy = later - later.mean(axis=1, keepdims=True)
    # J^T = (dx^T dx)^-1 dx^T dy, batched; a tiny ridge keeps degenerate hoods finite
    gram = np.einsum("kni,knj->kij", dx, dx)
    scale = np.trace(gram, axis1=1, axis2=2) / gram.shape[1]
    gram += (1e-10 * scale + 1e-300)[:, None, None] * np.eye(gram.shape[1])
    cross = np.einsum("kni,knj->kij", dx, dy)
    jt = np.linalg.solve(gram, cross)
    return np.transpose(jt, (0, 2, 1))


def _accumulate(maps: np.ndarray, blocks: int) -> tuple[np.ndarray, np.ndarray]:
    """Sum of ln|R_aa| per block of the chain, (blocks, m), and steps per block."""
    k, m, _ = maps.shape
    edges = np.linspace(0, k, blocks + 1).astype(int)
    sums = np.zeros((blocks, m))
    q = np.eye(m)
    block = 0
    for step in range(k):
        while step >= edges[block + 1]:
            block += 1
        q, r = np.linalg.qr(maps[step] @ q)
        d = np.diag(r)
        sign = np.where(d < 0, -1.0, 1.0)
        q = q * sign  # keep the frame's orientation continuous
        sums[block] += np.log(np.maximum(np.abs(d), 1e-300))
    return sums, np.diff(edges)


def _spectrum(x, m, delay, evolve, neighbours, theiler, blocks):
    points = delay_embed(x, m, delay)
    usable = points.shape[0] - evolve
    chain = np.arange(0, usable, evolve, dtype=np.int64)
    maps = _tangent_maps(points, chain, evolve, neighbours, theiler)
    sums, steps = _accumulate(maps, blocks)
    total = sums.sum(axis=0) / steps.sum()
    per_block = sums / steps[:, None]
    error = per_block.std(axis=0, ddof=1) / np.sqrt(blocks)
    return total, error, chain.size


def lyapunov_spectrum(
    x,
    dimension: int,
    delay: int = 1,
    *,
    evolve: int = 1,
    neighbours: int | None = None,
    theiler: int | None = None,
    sampling_interval: float | None = None,
    blocks: int = 10,
    reversal_check: bool = True,
) -> LyapunovSpectrum:
    """The m = ``dimension`` Lyapunov exponents of the delay vectors of ``x`` (Sano &
    Sawada 1985; Eckmann et al. 1986), largest first.

    ``evolve``: samples per tangent map (1 for maps; a fraction of the delay window for
    sampled flows). ``neighbours``: per fit (default 2 m + 6). ``theiler``: temporal
    neighbours excluded (default: (m - 1) delay + evolve). ``sampling_interval``: seconds
    (or model time units) per sample: exponents in 1/s; without it per sample (per
    iteration for a map). ``reversal_check``: run the spectrum of the reversed series too
    and flag the exponents it does not confirm as spurious (Parlitz 1992).
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"a Lyapunov spectrum needs a 1-D series, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the series contains NaN or infinite values; clean or fill them first")
    m, delay, evolve = int(dimension), int(delay), int(evolve)
    if m < 1 or delay < 1 or evolve < 1:
        raise InputError("dimension, delay and evolve must all be >= 1")
    k = 2 * m + 6 if neighbours is None else int(neighbours)
    if k < m + 1:
        raise InputError(f"an affine fit in m = {m} needs at least {m + 1} neighbours, got {k}")
    theiler = (m - 1) * delay + evolve if theiler is None else int(theiler)
    if blocks < 2:
        raise InputError(f"an uncertainty needs at least 2 blocks, got {blocks}")
    n_vectors = x.size - (m - 1) * delay - evolve
    need = max(2 * theiler + k + 2, blocks * 10 * evolve)
    if n_vectors < need:
        raise InputError(
            f"series of {x.size} samples is too short for a Lyapunov spectrum in m = {m} "
            f"(delay {delay}, evolve {evolve}, {k} neighbours, Theiler window {theiler})"
        )
    if sampling_interval is not None and not (
        np.isfinite(sampling_interval) and sampling_interval > 0
    ):
        raise InputError(f"the sampling interval must be positive, got {sampling_interval}")
    dt = 1.0 if sampling_interval is None else float(sampling_interval)
    unit = "1/sample" if sampling_interval is None else "1/time unit"
    total, error, n_steps = _spectrum(x, m, delay, evolve, k, theiler, int(blocks))
    exponents = total / (evolve * dt)
    uncertainty = error / (evolve * dt)
    order = np.argsort(exponents)[::-1]
    exponents, uncertainty = exponents[order], uncertainty[order]
    notes = [NEGATIVE_NOTE]
    spurious = reversed_exponents = reversed_uncertainty = None
    confirmed = exponents
    if reversal_check and m > 1:
        rev, rev_error, _ = _spectrum(x[::-1].copy(), m, delay, evolve, k, theiler, int(blocks))
        back = np.argsort(rev)[::-1]
        reversed_exponents = rev[back] / (evolve * dt)
        reversed_uncertainty = rev_error[back] / (evolve * dt)
        mirror = -reversed_exponents
        combined = np.sqrt(uncertainty[:, None] ** 2 + reversed_uncertainty[None, :] ** 2)
        tolerance = np.maximum(REVERSAL_TOLERANCE * np.abs(exponents)[:, None], 3 * combined)
        flagged = ~np.any(np.abs(exponents[:, None] - mirror[None, :]) <= tolerance, axis=1)
        if np.all(flagged):
            notes.append(
                "time-reversal check inconclusive: the reversed series confirmed no exponent "
                "(its spectrum from data fails, typically for strongly dissipative flows); "
                "spurious exponents are not identified"
            )
        else:
            spurious = flagged
            confirmed = exponents[~spurious]
            if np.any(spurious):
                notes.append(
                    f"{int(spurious.sum())} of {m} exponents did not change sign under time "
                    "reversal: spurious, from embedding in more dimensions than the dynamics "
                    "has (or a negative exponent too poorly estimated to be confirmed)"
                )
    return LyapunovSpectrum(
        exponents=exponents,
        uncertainty=uncertainty,
        spurious=spurious,
        reversed_exponents=reversed_exponents,
        reversed_uncertainty=reversed_uncertainty,
        kaplan_yorke=kaplan_yorke_dimension(confirmed),
        dimension=m,
        delay=delay,
        evolve=evolve,
        neighbours=k,
        theiler=theiler,
        time_unit=unit,
        n_steps=int(n_steps),
        notes=tuple(notes),
    )
