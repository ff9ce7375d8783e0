"""chaosmeas.analysis.neighbours: the shared Theiler-window neighbour search equals a
brute-force search."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chaosmeas.analysis import neighbours
from chaosmeas.analysis.neighbours import nearest_neighbours
from chaosmeas.errors import InputError


def _brute(points, k, theiler, radius, p):
    n = points.shape[0]
    out_i = np.full((n, k), -1)
    out_d = np.full((n, k), np.inf)
    for i in range(n):
        d = np.linalg.norm(points - points[i], ord=p, axis=1)
        j = np.arange(n)
        ok = np.abs(j - i) > theiler
        if radius is not None:
            ok &= d <= radius
        order = j[ok][np.argsort(d[ok], kind="stable")][:k]
        out_i[i, : order.size] = order
        out_d[i, : order.size] = d[order]
    return out_i, out_d


@settings(max_examples=40, deadline=None)
@given(
    n=st.integers(5, 60),
    m=st.integers(1, 3),
    k=st.integers(1, 4),
    theiler=st.integers(0, 25),
    use_radius=st.booleans(),
    norm=st.sampled_from(["max", "euclidean"]),
    seed=st.integers(0, 10**6),
)
def test_equals_brute_force(n, m, k, theiler, use_radius, norm, seed):
    rng = np.random.default_rng(seed)
    # a slow random walk: temporal neighbours are spatial neighbours, as on a flow
    points = np.cumsum(rng.normal(size=(n, m)), axis=0)
    radius = float(np.median(np.abs(points - points.mean(0)))) if use_radius else None
    result = nearest_neighbours(points, k, theiler=theiler, radius=radius, norm=norm)
    p = np.inf if norm == "max" else 2
    bi, bd = _brute(points, k, theiler, radius, p)
    # distances agree exactly; indices may differ only between tied distances
    np.testing.assert_allclose(result.distances, bd, rtol=1e-12)
    assert np.all((result.indices == -1) == (bi == -1))
    ok = result.indices >= 0
    assert np.all(np.abs(result.indices[ok] - np.nonzero(ok)[0]) > theiler)


def test_a_large_window_on_a_flow_still_finds_neighbours_from_other_loops():
    t = np.arange(4000) * 0.05
    points = np.column_stack([np.sin(t), np.cos(t)])  # ~63 samples per loop
    result = nearest_neighbours(points, 1, theiler=40, queries=np.array([1000]))
    j = int(result.indices[0, 0])
    assert abs(j - 1000) > 40 and result.distances[0, 0] < 0.05


def test_bad_arguments_are_refused_with_a_message():
    with pytest.raises(InputError, match="norm"):
        nearest_neighbours(np.zeros((5, 1)), norm="taxicab")
    with pytest.raises(InputError, match="at least 2 vectors"):
        nearest_neighbours(np.zeros((1, 1)))


def test_bounded_tree_queries_give_the_same_neighbours(monkeypatch):
    # a wide window on a flow makes the candidate lists long: the search splits its tree
    # queries into chunks of rows and must not lose or duplicate any of them
    rng = np.random.default_rng(5)
    points = np.cumsum(rng.normal(size=(300, 2)), axis=0)
    whole = nearest_neighbours(points, 3, theiler=30)
    monkeypatch.setattr(neighbours, "MAX_CANDIDATES", 50)
    chunked = nearest_neighbours(points, 3, theiler=30)
    np.testing.assert_array_equal(chunked.distances, whole.distances)
    _, bd = _brute(points, 3, 30, None, np.inf)
    np.testing.assert_allclose(chunked.distances, bd, rtol=1e-12)


def test_nearest_in_another_point_set_equals_brute_force():
    rng = np.random.default_rng(2)
    points, queries = rng.normal(size=(300, 3)), rng.normal(size=(40, 3))
    for norm, p in (("max", np.inf), ("euclidean", 2)):
        found = neighbours.nearest_in(points, queries, 4, norm=norm)
        d = np.linalg.norm(queries[:, None, :] - points[None, :, :], ord=p, axis=2)
        np.testing.assert_array_equal(found.indices, np.argsort(d, axis=1, kind="stable")[:, :4])
        np.testing.assert_allclose(found.distances, np.sort(d, axis=1)[:, :4])
    # fewer points than k: the rest is marked missing
    short = neighbours.nearest_in(points[:2], queries, 4)
    assert (short.found == 2).all() and np.isinf(short.distances[:, 2:]).all()


def test_a_subsample_with_record_times_keeps_the_theiler_window_in_record_time():
    rng = np.random.default_rng(3)
    full = rng.normal(size=(400, 2))
    times = np.sort(rng.choice(400, size=150, replace=False))
    points = full[times]
    found = nearest_neighbours(points, 3, theiler=6, times=times, queries=np.arange(0, 150, 7))
    for row, q in enumerate(found.queries):
        d = np.max(np.abs(points - points[q]), axis=1)
        d[np.abs(times - times[q]) <= 6] = np.inf
        np.testing.assert_array_equal(found.indices[row], np.argsort(d, kind="stable")[:3])
    with pytest.raises(InputError, match="one time per point"):
        nearest_neighbours(points, 3, times=times[:-1])
