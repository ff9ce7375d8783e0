"""Surrogate data and the test of the linear-Gaussian null hypothesis.

A plateau of the local slopes is not proof of low-dimensional determinism: linearly
correlated noise (AR processes, 1/f noise, a phase-randomised copy of a chaotic signal)
can fake one. Surrogates that share the linear properties of the data but are otherwise
random (Theiler et al. 1992) turn "looks deterministic" into a test.

- :func:`phase_randomised`: the Fourier-transform surrogate (Theiler et al. 1992): same
  periodogram, phases uniformly random; a realisation of a stationary linear Gaussian
  process.
- :func:`iaaft`: the iterative amplitude-adjusted Fourier transform surrogate (Schreiber &
  Schmitz 1996): exactly the same values as the data (the same amplitude distribution)
  and, after iteration, nearly the same periodogram. Null hypothesis: a linear Gaussian
  process observed through a static, monotonic, possibly nonlinear measurement function.
- :func:`surrogate_test`: a rank test of a discriminating statistic at a nominal level.

The discriminating statistic
----------------------------
The default is the error of a locally constant ("zeroth-order", "method of analogues")
predictor in the delay-embedding space (Lorenz 1969; Sugihara & May 1990), in the form
Schreiber & Schmitz (1997, Phys. Rev. E 55, 5443) found to be among the most powerful
for this null. Why this one: deterministic dynamics means that nearby states have nearby
futures, so predicting x_{i+h} from the futures of the nearest delay vectors works far
better for a chaotic series than for a linear stochastic series with the same spectrum
and values, for which the future is partly fresh innovation. The statistic is small for
determinism, so the test is one-sided ("less"). It is a nonlinear functional — linear
correlations, which the surrogates preserve, cannot make it differ — and, unlike the
cheaper time-reversal asymmetry, it does not miss time-symmetric deterministic dynamics.
Time-reversal asymmetry (a two-sided statistic) is offered as an alternative.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from chaosmeas.analysis.embedding import delay_embed
from chaosmeas.analysis.neighbours import nearest_neighbours
from chaosmeas.errors import InputError

__all__ = [
    "IAAFT_TARGET",
    "SurrogateTest",
    "argsort_rows",
    "iaaft",
    "iaaft_surrogates",
    "match_ends",
    "phase_randomised",
    "prediction_error",
    "surrogate_test",
    "time_reversal_asymmetry",
]


def _as_series(x: np.ndarray, minimum: int = 8) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1:
        raise InputError(f"surrogates need a one-dimensional series, got shape {x.shape}")
    if x.size < minimum:
        raise InputError(f"surrogates need at least {minimum} samples, got {x.size}")
    if not np.all(np.isfinite(x)):
        raise InputError("the series contains NaN or infinite values; remove or interpolate them")
    return x


# ---------------------------------------------------------------------------------------
# surrogate generators


def phase_randomised(x: np.ndarray, rng: np.random.Generator | int | None = None) -> np.ndarray:
    """Fourier-transform surrogate (Theiler et al. 1992): |FFT| of x kept, phases uniform.

    The mean (zero frequency) and, for even length, the Nyquist coefficient stay real so the
    result is a real series with exactly the periodogram of x.
    """
    x = _as_series(x)
    rng = np.random.default_rng(rng)
    spectrum = np.fft.rfft(x)
    phases = rng.uniform(0.0, 2.0 * np.pi, spectrum.size)
    phases[0] = 0.0
    if x.size % 2 == 0:
        phases[-1] = 0.0
    return np.fft.irfft(np.abs(spectrum) * np.exp(1j * phases), x.size)


def iaaft(
    x: np.ndarray,
    rng: np.random.Generator | int | None = None,
    max_iter: int = 1000,
    tol: float = 1e-2,
    *,
    target: float = 0.0,
) -> np.ndarray:
    """Iterative amplitude-adjusted Fourier transform surrogate (Schreiber & Schmitz 1996):
    one row of :func:`iaaft_surrogates`."""
    return iaaft_surrogates(x, 1, rng, max_iter=max_iter, tol=tol, target=target)[0]


def iaaft_surrogates(
    x: np.ndarray,
    n_surrogates: int,
    rng: np.random.Generator | int | None = None,
    *,
    max_iter: int = 1000,
    tol: float = 1e-2,
    target: float = 0.0,
) -> np.ndarray:
    """``n_surrogates`` IAAFT surrogates of x (Schreiber & Schmitz 1996), shape (n_surrogates, n).

    Starting from a random shuffle, alternately impose the Fourier amplitudes of x and then
    its exact values by rank ordering. The paper iterates to a fixed point of the ranks;
    on smooth signals the last hundreds of sweeps only swap ranks of nearly equal values
    while the spectrum no longer improves (measured on Lorenz x, N = 17280: relative
    squared amplitude mismatch 1e-6 after 40 sweeps, 6e-7 after 320). So a surrogate stops
    at a fixed point, when the mismatch sum(|S| - |X|)^2 / sum |X|^2 falls to ``target``
    or improves by less than the fraction ``tol`` in one sweep, or after ``max_iter``
    sweeps. It always ends on the rank-ordering step: the surrogate is an exact permutation
    of x. That last step costs a little spectral accuracy: the periodogram mismatch
    sum|P_s - P_x| / sum P_x is ~1e-3 for Lorenz x, Hénon x or a cubed AR(1), but 6 % for
    the extremely skewed exp(AR(1)) (skewness 31), where no permutation can carry the
    spectrum exactly.

    All surrogates iterate together: one real FFT (``rfft``/``irfft``) and one sort per
    sweep over a 2-D array, the target amplitudes and sorted values computed once, and a
    surrogate leaves the batch as soon as it has converged.
    """
    x = _as_series(x)
    rng = np.random.default_rng(rng)
    n = x.size
    sorted_values = np.sort(x)
    target_amplitude = np.abs(np.fft.rfft(x))
    target_power = np.sum(target_amplitude**2) or 1.0
    surrogates = np.stack([rng.permutation(x) for _ in range(int(n_surrogates))])
    index_bits = _index_bits(n)
    order = argsort_rows(surrogates)
    previous_mismatch = np.full(surrogates.shape[0], np.inf)
    active = np.arange(surrogates.shape[0])
    for _ in range(int(max_iter)):
        spectrum = np.fft.rfft(surrogates[active], axis=1)
        modulus = np.abs(spectrum)
        mismatch = np.sum((modulus - target_amplitude) ** 2, axis=1) / target_power
        going = (mismatch > target) & (mismatch <= (1.0 - tol) * previous_mismatch[active])
        if not going.all():
            active, spectrum, modulus = active[going], spectrum[going], modulus[going]
            if not active.size:
                break
        previous_mismatch[active] = mismatch[going]
        # impose the amplitudes, keep the phases (an exact zero has no phase: take 0)
        zero = modulus == 0
        spectrum[zero] = 1.0
        modulus[zero] = 1.0
        spectrum *= target_amplitude / modulus
        keys = _packed_keys(np.fft.irfft(spectrum, n, axis=1), index_bits)
        keys.sort(axis=1)
        moved = _rank_order(surrogates, order, active, keys, index_bits, sorted_values)
        active = active[moved]
        if not active.size:
            break
    return surrogates


def argsort_rows(values: np.ndarray) -> np.ndarray:
    """``np.argsort(values, axis=1, kind="stable")`` of a 2-D float array, by sorting packed
    integer keys instead (:func:`_packed_keys`): an integer sort is 2-3x faster than an
    argsort, which is most of an IAAFT sweep."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    index_bits = _index_bits(values.shape[1])
    keys = _packed_keys(values, index_bits)
    keys.sort(axis=1)
    return keys & np.int64((1 << index_bits) - 1)


def _index_bits(n: int) -> int:
    bits = max(1, int(n - 1).bit_length())
    if bits > 40:
        raise InputError(f"a series of {n} samples is too long for a surrogate; cut it")
    return bits


@njit(cache=True)
def _packed_keys(values, index_bits):
    """Sort keys of each row: the value's order-preserving integer image (IEEE order =
    signed-integer order once the magnitude bits of negatives are flipped) with its low
    ``index_bits`` bits replaced by the column index. Values closer than 2^-(52 - b)
    relative (7e-12 at 32768 columns) count as ties and keep their column order, as in a
    stable argsort."""
    keys = np.empty(values.shape, dtype=np.int64)
    magnitude = np.int64(0x7FFFFFFFFFFFFFFF)
    for r in range(values.shape[0]):
        bits = (values[r] + 0.0).view(np.int64)  # + 0.0: -0.0 -> 0.0
        for j in range(values.shape[1]):
            b = bits[j]
            key = b ^ ((b >> 63) & magnitude)
            keys[r, j] = ((key >> index_bits) << index_bits) | j
    return keys


@njit(cache=True)
def _rank_order(surrogates, order, active, sorted_keys, index_bits, sorted_values):
    """Give the rows ``active`` of ``surrogates`` the data's values in the ranks of the
    sorted keys (:func:`_packed_keys`), remember those ranks in ``order``, and return
    True where a row's ranks moved."""
    mask = np.int64((1 << index_bits) - 1)
    moved = np.zeros(active.size, dtype=np.bool_)
    for a in range(active.size):
        row = active[a]
        for j in range(sorted_keys.shape[1]):
            k = sorted_keys[a, j] & mask
            surrogates[row, k] = sorted_values[j]
            if order[row, j] != k:
                moved[a] = True
                order[row, j] = k
    return moved


def _is_fast_length(n: int) -> bool:
    """True for 5-smooth lengths (2^a 3^b 5^c), where FFTs are fastest."""
    for p in (2, 3, 5):
        while n % p == 0:
            n //= p
    return n == 1


def fast_length(n: int) -> int:
    """The largest 5-smooth length (2^a 3^b 5^c) <= n (n >= 1). A Fourier surrogate of a
    record cut to it costs a fraction of one whose length has a large prime factor, where
    the FFT falls back to Bluestein's algorithm (N = 999983: 1.19 s for an rfft/irfft
    pair, N = 10^6: 0.11 s; 263158 = 2 * 131579: 0.28 s, 262500: 0.021 s)."""
    n = int(n)
    if n < 1:
        raise InputError(f"a length must be >= 1, got {n}")
    best = 1
    p2 = 1
    while p2 <= n:
        p3 = p2
        while p3 <= n:
            p5 = p3
            while p5 <= n:
                best = max(best, p5)
                p5 *= 5
            p3 *= 3
        p2 *= 2
    return best


def match_ends(x: np.ndarray, max_trim: float = 0.1) -> slice:
    """The sub-record ``x[start:stop]`` whose ends join most smoothly when it is wrapped.

    Fourier surrogates treat the record as one period of a periodic signal. A jump between
    the last and the first sample then counts as genuine high-frequency power, which the
    surrogates spread over the whole record as extra roughness: a difference from the data
    that is pure artefact (Schreiber & Schmitz 2000, sec. 4.3). Cutting at most
    ``max_trim`` of the record from each end, choose the ends that minimise the jump in
    value plus the jump in first difference, both relative to the series' spread. Only
    5-smooth lengths are considered, because the IAAFT iteration runs hundreds of FFTs and
    a length with a large prime factor makes each of them several times slower.
    """
    x = _as_series(x)
    n = x.size
    k = min(max(1, int(max_trim * n)), n // 4)
    scale = np.var(x) or 1.0
    dx = np.diff(x)
    dscale = np.var(dx) or 1.0
    best = (np.inf, 0, n)
    for length in range(n - 2 * k + 2, n + 1):
        if not _is_fast_length(length):
            continue
        # start s and last index s + length - 1 must lie in the first / last k samples
        starts = np.arange(max(0, n - k - length + 1), min(k, n - length + 1))
        if starts.size == 0:
            continue
        ends = starts + length - 1
        cost = (x[ends] - x[starts]) ** 2 / scale
        cost += (dx[ends - 1] - dx[starts]) ** 2 / dscale
        i = int(np.argmin(cost))
        if cost[i] < best[0]:
            best = (float(cost[i]), int(starts[i]), int(starts[i] + length))
    return slice(best[1], best[2])


# ---------------------------------------------------------------------------------------
# discriminating statistics


def prediction_error(
    x: np.ndarray,
    dimension: int = 3,
    delay: int = 1,
    horizon: int | None = None,
    *,
    neighbours: int = 5,
    theiler: int | None = None,
    n_reference: int | None = 500,
    seed: int | None = 0,
) -> float:
    """Normalised error of the locally constant predictor (Sugihara & May 1990; Schreiber &
    Schmitz 1997): for delay vectors v_i (max norm), predict x_{i+(m-1)T+h} as the mean of
    that future of the ``neighbours`` nearest v_j with |i - j| > ``theiler``, and return
    sqrt(mean squared error) / std(x).

    A value well below 1 means nearby states have nearby futures. ``horizon`` defaults to
    the delay (one delay ahead is where a smooth flow's linear predictability has decayed
    and deterministic structure still shows); ``theiler`` defaults to the horizon, so
    points of the same stretch of trajectory do not predict each other. The error is
    averaged over ``n_reference`` prediction points drawn with ``seed``; with the same seed
    the original and its surrogates are scored at the same indices.
    """
    x = _as_series(x)
    horizon = int(delay if horizon is None else horizon)
    theiler = int(horizon if theiler is None else theiler)
    if horizon < 1 or neighbours < 1 or theiler < 0:
        raise InputError("prediction horizon and neighbour count must be >= 1, theiler >= 0")
    vectors = delay_embed(x, dimension, delay)
    n_vec = vectors.shape[0] - horizon  # vectors that have a known future
    if n_vec < 2 * theiler + neighbours + 2:
        raise InputError(
            f"series of {x.size} samples is too short for a prediction with m = {dimension}, "
            f"delay {delay}, horizon {horizon}; use a longer record"
        )
    lead = (dimension - 1) * delay + horizon  # index of the predicted sample from v_i
    future = x[lead : lead + n_vec]
    rng = np.random.default_rng(seed)
    if n_reference is None or n_reference >= n_vec:
        reference = np.arange(n_vec)
    else:
        reference = np.sort(rng.choice(n_vec, size=int(n_reference), replace=False))
    found = nearest_neighbours(
        vectors[:n_vec], int(neighbours), theiler=theiler, queries=reference, norm="max"
    )
    counts = found.found
    prediction = np.where(found.indices >= 0, future[found.indices], 0.0).sum(axis=1)
    error = future[reference] - prediction / np.maximum(counts, 1)
    spread = x.std()
    return float(np.sqrt(np.mean(error[counts > 0] ** 2)) / spread) if spread > 0 else 0.0


def time_reversal_asymmetry(x: np.ndarray, delay: int = 1) -> float:
    """Skewness of the increments, <(x_{t+T}-x_t)^3> / <(x_{t+T}-x_t)^2>^{3/2}: zero for
    any time-reversible process, hence for every linear Gaussian one (Theiler et al. 1992).
    Two-sided; blind to deterministic dynamics that happen to be time-symmetric."""
    x = _as_series(x)
    d = x[delay:] - x[:-delay]
    second = np.mean(d * d)
    return float(np.mean(d**3) / second**1.5) if second > 0 else 0.0


# ---------------------------------------------------------------------------------------
# the test


@dataclass(frozen=True)
class SurrogateTest:
    """Result of a rank test of the data's statistic against its surrogates'.

    ``rank`` is the position of the data among all n + 1 values counted from the end the
    alternative points to (1 = most extreme; ties count against rejection). ``p_value`` is
    rank / (n + 1) one-sided and twice that two-sided; ``significance`` = 1 - p_value, the
    level at which the null is rejected; ``rejected`` is p_value <= ``alpha``. With 19
    surrogates one-sided, rejection means the data beat every surrogate: 95 %.
    """

    n: int
    statistic: str
    value: float
    surrogate_values: np.ndarray = field(repr=False)
    rejected: bool
    significance: float
    rank: int
    p_value: float
    alpha: float
    alternative: str
    kind: str
    n_samples_used: int
    parameters: dict = field(default_factory=dict)


# named statistics and the side of the null distribution that determinism points to
_STATISTICS = {"prediction_error": "less", "time_reversal": "two-sided"}

_GENERATORS = {"iaaft": iaaft, "phase_randomised": phase_randomised}

# Amplitude mismatch sum(|S| - |X|)^2 / sum |X|^2 at which the test stops iterating an IAAFT
# surrogate. Iterating on to the fixed point (~1e-8, 40-60 sweeps) changed nothing the test
# sees: the data's prediction error, in standard deviations of its 19 surrogates', for a
# cubed AR(1) (N = 16384, 4 seeds) was -0.49 after 5 sweeps, -0.45 after 10 and 60; for
# AR(1) phi = 0.95 0.53-0.59 throughout. 1e-4 is reached in 2-12 sweeps (AR(1), Lorenz x,
# Hénon x, cubed AR(1)). False-rejection and rejection rates: benchmarks/bench_surrogates.py.
IAAFT_TARGET = 1e-4


def surrogate_test(
    x: np.ndarray,
    statistic: str | Callable[[np.ndarray], float] = "prediction_error",
    n_surrogates: int = 19,
    seed: int | None = 0,
    kind: str = "iaaft",
    *,
    alternative: str | None = None,
    alpha: float = 0.05,
    delay: int = 1,
    dimension: int = 3,
    max_iter: int = 1000,
    iaaft_target: float = IAAFT_TARGET,
    trim_ends: bool = True,
) -> SurrogateTest:
    """Test the linear-Gaussian null hypothesis by a rank test (Theiler et al. 1992;
    Schreiber & Schmitz 2000).

    ``statistic`` is ``"prediction_error"`` (default, one-sided "less"; see the module
    docstring for why), ``"time_reversal"`` (two-sided) or a callable ``f(series) -> float``
    (give ``alternative`` for it: "less", "greater" or "two-sided"). ``delay`` and
    ``dimension`` are the embedding of the named statistics. With ``trim_ends`` the record
    is first cut to the sub-record with smoothly joining ends (:func:`match_ends`).
    ``iaaft_target``: the amplitude mismatch at which an IAAFT surrogate is good enough
    (:func:`iaaft_surrogates`; default :data:`IAAFT_TARGET`).

    A level of 95 % needs n_surrogates >= 19 one-sided and >= 39 two-sided; fewer are
    refused because the test could never reject.
    """
    x = _as_series(x, minimum=16)
    if kind not in _GENERATORS:
        raise InputError(f"unknown surrogate kind {kind!r}; use one of {sorted(_GENERATORS)}")
    if isinstance(statistic, str):
        if statistic not in _STATISTICS:
            raise InputError(
                f"unknown statistic {statistic!r}; use one of {sorted(_STATISTICS)} or a callable"
            )
        name = statistic
        default_alternative = _STATISTICS[statistic]
        if statistic == "prediction_error":
            params = {"dimension": int(dimension), "delay": int(delay)}

            def compute(s):
                return prediction_error(s, dimension, delay, seed=seed)
        else:
            params = {"delay": int(delay)}

            def compute(s):
                return time_reversal_asymmetry(s, delay)
    else:
        default_alternative, compute = None, statistic
        name = getattr(statistic, "__name__", "custom")
        params = {}
    alternative = alternative or default_alternative
    if alternative not in ("less", "greater", "two-sided"):
        raise InputError(
            "alternative must be 'less', 'greater' or 'two-sided' (required for a callable "
            f"statistic), got {alternative!r}"
        )
    sides = 2 if alternative == "two-sided" else 1
    needed = int(np.ceil(sides / alpha)) - 1
    if n_surrogates < needed:
        raise InputError(
            f"{n_surrogates} surrogates cannot reject at alpha = {alpha} {alternative}: "
            f"use at least {needed}"
        )
    if trim_ends:
        x = x[match_ends(x)]
    rng = np.random.default_rng(seed)
    value = float(compute(x))
    if kind == "iaaft":
        series = iaaft_surrogates(x, n_surrogates, rng, max_iter=max_iter, target=iaaft_target)
    else:
        series = [phase_randomised(x, rng) for _ in range(n_surrogates)]
    surrogate_values = np.array([compute(s) for s in series], dtype=np.float64)
    rank_low = 1 + int(np.count_nonzero(surrogate_values <= value))
    rank_high = 1 + int(np.count_nonzero(surrogate_values >= value))
    if alternative == "less":
        rank = rank_low
    elif alternative == "greater":
        rank = rank_high
    else:
        rank = min(rank_low, rank_high)
    p_value = min(1.0, sides * rank / (n_surrogates + 1))
    return SurrogateTest(
        n=int(n_surrogates),
        statistic=name,
        value=value,
        surrogate_values=surrogate_values,
        rejected=bool(p_value <= alpha + 1e-12),
        significance=1.0 - p_value,
        rank=rank,
        p_value=p_value,
        alpha=float(alpha),
        alternative=alternative,
        kind=kind,
        n_samples_used=int(x.size),
        parameters=params,
    )
