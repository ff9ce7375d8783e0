"""Straight-line fits shared by the estimators: local slopes and the widest plateau.

Both the correlation dimension (the scaling region of d log C / d log r, Grassberger &
Procaccia 1983; Theiler 1990, sec. 4) and the largest Lyapunov exponent (the linear
region of the divergence curve S(k), Rosenstein et al. 1993; Kantz 1994) are read from
the stretch of a curve over which its local slope is constant. Computing the curve is the
estimator's job; fitting it is this module's, written once, as FractalDimensions.jl's
``slopefit``/``linear_region`` serve all of its estimators.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from chaosmeas.errors import InputError

__all__ = ["line_slope", "local_slopes", "widest_plateau"]


def line_slope(x: np.ndarray, y: np.ndarray) -> float:
    """Least-squares slope of y against x (ordinary least squares, both 1-D)."""
    xc = np.asarray(x, dtype=float) - np.mean(x)
    yc = np.asarray(y, dtype=float) - np.mean(y)
    return float(xc @ yc / (xc @ xc))


def local_slopes(
    x: np.ndarray, y: np.ndarray, window: int, step: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares slopes of ``y`` against ``x`` through runs of ``window`` consecutive
    points, one run every ``step`` points (window = 2, step = 1: finite differences).

    ``x`` has shape (n,), ``y`` shape (n,) or (M, n) (one curve per row, same abscissae).
    Returns ``(centres, slopes)``: the mean abscissa of each run, shape (n',), and the
    slopes, shape (n',) or (M, n'), with n' = (n - window) // step + 1 (0 when n < window).
    """
    window, step = int(window), int(step)
    if window < 2:
        raise InputError(f"a local-slope window must span at least 2 points, got {window}")
    if step < 1:
        raise InputError(f"the local-slope step must be at least 1 point, got {step}")
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    rows = np.atleast_2d(y)
    if x.size < window:
        empty = np.empty((rows.shape[0], 0))
        return np.empty(0), empty if y.ndim > 1 else empty[0]
    # sliding-window least squares: slope = cov(x, y) / var(x) in each run
    xs = np.lib.stride_tricks.sliding_window_view(x, window)[::step]
    ys = np.lib.stride_tricks.sliding_window_view(rows, window, axis=1)[:, ::step]
    centres = xs.mean(axis=1)
    xc = xs - centres[:, None]
    slopes = np.einsum("rw,mrw->mr", xc, ys) / np.einsum("rw,rw->r", xc, xc)
    return centres, slopes if y.ndim > 1 else slopes[0]


def widest_plateau(
    x: np.ndarray,
    slopes: np.ndarray,
    *,
    rel_tol: float,
    abs_tol: float = 0.0,
    centre: str = "mean",
    candidate: np.ndarray | None = None,
    accept: Callable[[int, int], bool] | None = None,
    min_span: float = 0.0,
    min_points: int = 1,
) -> tuple[int, int] | None:
    """The widest run [lo, hi] (inclusive indices, widest in ``x[hi] - x[lo]``) over which
    every slope lies within ``rel_tol * |c| + abs_tol`` of their common centre c.

    ``slopes`` has shape (n,) or (k, n): with several rows (e.g. the top embedding
    dimensions) all of them must share the plateau. ``centre``: ``"mean"`` or
    ``"median"`` of the run. A run is grown from each admissible start while it stays
    within the band and every point is a ``candidate``; it is reported only if it holds
    ``min_points`` points, spans at least ``min_span`` and ``accept(lo, hi)`` agrees (a
    further test, such as the slopes no longer growing with m, that a longer run may
    still pass). Among runs of equal span the earliest wins. None when there is none.
    """
    if centre not in ("mean", "median"):
        raise InputError(f"plateau centre must be 'mean' or 'median', got {centre!r}")
    x = np.asarray(x, dtype=float)
    rows = np.atleast_2d(np.asarray(slopes, dtype=float))
    n = x.size
    ok = np.ones(n, bool) if candidate is None else np.asarray(candidate, bool)
    middle = np.mean if centre == "mean" else np.median
    best, best_span = None, min_span - 1e-12
    for lo in range(n):
        if not ok[lo]:
            continue
        for hi in range(lo, n):
            if not ok[hi]:
                break
            run = rows[:, lo : hi + 1]
            c = float(middle(run))
            if np.any(np.abs(run - c) > rel_tol * abs(c) + abs_tol):
                break
            if hi - lo + 1 < min_points or (accept is not None and not accept(lo, hi)):
                continue
            span = x[hi] - x[lo]
            if span > best_span:
                best, best_span = (lo, hi), span
    return best
