"""The surrogate test of the pipeline: cost before/after, and its reliability.

    python benchmarks/bench_surrogates.py           # ~2-4 CPU min on this machine
    python benchmarks/bench_surrogates.py --quick   # 5 seeds instead of 20

Timing: the test as the pipeline runs it on a Hénon x record of 5*10^4 samples (the first
``surrogate_max_samples`` = 32768, cut by ``match_ends`` to 28800), 19 IAAFT surrogates and
the prediction-error statistic at m = 3, delay 1. "before" is the algorithm the pipeline
used up to this benchmark, copied below (:func:`baseline_test`): one surrogate at a time,
iterated to the fixed point of its ranks with ``np.argsort``, and a ``cKDTree`` neighbour
search of its own; "after" is :func:`chaosmeas.analysis.surrogates.surrogate_test`. CPU
seconds (``time.process_time``) of the best of 3 repeats, numba kernels warmed up first.

Reliability: the rejection rate of the linear-Gaussian null over 20 seeds for chaos
(Hénon x, Lorenz x: should be rejected every time) and for series that satisfy the null
(AR(1) phi = 0.95, white noise, and the static monotone transform a + 0.3 a^3 of an AR(1):
should be rejected at no more than the nominal 5 %, i.e. at most 3 of 20 with 98 %
confidence, binomial), for both the baseline and the new test, N = 4096.

The table goes to stdout and to benchmarks/results/bench_surrogates.txt.
"""

from __future__ import annotations

import argparse
import math
import time
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from chaosmeas.analysis import surrogates as su
from chaosmeas.analysis.embedding import delay_embed
from chaosmeas.datasets import reference_systems as rs

RESULTS = Path(__file__).resolve().parent / "results" / "bench_surrogates.txt"
PIPELINE_SAMPLES = 32768  # AnalysisConfig.surrogate_max_samples
N_SURROGATES = 19
ALPHA = 0.05


# ---------------------------------------------------------------------------------------
# the baseline: the test as it was (commit 3b223ae), kept here for the comparison only


def baseline_iaaft(x, rng, max_iter=1000, tol=1e-2):
    n = x.size
    sorted_values = np.sort(x)
    target_amplitude = np.abs(np.fft.rfft(x))
    target_power = np.sum(target_amplitude**2) or 1.0
    surrogate = rng.permutation(x)
    order = np.argsort(surrogate, kind="stable")
    previous_mismatch = np.inf
    for _ in range(int(max_iter)):
        spectrum = np.fft.rfft(surrogate)
        modulus = np.abs(spectrum)
        mismatch = np.sum((modulus - target_amplitude) ** 2) / target_power
        if mismatch > (1.0 - tol) * previous_mismatch:
            break
        previous_mismatch = mismatch
        phase = np.where(modulus > 0, spectrum / np.where(modulus > 0, modulus, 1.0), 1.0)
        candidate = np.fft.irfft(target_amplitude * phase, n)
        new_order = np.argsort(candidate, kind="stable")
        surrogate = np.empty(n)
        surrogate[new_order] = sorted_values
        if np.array_equal(new_order, order):
            break
        order = new_order
    return surrogate


def baseline_prediction_error(x, dimension, delay, neighbours=5, n_reference=500, seed=0):
    horizon = theiler = delay
    vectors = delay_embed(x, dimension, delay)
    n_vec = vectors.shape[0] - horizon
    future = x[(dimension - 1) * delay + horizon :][:n_vec]
    points = np.ascontiguousarray(vectors[:n_vec])
    tree = cKDTree(points)
    rng = np.random.default_rng(seed)
    reference = np.sort(rng.choice(n_vec, size=n_reference, replace=False))
    k = min(neighbours + 2 * theiler + 1, n_vec)
    _, idx = tree.query(points[reference], k=k, p=np.inf)
    valid = np.abs(idx - reference[:, None]) > theiler
    keep = valid & (np.cumsum(valid, axis=1) <= neighbours)
    counts = keep.sum(axis=1)
    prediction = np.where(keep, future[idx], 0.0).sum(axis=1) / np.maximum(counts, 1)
    error = future[reference] - prediction
    return float(np.sqrt(np.mean(error[counts > 0] ** 2)) / x.std())


def baseline_test(x, seed, delay, dimension):
    """(rejected, data value, surrogate values) of the baseline rank test."""
    x = x[su.match_ends(x)]
    rng = np.random.default_rng(seed)
    value = baseline_prediction_error(x, dimension, delay, seed=seed)
    values = np.array(
        [
            baseline_prediction_error(baseline_iaaft(x, rng), dimension, delay, seed=seed)
            for _ in range(N_SURROGATES)
        ]
    )
    rank = 1 + int(np.count_nonzero(values <= value))
    return rank / (N_SURROGATES + 1) <= ALPHA + 1e-12, value, values


def new_test(x, seed, delay, dimension):
    r = su.surrogate_test(x, n_surrogates=N_SURROGATES, seed=seed, delay=delay, dimension=dimension)
    return r.rejected, r.value, r.surrogate_values


# ---------------------------------------------------------------------------------------
# cases


def case(name: str, n: int, seed: int) -> tuple[np.ndarray, int]:
    """(series, delay) of a named case; the delay is the one the pipeline would choose
    (first zero of the autocorrelation or minimum of the mutual information, rounded)."""
    if name == "henon":
        return rs.henon(n, seed=seed)[:, 0], 1
    if name == "lorenz":
        return rs.lorenz(n, seed=seed)[:, 0], 16
    if name == "ar1":
        return rs.ar1(n, 0.95, seed=seed), 10
    if name == "white":
        return rs.white_noise(n, seed=seed), 1
    if name == "ar1_cubed":
        a = rs.ar1(n, 0.95, seed=seed) * math.sqrt(1 - 0.95**2)
        return a + 0.3 * a**3, 10
    raise ValueError(name)


EXPECTED = {"henon": True, "lorenz": True, "ar1": False, "white": False, "ar1_cubed": False}


def best_cpu(func, repeats=3) -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        func()
        best = min(best, time.process_time() - start)
    return best


def binomial_tail(k: int, n: int, p: float) -> float:
    """P(X >= k) for X ~ Binomial(n, p)."""
    return float(sum(math.comb(n, j) * p**j * (1 - p) ** (n - j) for j in range(k, n + 1)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="5 seeds instead of 20")
    parser.add_argument("--n", type=int, default=4096, help="record length of the rate table")
    args = parser.parse_args()
    seeds = range(5 if args.quick else 20)
    lines = []

    def out(text=""):
        print(text, flush=True)
        lines.append(text)

    henon = rs.henon(50000)[:, 0][:PIPELINE_SAMPLES]
    new_test(henon[:2000], 0, 1, 3)  # warm the numba kernels
    used = henon[su.match_ends(henon)].size
    before = best_cpu(lambda: baseline_test(henon, 0, 1, 3))
    after = best_cpu(lambda: new_test(henon, 0, 1, 3))
    b, a = baseline_test(henon, 0, 1, 3), new_test(henon, 0, 1, 3)
    out(f"surrogate test as the pipeline runs it: Hénon x N = 50000 -> {used} samples used,")
    out(f"{N_SURROGATES} IAAFT surrogates, prediction error m = 3, delay 1 (CPU s, best of 3)")
    out(f"  before {before:6.3f} s   data {b[1]:.4f}, surrogates min {b[2].min():.4f}")
    out(f"  after  {after:6.3f} s   data {a[1]:.4f}, surrogates min {a[2].min():.4f}")
    out(f"  speed-up {before / after:.1f}x")
    out()
    out(f"rejections of the linear-Gaussian null at {ALPHA:.0%}, N = {args.n}, {len(seeds)} seeds")
    out(
        f"{'case':10} {'expect':>7} {'before':>7} {'after':>6} {'P(>=k|5%) after':>16} "
        f"{'cpu before':>11} {'cpu after':>10}"
    )
    for name, expected in EXPECTED.items():
        counts, cpu = {}, {}
        for label, test in (("before", baseline_test), ("after", new_test)):
            start = time.process_time()
            rejected = 0
            for s in seeds:
                x, delay = case(name, args.n, 100 + s)
                rejected += bool(test(x, s, delay, 3)[0])
            counts[label] = rejected
            cpu[label] = (time.process_time() - start) / len(seeds)
        tail = binomial_tail(counts["after"], len(seeds), ALPHA) if not expected else math.nan
        out(
            f"{name:10} {'reject' if expected else 'keep':>7} {counts['before']:>4}/{len(seeds)} "
            f"{counts['after']:>3}/{len(seeds)} {tail:>16.3f} {cpu['before']:>10.3f}s "
            f"{cpu['after']:>9.3f}s"
        )
    RESULTS.parent.mkdir(exist_ok=True)
    RESULTS.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
