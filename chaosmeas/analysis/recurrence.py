"""Recurrence plots and recurrence quantification analysis (RQA).

The recurrence matrix of the delay vectors y_i (Eckmann, Kamphorst & Ruelle 1987) is
R_ij = Theta(eps - ||y_i - y_j||), max norm, with the pairs |i - j| <= theiler left out
(the main diagonal at least: it is recurrent by definition). From its line structures
Marwan, Romano, Thiel & Kurths (Phys. Rep. 438, 237 (2007), sec. 3.2) define, with P(l)
the histogram of diagonal lines of length l and P(v) that of vertical lines,

    RR   = sum_ij R_ij / (number of admissible pairs)                  (their eq. (54)),
    DET  = sum_{l >= l_min} l P(l) / sum_l l P(l)                       (eq. (56)),
    L    = sum_{l >= l_min} l P(l) / sum_{l >= l_min} P(l)              (eq. (57)),
    LAM  = sum_{v >= v_min} v P(v) / sum_v v P(v)                       (eq. (61)),
    TT   = sum_{v >= v_min} v P(v) / sum_{v >= v_min} P(v)              (eq. (62)),

with l_min = v_min = 2. Periodic motion gives long diagonals (DET near 1), white noise
isolated points (DET about RR-sized, small), chaos short diagonals (DET high, L finite).

The threshold is stated: a ``radius`` in the units of the signal, or a fixed
``recurrence_rate`` whose radius is the matching quantile of the pair distances (exact up
to :data:`EXACT_QUANTILE_PAIRS` pairs, else from a stated random sample of pairs).

No N x N matrix is stored: the line histograms are counted diagonal by diagonal and
column by column in a compiled loop (O(N^2 m) time, O(N) memory), so a whole recording
can be quantified. The picture (:func:`recurrence_image`, :func:`plot_recurrence`) of a
long record is either a stated window or block-averaged (recurrence density per block);
it is never silently cut.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from chaosmeas.analysis.embedding import delay_embed
from chaosmeas.errors import InputError

__all__ = [
    "EXACT_QUANTILE_PAIRS",
    "PLOT_POINTS",
    "RecurrenceImage",
    "RecurrenceQuantification",
    "plot_recurrence",
    "recurrence_image",
    "recurrence_matrix",
    "recurrence_quantification",
    "recurrence_radius",
]

# pair distances computed exactly for the fixed-rate radius up to this many pairs
EXACT_QUANTILE_PAIRS = 2_000_000
# the picture shows at most this many vectors per axis
PLOT_POINTS = 1000


# the analysis' standard recurrence picture and RQA (analyse-file's JSON and report): the
# first STANDARD_WINDOW delay vectors at the radius of a STANDARD_RATE recurrence rate
STANDARD_RATE = 0.05
STANDARD_WINDOW = 1000


def standard_dimension(*candidates: int | None) -> int:
    """The m of the standard recurrence picture: the first of ``candidates`` given (the
    pipeline passes D2's saturation m, then Cao's), else 3."""
    for m in candidates:
        if m is not None:
            return int(m)
    return 3


def standard_window(x: np.ndarray, dimension: int, delay: int) -> np.ndarray | None:
    """The samples of the first :data:`STANDARD_WINDOW` delay vectors of ``x`` (None when
    there are fewer than 10 of them or ``x`` is constant there): the one window whose
    picture the report draws and whose RQA measures the JSON gives."""
    n_vectors = min(x.size - (dimension - 1) * delay, STANDARD_WINDOW)
    if n_vectors < 10:
        return None
    window = x[: n_vectors + (dimension - 1) * delay]
    return window if np.ptp(window) > 0 else None


@dataclass(frozen=True)
class RecurrenceQuantification:
    """RQA measures of Marwan et al. (2007) at the threshold ``radius``.

    ``recurrence_rate`` (RR), ``determinism`` (DET), ``laminarity`` (LAM),
    ``mean_diagonal_line`` (L), ``trapping_time`` (TT), ``longest_diagonal_line``
    (L_max); NaN where undefined (no recurrences, or no line of the minimum length).
    ``diagonal_histogram[l]``/``vertical_histogram[v]``: the numbers of lines of each
    length (diagonals counted in the upper triangle, verticals in every column).
    ``radius_source``: "radius", "recurrence rate (exact)" or "recurrence rate (from a
    sample of n pairs)".
    """

    recurrence_rate: float
    determinism: float
    laminarity: float
    mean_diagonal_line: float
    trapping_time: float
    longest_diagonal_line: int
    radius: float
    radius_source: str
    dimension: int
    delay: int
    theiler: int
    min_line: int
    n_vectors: int
    diagonal_histogram: np.ndarray
    vertical_histogram: np.ndarray


@dataclass(frozen=True)
class RecurrenceImage:
    """What a recurrence plot shows: ``image`` (P, P) in [0, 1] (0/1 for a plain plot,
    the recurrence density per block when block-averaged), the vector indices
    ``start``/``stop`` of the window drawn, ``block`` vectors per pixel and a ``caption``
    that states all of it."""

    image: np.ndarray
    start: int
    stop: int
    block: int
    radius: float
    caption: str


def _embed(x, dimension: int, delay: int) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"a recurrence analysis needs a 1-D series, got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the series contains NaN or infinite values; clean or fill them first")
    points = np.ascontiguousarray(delay_embed(x, dimension, delay))
    if points.shape[0] < 10:
        raise InputError(
            f"only {points.shape[0]} delay vectors in m = {dimension} with delay {delay}: "
            "a recurrence analysis needs at least 10"
        )
    return points


@njit(cache=True)
def _close(Y, i, j, eps):
    for c in range(Y.shape[1]):
        if abs(Y[i, c] - Y[j, c]) > eps:
            return False
    return True


@njit(cache=True)
def _line_histograms(Y, eps, theiler):
    n = Y.shape[0]
    diagonal = np.zeros(n + 1, dtype=np.int64)
    vertical = np.zeros(n + 1, dtype=np.int64)
    for k in range(theiler + 1, n):
        run = 0
        for i in range(n - k):
            if _close(Y, i, i + k, eps):
                run += 1
            elif run > 0:
                diagonal[run] += 1
                run = 0
        if run > 0:
            diagonal[run] += 1
    for j in range(n):
        run = 0
        for i in range(n):
            if abs(i - j) > theiler and _close(Y, i, j, eps):
                run += 1
            elif run > 0:
                vertical[run] += 1
                run = 0
        if run > 0:
            vertical[run] += 1
    return diagonal, vertical


@njit(cache=True)
def _block_density(Y, eps, start, block, size):
    image = np.zeros((size, size))
    for a in range(size):
        for b in range(a, size):
            hits = 0
            for i in range(start + a * block, start + (a + 1) * block):
                for j in range(start + b * block, start + (b + 1) * block):
                    if _close(Y, i, j, eps):
                        hits += 1
            image[a, b] = hits / (block * block)
            image[b, a] = image[a, b]
    return image


def _pair_distances(points: np.ndarray, theiler: int, max_pairs: int, seed: int):
    n = points.shape[0]
    admissible = (n - theiler - 1) * (n - theiler) // 2
    if admissible <= 0:
        raise InputError(f"no pairs outside a Theiler window of {theiler} among {n} vectors")
    if admissible <= max_pairs:
        i, j = np.triu_indices(n, k=theiler + 1)
        exact = True
    else:
        rng = np.random.default_rng(seed)
        i = rng.integers(0, n, size=max_pairs)
        j = rng.integers(0, n, size=max_pairs)
        keep = np.abs(i - j) > theiler
        i, j = i[keep], j[keep]
        exact = False
    return np.max(np.abs(points[i] - points[j]), axis=1), exact


def recurrence_radius(
    x,
    recurrence_rate: float,
    dimension: int = 3,
    delay: int = 1,
    *,
    theiler: int = 0,
    max_pairs: int = EXACT_QUANTILE_PAIRS,
    seed: int = 0,
) -> tuple[float, str]:
    """The radius eps at which the fraction of recurrent admissible pairs is
    ``recurrence_rate`` (the fixed-RR threshold of Marwan et al. 2007, sec. 3.2.2), and a
    statement of how it was found (exact, or from a sample of ``max_pairs`` pairs)."""
    if not 0.0 < recurrence_rate < 1.0:
        raise InputError(f"the recurrence rate must lie in (0, 1), got {recurrence_rate}")
    points = _embed(x, dimension, delay)
    d, exact = _pair_distances(points, int(theiler), int(max_pairs), seed)
    radius = float(np.quantile(d, recurrence_rate))
    source = "recurrence rate (exact)" if exact else f"recurrence rate (from {d.size} pairs)"
    return radius, source


def _threshold(x, points, dimension, delay, radius, recurrence_rate, theiler):
    if (radius is None) == (recurrence_rate is None):
        raise InputError("state the threshold: give either a radius or a recurrence rate")
    if radius is not None:
        if not (np.isfinite(radius) and radius > 0):
            raise InputError(f"the recurrence radius must be a positive number, got {radius}")
        return float(radius), "radius"
    return recurrence_radius(x, recurrence_rate, dimension, delay, theiler=theiler)


def recurrence_matrix(
    x,
    dimension: int = 3,
    delay: int = 1,
    *,
    radius: float | None = None,
    recurrence_rate: float | None = None,
    theiler: int = 0,
    max_vectors: int = 5000,
) -> np.ndarray:
    """The boolean recurrence matrix R_ij (max norm), with |i - j| <= ``theiler`` set
    False. Refuses more than ``max_vectors`` vectors (an N x N matrix): use
    :func:`recurrence_quantification` or :func:`recurrence_image` for long records."""
    points = _embed(x, dimension, delay)
    n = points.shape[0]
    if n > max_vectors:
        raise InputError(
            f"{n} delay vectors make a {n} x {n} matrix; quantify them with "
            "recurrence_quantification, draw them with recurrence_image (window or blocks), "
            "or raise max_vectors"
        )
    eps, _ = _threshold(x, points, dimension, delay, radius, recurrence_rate, theiler)
    d = np.max(np.abs(points[:, None, :] - points[None, :, :]), axis=2)
    r = d <= eps
    i, j = np.indices((n, n))
    r[np.abs(i - j) <= theiler] = False
    return r


def _ratio(num: float, den: float) -> float:
    return float(num / den) if den > 0 else float("nan")


def recurrence_quantification(
    x,
    dimension: int = 3,
    delay: int = 1,
    *,
    radius: float | None = None,
    recurrence_rate: float | None = None,
    theiler: int = 0,
    min_line: int = 2,
) -> RecurrenceQuantification:
    """RR, DET, L, LAM, TT and L_max (Marwan et al. 2007, eqs. (54)-(62)) of the delay
    vectors of ``x`` at a stated threshold: ``radius`` (signal units, max norm) or
    ``recurrence_rate`` (its radius from the pair distances, :func:`recurrence_radius`).
    Pairs with |i - j| <= ``theiler`` are not counted (0: only the main diagonal)."""
    theiler, min_line = int(theiler), int(min_line)
    if theiler < 0:
        raise InputError(f"the Theiler window must be >= 0 samples, got {theiler}")
    if min_line < 2:
        raise InputError(f"the minimum line length must be >= 2, got {min_line}")
    points = _embed(x, dimension, delay)
    n = points.shape[0]
    if n - theiler - 1 < 1:
        raise InputError(f"no pairs outside a Theiler window of {theiler} among {n} vectors")
    eps, source = _threshold(x, points, dimension, delay, radius, recurrence_rate, theiler)
    diagonal, vertical = _line_histograms(points, eps, theiler)
    lengths = np.arange(diagonal.size)
    long = lengths >= min_line
    recurrent = float(np.sum(lengths * diagonal))
    pairs = (n - theiler - 1) * (n - theiler) / 2.0
    on_lines = float(np.sum((lengths * diagonal)[long]))
    n_lines = float(np.sum(diagonal[long]))
    on_verticals = float(np.sum((lengths * vertical)[long]))
    n_verticals = float(np.sum(vertical[long]))
    present = np.nonzero(diagonal)[0]
    top = int(present[-1]) if present.size else 0
    return RecurrenceQuantification(
        recurrence_rate=recurrent / pairs,
        determinism=_ratio(on_lines, recurrent),
        laminarity=_ratio(on_verticals, float(np.sum(lengths * vertical))),
        mean_diagonal_line=_ratio(on_lines, n_lines),
        trapping_time=_ratio(on_verticals, n_verticals),
        longest_diagonal_line=top,
        radius=eps,
        radius_source=source,
        dimension=int(dimension),
        delay=int(delay),
        theiler=theiler,
        min_line=min_line,
        n_vectors=int(n),
        diagonal_histogram=np.trim_zeros(diagonal, "b"),
        vertical_histogram=np.trim_zeros(vertical, "b"),
    )


def recurrence_image(
    x,
    dimension: int = 3,
    delay: int = 1,
    *,
    radius: float | None = None,
    recurrence_rate: float | None = None,
    window: tuple[int, int] | None = None,
    max_points: int = PLOT_POINTS,
    sampling_rate: float | None = None,
) -> RecurrenceImage:
    """The picture of the recurrence matrix, at most ``max_points`` pixels a side.

    ``window`` = (start, stop) delay-vector indices draws that part only (refused if
    longer than ``max_points``); without it a record of more vectors is block-averaged:
    each pixel is the recurrence density of a block x block square (the last
    n mod block vectors, fewer than one block, are named in the caption). The caption
    states the window, the block and the threshold.
    """
    points = _embed(x, dimension, delay)
    n = points.shape[0]
    eps, source = _threshold(x, points, dimension, delay, radius, recurrence_rate, 0)
    unit = "s" if sampling_rate else "samples"
    scale = 1.0 / sampling_rate if sampling_rate else 1.0
    if window is not None:
        start, stop = int(window[0]), int(window[1])
        if not 0 <= start < stop <= n:
            raise InputError(f"the window must satisfy 0 <= start < stop <= {n}, got {window}")
        if stop - start > max_points:
            raise InputError(
                f"a window of {stop - start} vectors exceeds {max_points} pixels: choose a "
                "shorter window or no window (block averaging)"
            )
        block = 1
    else:
        start, stop = 0, n
        block = max(1, -(-n // max_points))
    size = (stop - start) // block
    image = _block_density(points, eps, start, block, size)
    shown = start + size * block
    parts = [f"recurrence plot, m = {dimension}, delay {delay}, eps = {eps:.4g} ({source})"]
    parts.append(f"vectors {start}-{shown} ({start * scale:.4g}-{shown * scale:.4g} {unit}) of {n}")
    if block > 1:
        parts.append(f"block-averaged: {block} x {block} vectors per pixel (recurrence density)")
    if window is None and shown < n:
        parts.append(f"the last {n - shown} vectors (less than one block) are not drawn")
    return RecurrenceImage(image, start, shown, block, eps, "; ".join(parts))


def plot_recurrence(picture: RecurrenceImage, ax, *, sampling_rate: float | None = None):
    """Draw a :class:`RecurrenceImage` on a Matplotlib axis (object API, no pyplot state):
    black = recurrent (or dense), axes in seconds when ``sampling_rate`` is given."""
    scale = 1.0 / sampling_rate if sampling_rate else 1.0
    extent = (picture.start * scale, picture.stop * scale) * 2
    ax.imshow(
        picture.image,
        cmap="Greys",
        vmin=0.0,
        vmax=1.0 if picture.block == 1 else max(float(picture.image.max()), 1e-12),
        origin="lower",
        extent=extent,
        interpolation="nearest",
    )
    label = "t [s]" if sampling_rate else "vector index i"
    ax.set_xlabel(label)
    ax.set_ylabel(label.replace(" i", " j"))
    ax.set_title(picture.caption.split("; ")[0], fontsize=8)
    return ax
