"""The stationarity test's cost and its flags on the labelled set, with and without the
surrogate null (issue 12, item 5).

    python benchmarks/bench_stationarity.py

For each record, :func:`chaosmeas.analysis.stationarity.stationarity_test` as the pipeline
calls it (m = 3, the estimated delay, Theiler window 2 delays), "permutation" with
``n_surrogates=0`` (the permutation null alone, the test before the surrogate null) and
"both" with the default (19 phase-randomised surrogates at most, drawn only when the
permutation test rejects): CPU seconds, p-value, surrogates drawn. Records at N = 2*10^4
and 10^6: Hénon x, Rössler x (dt = 0.2), a phase-randomised copy of it (stationary
narrow-band noise), AR(1) phi = 0.9 plus a drift of 2 sd (non-stationary). Then every file
of data_synthetic/: how many each version flags. Writes
benchmarks/results/bench_stationarity.txt. About 1.5 CPU-minutes.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from chaosmeas.analysis.correlation import default_theiler
from chaosmeas.analysis.delay import estimate_delay
from chaosmeas.analysis.kind import detect_kind
from chaosmeas.analysis.stationarity import stationarity_test
from chaosmeas.analysis.surrogates import phase_randomised
from chaosmeas.datasets import reference_systems as rs
from chaosmeas.datasets import synth
from chaosmeas.io import read_series

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "bench_stationarity.txt"


def records(n: int):
    yield "Henon x", rs.henon(n, seed=1)[:, 0], 1
    r = rs.rossler(n, dt=0.2, seed=1)[:, 0]
    yield "Rossler x", r, None
    yield "Rossler x, phase-randomised", phase_randomised(r, 7), None
    a = rs.ar1(n, 0.9, seed=1)
    yield "AR(1) + drift of 2 sd", a + np.linspace(0, 2 * a.std(), n), 5


def timed(x, delay, n_surrogates):
    start = time.process_time()
    result = stationarity_test(
        x, 3, delay, theiler=default_theiler(delay), seed=0, n_surrogates=n_surrogates
    )
    return time.process_time() - start, result


def main() -> None:
    lines = [
        "stationarity_test: CPU s, p-value (surrogates drawn); permutation null alone vs both",
        f"{'N':>8} {'record':30} {'delay':>5} {'S':>3} {'perm CPU':>9} {'p':>6} "
        f"{'both CPU':>9} {'p':>6} {'drawn':>5} flagged",
    ]
    for n in (20000, 1000000):
        for name, x, delay in records(n):
            delay = int(estimate_delay(x).samples) if delay is None else delay
            t0, before = timed(x, delay, 0)
            t1, after = timed(x, delay, None)
            lines.append(
                f"{n:>8} {name:30} {delay:>5} {after.n_segments:>3} {t0:>9.2f} "
                f"{before.p_value:>6.3f} {t1:>9.2f} {after.p_value:>6.3f} "
                f"{after.n_surrogates:>5} {after.flagged}"
            )
            print(lines[-1], flush=True)
    data = ROOT / "data_synthetic"
    flagged = {0: [], None: []}
    cpu = {0: 0.0, None: 0.0}
    rows = synth.read_manifest(data / "manifest.csv")
    for row in rows:
        series = read_series(str(data / row["file"]))
        x = np.asarray(series.values, dtype=np.float64)
        kind = detect_kind(x, None)
        delay = int(estimate_delay(x, user_delay=1 if kind.kind == "map" else None).samples)
        for ns in flagged:
            t, result = timed(x, delay, ns)
            cpu[ns] += t
            if result.flagged:
                flagged[ns].append(row["file"])
    for ns, label in ((0, "permutation null alone"), (None, "both nulls")):
        lines.append(
            f"data_synthetic/, {label}: {len(flagged[ns])} of {len(rows)} files flagged, "
            f"{cpu[ns]:.1f} CPU s: {' '.join(flagged[ns])}"
        )
        print(lines[-1], flush=True)
    RESULTS.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
