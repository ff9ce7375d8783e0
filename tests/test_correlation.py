"""Correlation sums (Grassberger & Procaccia 1983) with a Theiler window: exactness
against brute-force pair counting, the shared vector set, the subsample's unbiasedness
and the known sums of white noise."""

import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from oracles import brute_force_counts

from chaosmeas.analysis import correlation
from chaosmeas.analysis.correlation import (
    PROBE_PARTNERS,
    _morton_keys,
    _search,
    _sorted_cuts,
    _van_der_corput_order,
    admissible_pairs,
    block_edges,
    correlation_sum,
    default_radii,
    fixed_mass_correlation_sum,
    reference_order,
)
from chaosmeas.errors import InputError


@st.composite
def small_problems(draw):
    n = draw(st.integers(12, 90))
    quantised = draw(st.booleans())
    if quantised:
        # few distinct levels: many zero distances and many ties exactly at the radii
        levels = draw(st.integers(1, 6))
        x = np.array(draw(st.lists(st.integers(0, levels), min_size=n, max_size=n)), float)
        x = x * draw(st.sampled_from([1.0, 0.1, 0.37]))
    else:
        x = np.array(draw(st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=n, max_size=n)))
    max_m = draw(st.integers(1, 5))
    dims = sorted(draw(st.sets(st.integers(1, max_m), min_size=1)) | {max_m})
    delay = draw(st.integers(1, 3))
    theiler = draw(st.integers(0, 6))
    norm = draw(st.sampled_from(["max", "euclidean"]))
    return x, dims, delay, theiler, norm


def _radii_with_ties(x, delay, rng):
    """Radii that include actual pair distances, so d == r ties occur."""
    d = np.abs(x[:, None] - x[None, :]).ravel()
    d2 = np.sqrt(d[: d.size // 2] ** 2 + d[d.size // 2 : 2 * (d.size // 2)] ** 2)
    pool = np.unique(np.concatenate([d, d2, rng.uniform(0, 2 * np.ptp(x) + 1, 10)]))
    pool = pool[pool > 0]
    if pool.size == 0:
        return np.array([0.5, 1.0])
    return np.unique(rng.choice(pool, size=min(pool.size, 25), replace=False))


@settings(max_examples=150, deadline=None)
@given(small_problems(), st.integers(0, 2**32 - 1))
def test_equals_brute_force(problem, seed):
    x, dims, delay, theiler, norm = problem
    if x.size < (dims[-1] - 1) * delay + theiler + 2:
        with pytest.raises(InputError, match="at least"):
            correlation_sum(x, dims, delay, theiler=theiler, norm=norm)
        return
    radii = _radii_with_ties(x, delay, np.random.default_rng(seed))
    cs = correlation_sum(x, dims, delay, radii=radii, theiler=theiler, norm=norm)
    expected = brute_force_counts(x, dims, delay, radii, theiler, norm)
    assert cs.counts.dtype == np.int64
    assert np.array_equal(cs.counts, expected)
    assert cs.n_vectors == x.size - (dims[-1] - 1) * delay
    assert cs.n_pairs == admissible_pairs(cs.n_vectors, theiler)


@pytest.mark.parametrize("norm", ["max", "euclidean"])
def test_default_radii_exact_and_reach_all_pairs(norm):
    x = np.round(np.random.default_rng(3).normal(size=400), 1)  # quantised: zero distances
    cs = correlation_sum(x, range(1, 6), 2, theiler=3, norm=norm)
    assert np.all(cs.radii > 0) and np.all(np.diff(cs.radii) > 0)
    assert np.allclose(np.diff(np.log(cs.radii)), np.log(cs.radii[1] / cs.radii[0]))
    assert np.array_equal(cs.counts, brute_force_counts(x, range(1, 6), 2, cs.radii, 3, norm))
    # the largest default radius is the diameter of the embedded set: every pair inside
    assert np.all(cs.counts[:, -1] == cs.n_pairs)


def test_same_vector_set_for_every_dimension():
    x = np.random.default_rng(4).normal(size=300)
    radii = np.geomspace(0.05, 5, 30)
    full = correlation_sum(x, range(1, 7), 3, radii=radii, theiler=2)
    part = correlation_sum(x, [2, 6], 3, radii=radii, theiler=2)
    assert part.n_pairs == full.n_pairs and part.n_vectors == full.n_vectors
    assert np.array_equal(part.counts, full.counts[[1, 5]])
    # and adding a coordinate can only separate vectors further
    assert np.all(np.diff(full.counts, axis=0) <= 0)


def test_white_noise_follows_product_law():
    # iid uniform noise, max norm: P(max_k |u_k - v_k| < r) = (2r - r^2)^m exactly;
    # pairs are dependent, so allow a generous 4 binomial standard errors (of N, not N^2)
    n = 3000
    x = np.random.default_rng(5).uniform(size=n)
    radii = np.array([0.05, 0.1, 0.2, 0.4])
    cs = correlation_sum(x, [1, 2, 3], 1, radii=radii, theiler=3)
    for row, m in enumerate(cs.dimensions):
        p = (2 * radii - radii**2) ** m
        sigma = np.sqrt(p * (1 - p) / n) * 2
        assert np.all(np.abs(cs.C[row] - p) < 4 * sigma), (m, cs.C[row], p)


def test_euclidean_ball_versus_cube():
    # at small r in m = 2, a disc of radius r holds pi/4 of the square of half-side r
    x = np.random.default_rng(6).uniform(size=4000)
    radii = np.array([0.02, 0.04])
    cmax = correlation_sum(x, [2], 1, radii=radii, theiler=1).C[0]
    ceuc = correlation_sum(x, [2], 1, radii=radii, theiler=1, norm="euclidean").C[0]
    assert np.allclose(ceuc / cmax, np.pi / 4, rtol=0.08)


def test_default_radii_follow_embedded_data_for_noise():
    # fixed radii tied to the raw spread leave no pairs at m = 10 for noise (FIELD_NOTES);
    # radii that follow the embedded data keep pairs at the smallest radius in m = 10
    x = np.random.default_rng(7).normal(size=2000)
    cs = correlation_sum(x, range(1, 11), 1)
    assert cs.counts[-1, 0] > 0
    assert cs.counts[0, 0] < cs.n_pairs


def test_subsample_exact_below_and_unbiased_above():
    x = np.random.default_rng(8).normal(size=1500)
    radii = np.geomspace(0.2, 4, 12)
    s = radii[5]
    exact = correlation_sum(x, [1, 3], 1, radii=radii, theiler=2)
    runs = np.array(
        [
            correlation_sum(
                x, [1, 3], 1, radii=radii, theiler=2, n_reference=150, subsample_radius=s,
                seed=seed,
            ).counts
            for seed in range(40)
        ]
    )  # fmt: skip
    assert np.all(runs[:, :, :6] == exact.counts[:, :6])
    assert np.all(np.diff(runs, axis=2) >= 0)  # C stays monotone across the junction
    mean = runs.mean(axis=0)[:, 6:]
    sem = runs.std(axis=0, ddof=1)[:, 6:] / np.sqrt(runs.shape[0])
    assert np.all(np.abs(mean - exact.counts[:, 6:]) <= 4 * sem + 1)
    assert np.all(runs.std(axis=0)[:, 6:] > 0)  # it really was a subsample
    one = correlation_sum(
        x, [1, 3], 1, radii=radii, theiler=2, n_reference=150, subsample_radius=s, seed=0
    )
    assert one.n_reference == 150 and one.subsample_radius == s


def test_progress_reports_increasing_fractions():
    seen = []
    correlation_sum(np.random.default_rng(9).normal(size=3000), [1, 2], 1, progress=seen.append)
    assert len(seen) > 1 and np.all(np.diff(seen) >= 0) and seen[-1] == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"x": [0.0, np.nan] * 50}, "NaN or infinite"),
        ({"x": np.arange(30.0), "dimensions": [10], "delay": 3}, "at least .* 35 samples"),
        ({"radii": [0.1, 0.1, 0.3]}, "increasing"),
        ({"radii": [0.0, 0.3]}, "positive"),
        ({"norm": "manhattan"}, "norm"),
        ({"dimensions": [0, 2]}, "positive integers"),
        ({"x": np.ones(100)}, "constant"),
    ],
)
def test_rejects_bad_input(kwargs, match):
    args = {"x": np.random.default_rng(0).normal(size=100), "dimensions": [1, 2], "delay": 1}
    args.update(kwargs)
    x, dims, delay = args.pop("x"), args.pop("dimensions"), args.pop("delay")
    with pytest.raises(InputError, match=match):
        correlation_sum(x, dims, delay, **args)


def test_default_radii_positive_for_quantised_data():
    x = np.repeat(np.arange(5.0), 40)  # long runs: nearest neighbours at distance 0
    r = default_radii(x, 20, dimension=2, delay=1)
    assert r[0] > 0 and np.all(np.diff(r) > 0)


def _henon(n, seed=0):
    from chaosmeas.datasets import reference_systems

    return reference_systems.henon(n, seed=seed)[:, 0]


@pytest.mark.parametrize("norm", ["max", "euclidean"])
@pytest.mark.parametrize("levels", [None, 20])
def test_fixed_mass_with_every_reference_is_the_all_pairs_sum(norm, levels):
    # a target no radius can reach uses every vector as a reference point: the ordered
    # pairs are each unordered pair twice, so C equals the exact C to rounding; a record
    # on 20 levels per unit puts ties at the radii (the m = 1 counts' scans and searches)
    x = _henon(600, seed=2)
    radii = np.geomspace(0.01, 2.0, 17)
    if levels is not None:
        x = np.round(x * levels) / levels
        radii = np.unique(np.concatenate([radii, np.arange(1, 30) / levels]))
    fm = fixed_mass_correlation_sum(
        x, range(1, 5), 2, radii=radii, theiler=3, norm=norm, target_pairs=10**9, block=5
    )
    exact = brute_force_counts(x, range(1, 5), 2, radii, 3, norm)
    assert fm.method == "fixed_mass"
    assert np.all(fm.references == fm.n_vectors)
    assert np.array_equal(fm.counts, exact)
    assert np.array_equal(fm.support, 2 * exact)


def _assert_errors_hold(fm, exact, beyond_3=0.05, rms=None):
    """Standard errors that mean something: z = (C - exact) / error has fewer than
    ``beyond_3`` of its entries beyond 3, none beyond 6 (and an rms below ``rms``)."""
    z = (fm.C - exact.C) / fm.errors
    assert np.mean(np.abs(z) > 3) < beyond_3
    assert np.all(np.abs(z) < 6)
    if rms is not None:
        assert np.sqrt(np.mean(z**2)) < rms


def test_fixed_mass_is_unbiased_within_its_errors():
    x = _henon(4000, seed=3)
    radii = np.geomspace(0.005, 1.0, 24)
    exact = correlation_sum(x, range(1, 7), 1, radii=radii, theiler=2)
    runs = [
        fixed_mass_correlation_sum(
            x, range(1, 7), 1, radii=radii, theiler=2, target_pairs=300, min_references=30,
            seed=seed,
        )
        for seed in range(6)
    ]  # fmt: skip
    for fm in runs:
        assert fm.n_reference < fm.n_vectors  # it really subsampled
        assert np.all(fm.errors >= fm.C / np.sqrt(np.maximum(fm.support, 1)) - 1e-15)
        _assert_errors_hold(fm, exact)
    # and the target was met wherever the record allowed it
    fm = runs[0]
    short = fm.support[-1] < 300
    assert np.all(fm.references[short] == fm.n_vectors)


def test_fixed_mass_partner_subsets_at_large_radii_stay_unbiased():
    # a visit budget of 100 vectors a reference point (max_visits / min_references): the
    # large-radius blocks, whose neighbourhoods hold most of the record, must take their
    # m >= 2 partners from a random subset, and still estimate C within their errors
    x = _henon(4000, seed=5)
    radii = np.geomspace(0.005, 1.0, 24)
    exact = correlation_sum(x, range(1, 7), 1, radii=radii, theiler=2)
    for seed in range(4):
        fm = fixed_mass_correlation_sum(
            x, range(1, 7), 1, radii=radii, theiler=2, target_pairs=300, min_references=30,
            max_visits=3000, seed=seed,
        )  # fmt: skip
        # full partner sets would give ~ references * n_vectors * C pairs at m = 2
        full = fm.references * fm.n_vectors * fm.C[1]
        assert np.all(fm.support[1, -8:] < 0.5 * full[-8:])
        # m = 1 keeps every vector as a partner
        assert np.allclose(fm.support[0, -8:], fm.references[-8:] * fm.n_vectors * fm.C[0, -8:],
                           rtol=0.01)  # fmt: skip
        _assert_errors_hold(fm, exact)


def test_fixed_mass_probe_on_a_partner_subset_of_a_long_record_stays_unbiased():
    # beyond PROBE_PARTNERS vectors a block's first reference points are paired with a
    # random subset of the record only (their cost, scaled to the record, sizes the
    # block's partner subset): the estimate must stay within its errors, and the large
    # radii must still get a subset of their own, smaller than the probe's
    x = _henon(3 * PROBE_PARTNERS // 2, seed=8)
    radii = np.geomspace(0.005, 1.0, 24)
    exact = correlation_sum(x, range(1, 6), 1, radii=radii, theiler=2)
    for seed in range(3):
        fm = fixed_mass_correlation_sum(
            x, range(1, 6), 1, radii=radii, theiler=2, target_pairs=300, min_references=100,
            max_visits=20_000, seed=seed, block=8,
        )  # fmt: skip
        assert fm.partners[0] == fm.n_vectors > PROBE_PARTNERS  # small radii: every vector
        assert fm.partners[-1] < PROBE_PARTNERS
        # at this small budget the stated errors run ~1.1-1.3x small at the largest radii
        # with the probe over every vector as well (8 seeds: rms z 0.9-1.3, 0.8-1.1 now)
        _assert_errors_hold(fm, exact, beyond_3=0.1, rms=1.5)


@pytest.mark.parametrize("norm", ["max", "euclidean"])
@pytest.mark.parametrize("levels", [None, 40])
def test_fixed_mass_dense_walk_counts_what_the_pair_walk_counts(norm, levels, monkeypatch):
    # blocks with large neighbourhoods count their pairs box by box, dimension by dimension,
    # with vectorised comparisons (_dense_walk), and take the partners inside the Theiler
    # window out afterwards; the same float operations as the pair walk, so the same counts,
    # down to the ties of a quantised record at the radii: every block dense, none, or the
    # default's choice, with and without partner subsets
    x = _henon(6000, seed=9)
    if levels is not None:
        x = np.round(x * levels) / levels
    radii = np.concatenate([np.geomspace(0.004, 0.05, 12), np.arange(2, 40) / levels
                            if levels else np.geomspace(0.06, 1.5, 20)])  # fmt: skip
    options = dict(
        radii=np.unique(radii), theiler=7, norm=norm, target_pairs=400, min_references=40,
        max_visits=4000, seed=3, block=(4, 4, 8),
    )  # fmt: skip
    sums = {}
    for threshold in (0.0, np.inf, correlation.DENSE_VISITS):
        monkeypatch.setattr(correlation, "DENSE_VISITS", threshold)
        sums[threshold] = fixed_mass_correlation_sum(x, range(1, 7), 2, **options)
    dense = sums[0.0]
    assert np.any(dense.partners < dense.n_vectors)  # subsets at the large radii
    assert np.any(dense.partners == dense.n_vectors)  # and whole-record blocks
    for other in sums.values():
        for name in ("counts", "pairs", "c_errors", "references", "partners"):
            assert np.array_equal(getattr(dense, name), getattr(other, name)), name


def test_fixed_mass_reaches_the_target_with_few_references_at_large_radii():
    x = _henon(20000, seed=4)
    radii = np.geomspace(0.002, 1.0, 16)
    fm = fixed_mass_correlation_sum(
        x, range(1, 6), 1, radii=radii, target_pairs=2000, min_references=40, seed=0, block=4
    )
    # C grows with r, so the reference points needed fall with it
    assert np.all(np.diff(fm.references) <= 0)
    assert fm.references[-1] < fm.references[0]
    assert np.all(fm.support[-1][fm.references < fm.n_vectors] >= 2000)


def test_stratified_reference_points_cover_the_attractor_evenly():
    # the first reference points are a systematic sample along a space-filling curve: the
    # octiles of x_i hold their share of the first 256 to within the rounding (chi^2 of
    # the shares below 1.5, measured 0.2-1.2), where random draws scatter as chi^2 with
    # 7 degrees of freedom (measured 2.8-10.8 on the same pools)
    x = _henon(5000, seed=6)
    n = x.size - 2
    edges = np.quantile(x[:n], np.linspace(0, 1, 9))

    def chi2(refs):
        shares = np.histogram(x[refs[:256]], edges)[0]
        return float(np.sum((shares - 32.0) ** 2 / 32.0))

    spread = {"random": [], "stratified": []}
    for seed in range(5):
        pool = np.random.default_rng(seed).permutation(n).astype(np.int64)
        for order in spread:
            refs = reference_order(x, 1, pool, order, 3)
            assert np.array_equal(np.sort(refs), np.arange(n))  # a permutation
            spread[order].append(chi2(refs))
    assert max(spread["stratified"]) < 1.5
    assert np.mean(spread["random"]) > 2.5
    # one coordinate (max_m = 1): the key is x itself, quantised within uint64 (a 64-bit
    # quantisation cast the maximum beyond it, with numpy's "invalid value" warning)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        refs = reference_order(x, 1, pool, "stratified", 1)
    assert chi2(refs) < 0.5
    with pytest.raises(InputError, match="order"):
        reference_order(x, 1, pool, "sorted")


@pytest.mark.parametrize(
    "values",
    [
        np.random.default_rng(0).standard_normal(3001),
        np.round(np.random.default_rng(1).standard_normal(2000) * 3),  # many ties
        np.r_[np.zeros(500), 1e-300, np.ones(500) * 7.0],  # two clusters, a subnormal gap
        np.full(64, 2.5),  # constant
        np.array([1.0]),
        np.random.default_rng(2).lognormal(0, 4, 5000),  # heavy tail: crowded buckets
    ],
)
def test_bucketed_search_equals_a_whole_array_search(values):
    # the m = 1 counts' binary searches start in the buckets around the value; whatever
    # the value (inside, outside, on a tie, on a bucket edge), the position is numpy's
    ordered = np.sort(values)
    cuts, lo, inv_width = _sorted_cuts(ordered)
    rng = np.random.default_rng(3)
    span = float(ordered[-1] - ordered[0]) or 1.0
    probes = np.r_[
        ordered,
        np.nextafter(ordered, np.inf),
        np.nextafter(ordered, -np.inf),
        ordered[0] - span * rng.random(20),
        ordered[-1] + span * rng.random(20),
        ordered[0] + span * rng.random(200),
        lo + np.arange(cuts.size) / (inv_width or 1.0),  # the bucket edges themselves
    ]
    for v in probes:
        for right, side in ((False, "left"), (True, "right")):
            assert _search(ordered, cuts, lo, inv_width, v, right) == np.searchsorted(
                ordered, v, side=side
            )


def _moved_bits(v, places):
    out = np.zeros_like(v)
    for bit, place in enumerate(places):
        out |= ((v >> np.uint64(bit)) & np.uint64(1)) << np.uint64(place)
    return out


@pytest.mark.parametrize("coordinates", [1, 2, 3])
def test_curve_keys_and_bit_reversed_order_are_the_definitions(coordinates):
    # the compiled Morton keys interleave the coordinates' bits (bit b of coordinate k
    # to bit k + b * coordinates) and the van der Corput order sorts by the reversed
    # bits of (position + shift) mod n, as the vector formulation they replaced did
    rng = np.random.default_rng(coordinates)
    x = rng.standard_normal(1200)
    head = rng.permutation(1000).astype(np.int64)
    levels = min(64 // coordinates, 52)
    lo, span = float(x.min()), float(np.ptp(x))
    scale = (2.0**levels - 1.0) / span
    expected = np.zeros(head.size, dtype=np.uint64)
    for k in range(coordinates):
        q = ((x[head + 2 * k] - lo) * scale).astype(np.uint64)
        expected |= _moved_bits(q, range(k, 64, coordinates)[:levels])
    assert np.array_equal(_morton_keys(x, head, 2, coordinates, levels, lo, scale), expected)
    for n, shift in ((1000, 417), (1024, 0), (1, 0), (3, 2)):
        bits = max(1, int(np.ceil(np.log2(n))))
        place = (np.arange(n, dtype=np.uint64) + np.uint64(shift)) % np.uint64(n)
        reversed_place = _moved_bits(place, range(bits - 1, -1, -1))
        assert np.array_equal(
            _van_der_corput_order(n, shift, bits), np.argsort(reversed_place, kind="stable")
        )


def test_stratified_reference_points_shrink_the_error_at_large_radii():
    # where C is large its error is the scatter of the reference points' own C between
    # denser and sparser parts of the attractor, which stratified sampling removes: over
    # the same 16 seeds and 64 reference points the rms error of C falls well below the
    # random draw's (measured: 0.022 against 0.056); that it stays unbiased within its
    # errors, the z-score tests above check (they run with the default, stratified, order)
    x = _henon(6000, seed=7)
    radii = np.geomspace(0.05, 1.0, 8)
    exact = correlation_sum(x, range(1, 5), 1, radii=radii, theiler=2)
    rms = {}
    for order in ("random", "stratified"):
        runs = [
            fixed_mass_correlation_sum(
                x, range(1, 5), 1, radii=radii, theiler=2, target_pairs=50, min_references=64,
                seed=seed, order=order,
            )
            for seed in range(16)
        ]  # fmt: skip
        assert all(np.all(fm.references == 64) for fm in runs)
        deviation = np.array([fm.C / exact.C - 1 for fm in runs])
        rms[order] = float(np.sqrt(np.mean(deviation**2)))
    assert rms["stratified"] < 0.6 * rms["random"]


def test_block_edges_follow_the_widths_and_repeat_the_last():
    assert block_edges(10, 4).tolist() == [0, 4, 8, 10]
    assert block_edges(40, (8, 8, 16)).tolist() == [0, 8, 16, 32, 40]
    assert block_edges(5, (8, 16)).tolist() == [0, 5]
    with pytest.raises(InputError):
        block_edges(10, (8, 0))
    with pytest.raises(InputError):
        block_edges(10, ())
