"""Is the record stationary? Segments compared, against shuffled order and surrogates.

Time-averaged invariants (D2, Lyapunov exponents, the surrogate test's null) presuppose
that the record samples one and the same invariant measure from start to end. A noise
level that triples halfway, a belt speed or normal force that drifts, a slowly growing
amplitude: the record then mixes several measures, and a "D2" of the mixture means
nothing. Every text of the field says to check this first (Kantz & Schreiber, *Nonlinear
Time Series Analysis*, ch. 2.4 and 13.2).

The test, after Schreiber (Phys. Rev. Lett. 78, 843 (1997): the cross-prediction error
of every segment from every other as a measure of their dynamical similarity):

1. Cut the record into S consecutive segments of equal length, each long enough to cover
   many correlation times, and leave a gap of a Theiler window plus the embedding span
   between them, so no delay vector of one segment is correlated in time with one of the
   next.
2. gamma_ij = the error of the locally constant predictor (the statistic of the surrogate
   test, :func:`chaosmeas.analysis.surrogates.prediction_error`) of segment j's futures
   (one delay ahead) from the ``neighbours`` nearest delay vectors of segment i, in
   standard deviations of the record; gamma_ii excludes the Theiler window. The
   dissimilarity D_ij = gamma_ij + gamma_ji - gamma_ii - gamma_jj is how much worse the
   two segments predict each other than themselves: zero for segments of one dynamics,
   positive when the attractor moved (a mean or parameter drift), changed size (a
   modulation) or the noise changed. Long records are represented by random subsamples
   of at most ``max_vectors`` prediction points and ``max_points`` database vectors per
   segment.
3. Statistic: the Mantel correlation between D_ij and the time lag |i - j| (Mantel, Cancer
   Res. 27, 209 (1967)). Any change that is slow or one-off (a drift, a jump, a slow
   modulation) makes segments far apart in time more different than neighbours.
4. Null, two of them; a record is flagged only when both are rejected (an
   intersection-union test, Berger, Technometrics 24, 295 (1982): its level is at most
   ``alpha`` whenever either null holds; ``p_value`` is the larger of the two p-values).

   a. Exchangeable segments: a stationary record's segments, each longer than its
      correlation time, carry no information in their time order. ``p_permutation`` is
      the fraction of random re-orderings of the segments whose Mantel correlation is at
      least the observed one (exact under exchangeability).
   b. The record's own linear correlations. When the correlation time is not short
      compared with a segment (narrow-band noise, whose envelope and phase wander
      slowly), neighbouring segments are alike although the process is stationary, and
      (a) alone over-flags. ``p_surrogates`` ranks the observed Mantel correlation among
      those of phase-randomised surrogates of the whole record (Theiler et al., Physica
      D 58, 77 (1992)), each mapped by rank onto the data's values (the amplitude
      adjustment of Schreiber & Schmitz, PRL 77, 635 (1996)), cut into the same
      segments, subsampled at the same indices and scored by the same predictor: they
      are stationary by construction, share the spectrum and so the slow correlations,
      and their segments are exchangeable with the data's under the null of a
      stationary linear process. At most ``n_surrogates`` are drawn, sequentially
      (Besag & Clifford, Biometrika 78, 301 (1991)): drawing stops as soon as enough of
      them reach the observed value that the record cannot be flagged. They are drawn
      only when (a) rejects, so a record that passes (a) costs nothing more.

   What neither null can tell apart: a record shorter than its own slowest time scale.
   One full period of an amplitude modulation over the record has a spectrum of three
   lines one frequency bin apart; surrogates with random sideband phases are modulated
   in amplitude or in phase, and the data's modulation is no longer exceptional (flagged
   in 2 of 10 seeds, against 10 of 10 by the permutation null alone); a modulation that
   grows or decays over the record is still flagged (10 of 10).
   The plate D files of data_synthetic/ (5 s) are quasi-periodic with a beat of about
   8.7 s (the dissimilarity to the first segment rises and falls again with that period
   in a 20 s simulation, which neither null rejects): in 5 s the state moves along half
   of that slow cycle, exactly what a drift does, and the beat is finer than the 0.2 Hz
   resolution of the record's spectrum, so its surrogates do not carry it. Such a record
   is flagged, rightly in the sense that its time averages do not yet represent the
   invariant measure. (The beam C files are flagged for the interferometer drift of
   0.2 um/s their scene's chain adds, about 2 % of their standard deviation over 5 s:
   with the linear fit removed they pass.)

Measured at 5 %, before (permutation null alone) and after (both nulls, 19 surrogates):
stationary Lorenz x (dt = 0.04), Hénon x, AR(1) phi = 0.95 and white noise, N = 4000,
20 seeds: 0, 3, 0, 0 flagged before and 0, 2, 0, 0 after; phase-randomised Rössler x
(dt = 0.2) at N = 5000 (8 segments) and 2*10^4 (16): 5 and 6 of 20 before, 1 and 0 after;
its IAAFT surrogates: 5 and 5 before, 0 and 0 after. Power over 10 seeds, before / after:
a noise level tripling halfway 10 / 9, a mean drift of 2 sd in AR(1) 10 / 10, Hénon a
1.3 -> 1.4 and Lorenz rho 28 -> 45 over the record 10 / 10 each, an amplitude growing
from 0.5 to 1.5 10 / 10, one full period of a +-50 % modulation 10 / 2 (above).

Why not the distributions alone: a kernel two-sample distance of the segments' delay
vectors (Kantz, Phys. Rev. E 49, 5091 (1994), cross-correlation sums) in the same test
missed a Lorenz flow whose rho drifts from 28 to 40 over 160 time units (1 of 5 seeds at
p <= 0.05), where the cross-prediction errors flag 5 of 5 (p = 0.001-0.013): a chaotic
flow's segments differ a lot in *where* on the attractor they spend their time, little
in how nearby states evolve.

The result also names the split that separates the record best (segments 1..k against
k+1..S, the largest between-group minus within-group dissimilarity, the energy statistic
of Székely & Rizzo) and each segment's mean, standard deviation and dissimilarity to the
others: the segment-by-segment statistic for the report's panel
(:func:`chaosmeas.analysis.figures.stationarity_panel`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from chaosmeas.analysis.embedding import delay_embed
from chaosmeas.analysis.neighbours import nearest_in, nearest_neighbours, neighbour_tree
from chaosmeas.analysis.surrogates import fast_length, phase_randomised
from chaosmeas.errors import InputError

__all__ = [
    "MAX_SEGMENTS",
    "MIN_SEGMENTS",
    "StationarityTest",
    "segment_bounds",
    "stationarity_test",
]

MIN_SEGMENTS = 4  # 4! = 24 orderings: the smallest count whose p-value can reach 0.05
MAX_SEGMENTS = 16
# A segment spans at least this many delays (the delay ~ a quarter of a dominant period or
# the decorrelation time: 80 delays ~ 20 periods) and this many samples, so that it samples
# the measure. Shorter segments break the exchangeability the null rests on: Lorenz x
# (dt = 0.04, delay 4, N = 2000) was flagged in 6 of 40 seeds at 5 % with 40 delays per
# segment (11 segments), in 2 of 40 with 80 (5 segments); at dt = 0.01, N = 8000: 6 and 3
# of 40. Neighbouring segments of a short record share its slowest motion (the lobe
# switching of the Lorenz attractor).
SEGMENT_DELAYS = 80
SEGMENT_SAMPLES = 100
# A long, oversampled record is tested on every q-th sample: what the test reads (at most
# max_points database vectors of 3 coordinates a segment, futures one delay on) is then
# the same kind of sample of the same vectors, but each of the 19 surrogates costs an FFT and
# a sort of N / q samples, not of N (a drifting 10^7-sample WAV at 48 kHz, delay 4792
# samples: the stationarity stage took 66 s, 19 surrogates of 2-3 s each). The strided
# record keeps at least STRIDED_SAMPLES samples (16 segments x 4096 database points x 4)
# and its delay at least STRIDED_DELAY samples.
# the hint to detrend: the segment means on a straight line (R^2) that moves by this many
# within-segment standard deviations over the record
MEAN_DRIFT_R2 = 0.8
MEAN_DRIFT_CHANGE = 0.5
STRIDED_SAMPLES = 1 << 18
STRIDED_DELAY = 16
# A (strided) record longer than this is tested on its first fast_length(N) samples (the
# last <~1 % left out), so that its surrogates' FFTs have a 5-smooth length.
FAST_FFT_SAMPLES = 1 << 15


@dataclass(frozen=True)
class StationarityTest:
    """Result of :func:`stationarity_test`.

    ``bounds`` (S, 2): first and one-past-last sample each segment's predictions use.
    ``dissimilarity`` (S, S): the excess cross-prediction error D_ij (zero diagonal), in
    standard deviations of the record; ``self_prediction`` (S,): gamma_ii.
    ``statistic``: the Mantel correlation of D_ij with |i - j|; ``p_value`` its
    p-value: the larger of ``p_permutation`` (segments re-ordered) and ``p_surrogates``
    (phase-randomised surrogates of the whole record; None when the permutation test did
    not reject, so no surrogate was needed), None when the record is too short for
    ``MIN_SEGMENTS`` segments; ``n_surrogates``: how many surrogates were drawn.
    ``stationary``: p_value > alpha (None when untested). ``split``: k, the
    best split into segments [0, k) and [k, S); ``between`` and ``within``: the mean D_ij
    across and within its two groups. ``segment_mean``, ``segment_std``: in signal units;
    ``segment_distance``: each segment's mean D_ij to the others.
    """

    n_segments: int
    bounds: np.ndarray = field(repr=False)
    dissimilarity: np.ndarray = field(repr=False)
    self_prediction: np.ndarray = field(repr=False)
    statistic: float | None
    p_value: float | None
    alpha: float
    stationary: bool | None
    split: int | None
    between: float | None
    within: float | None
    segment_mean: np.ndarray = field(repr=False)
    segment_std: np.ndarray = field(repr=False)
    segment_distance: np.ndarray = field(repr=False)
    n_permutations: int
    parameters: dict = field(default_factory=dict)
    reason: str = ""
    p_permutation: float | None = None
    p_surrogates: float | None = None
    n_surrogates: int = 0

    @property
    def flagged(self) -> bool:
        """True when the test rejected stationarity."""
        return self.stationary is False

    def groups(self, split: int | None = None) -> tuple[tuple[float, float], ...]:
        """(mean, standard deviation) of segments [0, k) and [k, S), k = ``split``
        (default the best split), pooled from the segment statistics."""
        k = self.split if split is None else int(split)
        out = []
        for sl in (slice(0, k), slice(k, None)):
            m, sd = self.segment_mean[sl], self.segment_std[sl]
            mean = float(np.mean(m))
            out.append((mean, float(np.sqrt(np.mean(sd**2 + (m - mean) ** 2)))))
        return tuple(out)

    def null_text(self) -> str:
        """Which nulls gave ``p_value`` (the larger of the two p-values when both ran)."""
        perm = f"permutation test p = {self.p_permutation:.3g}"
        if self.p_surrogates is None:
            return perm
        return (
            f"{perm}, {self.n_surrogates} phase-randomised surrogates of the whole record "
            f"p = {self.p_surrogates:.3g}"
        )

    def mean_drift(self) -> tuple[float, float] | None:
        """(R^2, change) of a straight line through the segment means against time, the
        change from the first segment to the last in standard deviations within a
        segment, when the line explains at least MEAN_DRIFT_R2 of the means' scatter and
        changes by at least MEAN_DRIFT_CHANGE of them; else None (a variance jump, a
        modulation, a parameter drift that leaves the mean alone)."""
        if self.p_value is None or self.n_segments < MIN_SEGMENTS:
            return None
        t = self.bounds.mean(axis=1)
        m = self.segment_mean
        spread = float(np.sqrt(np.mean(self.segment_std**2)))
        if np.ptp(m) == 0.0 or spread == 0.0:
            return None
        slope, offset = np.polyfit(t, m, 1)
        r2 = 1.0 - float(np.sum((m - (slope * t + offset)) ** 2) / np.sum((m - m.mean()) ** 2))
        change = float(slope * (t[-1] - t[0]) / spread)
        if r2 < MEAN_DRIFT_R2 or abs(change) < MEAN_DRIFT_CHANGE:
            return None
        return r2, change

    def describe(self, unit: str = "") -> str:
        """One sentence with the numbers: the warning of a flagged record; with a hint to
        detrend when the segment means follow a straight line (:meth:`mean_drift`)."""
        if self.p_value is None:
            return f"stationarity not tested: {self.reason}"
        k, s = self.split, self.n_segments
        first, second = self.groups()
        u = f" {unit}" if unit else ""
        verdict = "non-stationary" if self.flagged else "stationary"
        ratio = (
            f" ({self.between / self.within:.3g}x the within-group value)"
            if self.within is not None and self.within > 0
            else ""
        )
        return (
            f"the record is {verdict} (p = {self.p_value:.3g} that the segments' time order "
            f"is irrelevant, {s} segments, {self.null_text()}): segments 1-{k} (samples "
            f"{self.bounds[0, 0]}-{self.bounds[k - 1, 1]}) and {k + 1}-{s} (samples "
            f"{self.bounds[k, 0]}-{self.bounds[-1, 1]}) differ most: mean {first[0]:.4g} "
            f"vs {second[0]:.4g}{u}, standard deviation {first[1]:.4g} vs {second[1]:.4g}"
            f"{u}; predicting one group from the other raises the prediction error by "
            f"{self.between:.3g} standard deviations{ratio}{self._drift_hint()}"
        )

    def _drift_hint(self) -> str:
        drift = self.mean_drift() if self.flagged else None
        if drift is None:
            return ""
        r2, change = drift
        return (
            f"; the segment means follow a straight line (R^2 = {r2:.2f}, a change of "
            f"{change:+.2g} standard deviations over the record): if the drift is the "
            "instrument's, not the dynamics', pass --detrend to remove it"
        )


def segment_bounds(n_vectors: int, n_segments: int, gap: int) -> np.ndarray:
    """(S, 2) half-open ranges of delay-vector indices of S equal segments of
    ``n_vectors`` vectors, each shortened by ``gap`` vectors at its end."""
    edges = np.linspace(0, n_vectors, n_segments + 1).astype(np.int64)
    return np.stack([edges[:-1], edges[1:] - gap], axis=1)


def _default_segments(n_vectors: int, delay: int, gap: int) -> int:
    length = max(SEGMENT_SAMPLES, SEGMENT_DELAYS * delay) + gap
    return int(min(MAX_SEGMENTS, n_vectors // length))


def stationarity_test(
    x: np.ndarray,
    dimension: int = 3,
    delay: int = 1,
    *,
    n_segments: int | None = None,
    theiler: int | None = None,
    neighbours: int = 5,
    alpha: float = 0.05,
    n_permutations: int = 999,
    max_vectors: int = 256,
    max_points: int = 4096,
    n_surrogates: int | None = None,
    seed: int | None = 0,
) -> StationarityTest:
    """Test whether the segments of ``x`` share one dynamics (module docstring).

    ``dimension``, ``delay``: the embedding of the cross-predictions (the pipeline's
    delay; the horizon is one delay). ``n_segments``: default as many as fit with at least
    max(100, 80 delays) samples each, between 4 and 16. ``theiler``: the window left out
    of a segment's self-prediction and, with the embedding span, the gap between segments
    (default 2 delays). ``neighbours``: of the locally constant predictor. ``alpha``:
    level of the test. ``max_vectors``/``max_points``: prediction points / database
    vectors per segment (random subsamples above). ``n_surrogates``: the most
    phase-randomised surrogates drawn when the permutation test rejects (0: the
    permutation test alone); the smallest p-value is then 1 / (n_surrogates + 1), and the
    default, round(1 / alpha) - 1 (19 at 5 %, Theiler et al. 1992), makes it ``alpha``.
    """
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"a stationarity test needs a one-dimensional series, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InputError("the series contains NaN or infinite values; remove or interpolate them")
    if not 0 < alpha < 1:
        raise InputError(f"alpha must lie in (0, 1), got {alpha!r}")
    delay, dimension, k = int(delay), int(dimension), int(neighbours)
    theiler = 2 * delay if theiler is None else int(theiler)
    if theiler < 0 or k < 1:
        raise InputError(f"need theiler >= 0 and neighbours >= 1, got {theiler}, {k}")
    options = dict(
        n_segments=n_segments, neighbours=k, alpha=alpha, n_permutations=n_permutations,
        max_vectors=max_vectors, max_points=max_points, n_surrogates=n_surrogates, seed=seed,
    )  # fmt: skip
    # an oversampled long record: every q-th sample (see STRIDED_SAMPLES); a long one: its
    # first fast_length samples (FAST_FFT_SAMPLES). The segments' bounds are given back in
    # samples of the record.
    q = max(1, min(x.size // STRIDED_SAMPLES, delay // STRIDED_DELAY))
    y = x[::q]
    if y.size > FAST_FFT_SAMPLES:
        y = y[: fast_length(y.size)]
    if y.size == x.size:
        return _stationarity_test(x, dimension, delay, theiler, **options)
    test = _stationarity_test(
        np.ascontiguousarray(y), dimension, max(1, round(delay / q)), -(-theiler // q),
        **options,
    )  # fmt: skip
    bounds = test.bounds.copy()
    if bounds.size:
        bounds[:, 0] *= q
        bounds[:, 1] = (bounds[:, 1] - 1) * q + 1
    parameters = {
        **test.parameters, "stride": q, "delay_samples": delay, "samples_tested": y.size * q,
    }  # fmt: skip
    return replace(test, bounds=bounds, parameters=parameters)


def _stationarity_test(
    x, dimension, delay, theiler, *, n_segments, neighbours, alpha, n_permutations,
    max_vectors, max_points, n_surrogates, seed,
) -> StationarityTest:  # fmt: skip
    """:func:`stationarity_test` on ``x`` as given (checked arguments; theiler set)."""
    k = neighbours
    gap = (dimension - 1) * delay + theiler
    n_vec = x.size - dimension * delay  # delay vectors with a future one delay on
    s = _default_segments(n_vec, delay, gap) if n_segments is None else int(n_segments)
    params = {"dimension": dimension, "delay": delay, "theiler": theiler, "gap": gap}
    shortest = 2 * theiler + k + 2  # a self-prediction needs k neighbours outside the window
    if s < MIN_SEGMENTS or n_vec // max(s, 1) - gap < shortest:
        length = max(SEGMENT_SAMPLES, SEGMENT_DELAYS * delay, shortest) + gap
        reason = (
            f"{x.size} samples are too few for {MIN_SEGMENTS} or more segments of "
            f"sufficient length (about {MIN_SEGMENTS * length + dimension * delay} needed)"
        )
        if n_segments is not None:
            raise InputError(f"stationarity test: {reason}")
        return _untested(reason, alpha, params)
    rng = np.random.default_rng(seed)
    bounds = segment_bounds(n_vec, s, gap)
    sample_bounds = np.stack([bounds[:, 0], bounds[:, 1] + dimension * delay], axis=1)
    seg_mean = np.array([x[a:b].mean() for a, b in sample_bounds])
    seg_std = np.array([x[a:b].std() for a, b in sample_bounds])
    database, queries = [], []  # record indices; queries are positions in the database
    for a, b in bounds:
        length = int(b - a)
        if length <= max_points:
            base = np.arange(a, b)
        else:
            base = a + np.sort(rng.choice(length, size=int(max_points), replace=False))
        database.append(base)
        queries.append(np.sort(rng.choice(base.size, min(base.size, max_vectors), False)))
    layout = (dimension, delay, theiler, k, sample_bounds, database, queries)
    gamma = _cross_prediction(x, *layout)
    diag = np.diag(gamma)
    dissimilarity = _excess(gamma)
    statistic, p_permutation = _mantel(dissimilarity, n_permutations, rng)
    if n_surrogates is None:
        n_surrogates = max(1, round(1 / alpha) - 1)
    p_surrogates, used = None, 0
    if p_permutation <= alpha and n_surrogates > 0:
        p_surrogates, used = _surrogate_p(x, layout, statistic, n_surrogates, alpha, rng)
    p_value = p_permutation if p_surrogates is None else max(p_permutation, p_surrogates)
    split, between, within = _best_split(dissimilarity)
    params["vectors_per_segment"] = int(min(q.size for q in queries))
    params["neighbours"] = k
    return StationarityTest(
        n_segments=s,
        bounds=sample_bounds,
        dissimilarity=dissimilarity,
        self_prediction=diag.copy(),
        statistic=statistic,
        p_value=p_value,
        alpha=float(alpha),
        stationary=bool(p_value > alpha),
        split=split,
        between=between,
        within=within,
        segment_mean=seg_mean,
        segment_std=seg_std,
        segment_distance=dissimilarity.sum(axis=1) / (s - 1),
        n_permutations=int(n_permutations),
        parameters=params,
        p_permutation=p_permutation,
        p_surrogates=p_surrogates,
        n_surrogates=used,
    )


def _cross_prediction(x, dimension, delay, theiler, k, sample_bounds, database, queries):
    """gamma_ij (S, S): the locally constant predictor's error for segment j's futures
    from segment i's database vectors, in standard deviations of the segments pooled."""
    vectors = delay_embed(x, dimension, delay)[:-delay]  # vectors with a future one delay on
    future = x[dimension * delay :]
    seg_mean = np.array([x[a:b].mean() for a, b in sample_bounds])
    seg_var = np.array([x[a:b].var() for a, b in sample_bounds])
    # standardise only what is used (no full-length copy of a long record)
    centre = float(seg_mean.mean())
    spread = float(np.sqrt(np.mean(seg_var + (seg_mean - centre) ** 2))) or 1.0
    s = len(database)
    targets = [database[j][q] for j, q in enumerate(queries)]  # record indices predicted
    every = np.concatenate(targets)
    owner = np.repeat(np.arange(s), [t.size for t in targets])
    query_points = (vectors[every] - centre) / spread
    gamma = np.empty((s, s))
    for i, base in enumerate(database):
        points = (vectors[base] - centre) / spread
        tree = neighbour_tree(points)
        # all other segments' points in one search; segment i's own with its window
        found = nearest_in(points, query_points, k, tree=tree)
        own = nearest_neighbours(
            points, k, theiler=theiler, queries=queries[i], tree=tree, times=base
        )
        indices = found.indices
        indices[owner == i] = own.indices
        ok = indices >= 0
        futures = np.where(ok, future[base[np.maximum(indices, 0)]], 0.0)
        prediction = futures.sum(axis=1) / np.maximum(ok.sum(axis=1), 1)
        squared = ((future[every] - prediction) / spread) ** 2
        gamma[i] = np.sqrt(np.bincount(owner, squared, s) / np.bincount(owner, minlength=s))
    return gamma


def _excess(gamma: np.ndarray) -> np.ndarray:
    """D_ij = gamma_ij + gamma_ji - gamma_ii - gamma_jj, zero diagonal."""
    diag = np.diag(gamma)
    dissimilarity = gamma + gamma.T - diag[:, None] - diag[None, :]
    np.fill_diagonal(dissimilarity, 0.0)
    return dissimilarity


def _surrogate_p(x, layout, observed, n_surrogates, alpha, rng) -> tuple[float, int]:
    """Rank p-value of the Mantel statistic among those of phase-randomised surrogates of
    the whole record, with the segments, subsamples and predictor of the data; sampled
    sequentially (Besag & Clifford, Biometrika 78, 301 (1991)): once h surrogates reach
    the observed value, where h - 1 = the most exceedances that still reject at ``alpha``
    + 1, the record cannot be flagged and p = h / (surrogates drawn). Returns (p, drawn)."""
    n = int(n_surrogates)
    h = max(1, int(np.floor(alpha * (n + 1) + 1e-9)))  # flagged iff fewer than h reach it
    values = np.sort(x)
    exceed = 0
    for drawn in range(1, n + 1):
        z = np.empty_like(x)
        z[np.argsort(phase_randomised(x, rng))] = values  # the data's values, by rank
        if _mantel_statistic(_excess(_cross_prediction(z, *layout))) >= observed - 1e-12:
            exceed += 1
            if exceed >= h and drawn < n:
                return exceed / drawn, drawn
    return (1 + exceed) / (1 + n), n


def _untested(reason, alpha, params) -> StationarityTest:
    empty = np.empty(0)
    return StationarityTest(
        n_segments=0, bounds=np.empty((0, 2), dtype=np.int64), dissimilarity=np.empty((0, 0)),
        self_prediction=empty, statistic=None, p_value=None, alpha=float(alpha),
        stationary=None, split=None, between=None, within=None, segment_mean=empty,
        segment_std=empty, segment_distance=empty, n_permutations=0, parameters=params,
        reason=reason,
    )  # fmt: skip


def _mantel(dissimilarity: np.ndarray, n_permutations: int, rng) -> tuple[float, float]:
    """Mantel correlation of D_ij (i < j) with |i - j| and its one-sided permutation
    p-value (1 + #{orderings at least as correlated}) / (1 + n_permutations)."""
    s = dissimilarity.shape[0]
    i, j = np.triu_indices(s, 1)
    d = dissimilarity[i, j] - dissimilarity[i, j].mean()  # (also in _mantel_statistic)
    lag = np.abs(i - j).astype(np.float64)
    lag_c = lag - lag.mean()  # every ordering has the same multiset of lags
    norm = np.sqrt(np.sum(d * d) * np.sum(lag_c * lag_c))
    if norm == 0.0:
        return 0.0, 1.0
    observed = float(d @ lag_c / norm)
    order = np.argsort(rng.random((int(n_permutations), s)), axis=1)
    lags = np.abs(order[:, i] - order[:, j]) - lag.mean()
    null = lags @ d / norm
    exceed = int(np.count_nonzero(null >= observed - 1e-12))
    return observed, (1 + exceed) / (1 + int(n_permutations))


def _mantel_statistic(dissimilarity: np.ndarray) -> float:
    """Mantel correlation of D_ij (i < j) with |i - j| (0 when D is constant)."""
    i, j = np.triu_indices(dissimilarity.shape[0], 1)
    d = dissimilarity[i, j] - dissimilarity[i, j].mean()
    lag = np.abs(i - j).astype(np.float64)
    lag -= lag.mean()
    norm = np.sqrt(np.sum(d * d) * np.sum(lag * lag))
    return float(d @ lag / norm) if norm > 0 else 0.0


def _best_split(dissimilarity: np.ndarray) -> tuple[int, float, float]:
    """The k maximising (k (S-k) / S) (mean between - mean within) of the groups [0, k)
    and [k, S) (the energy statistic of a change point), with its two means."""
    s = dissimilarity.shape[0]
    best = (-np.inf, 1, 0.0, 0.0)
    for k in range(1, s):
        between = float(dissimilarity[:k, k:].mean())
        within_sum = dissimilarity[:k, :k].sum() / 2 + dissimilarity[k:, k:].sum() / 2
        within_n = k * (k - 1) / 2 + (s - k) * (s - k - 1) / 2
        within = float(within_sum / within_n) if within_n else 0.0
        score = k * (s - k) / s * (between - within)
        if score > best[0]:
            best = (score, k, between, within)
    return best[1], best[2], best[3]
