"""A long, oversampled vibrometer-like record through the whole ``analyse-file`` (issue 12).

Lorenz x (dt = 0.01 time units) resampled onto a 100 times finer grid by a cubic spline,
written as a 16-bit mono WAV at 48 kHz (90 % of full scale), then analysed by the CLI in a
child process: wall time, CPU time (user + system of the child) and peak RSS of the child.

    python benchmarks/bench_long_record.py --samples 10000000 [--samples 100000000] [--drift 2]

``--drift D`` adds a linear drift of the mean by D standard deviations over the record (a
vibrometer's slow drift), which the stationarity test must flag: the cost of a flagged record.

Results are appended to benchmarks/results/bench_long_record.txt.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "bench_long_record.txt"
RATE = 48_000
OVERSAMPLING = 100


def write_record(path: Path, n: int, drift: float = 0.0) -> None:
    """``n`` int16 samples of an oversampled Lorenz x, plus a linear drift of its mean by
    ``drift`` standard deviations over the record, written in chunks."""
    from scipy.interpolate import CubicSpline
    from scipy.io import wavfile

    from chaosmeas.datasets import reference_systems

    coarse = reference_systems.lorenz(n // OVERSAMPLING + 2, seed=1)[:, 0]
    spline = CubicSpline(np.arange(coarse.size), coarse)
    ramp = drift * float(np.std(coarse))
    scale = 0.9 * 32767 / (np.max(np.abs(coarse)) + abs(ramp))
    out = np.empty(n, dtype=np.int16)
    chunk = 1 << 22
    for start in range(0, n, chunk):
        t = np.arange(start, min(n, start + chunk)) / OVERSAMPLING
        value = spline(t) + ramp * (np.arange(start, start + t.size) / n - 0.5)
        out[start : start + t.size] = np.round(value * scale).astype(np.int16)
    wavfile.write(path, RATE, out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, action="append", default=None)
    parser.add_argument("--drift", type=float, default=0.0, help="mean drift, in sd")
    args = parser.parse_args()
    sizes = args.samples or [10_000_000]
    lines = []
    with tempfile.TemporaryDirectory() as tmp:
        for n in sizes:
            wav = Path(tmp) / f"lorenz_{n}.wav"
            write_record(wav, n, args.drift)
            summary = Path(tmp) / "summary.json"
            cmd = [
                sys.executable, "-m", "chaosmeas", "analyse-file", str(wav), "--quiet",
                "--no-plots", "--max-samples", str(n), "--json", str(summary),
            ]  # fmt: skip
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            wall = time.perf_counter()
            proc = subprocess.run(cmd, capture_output=True, text=True)
            wall = time.perf_counter() - wall
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            rss = after.ru_maxrss / 1024
            result = json.loads(summary.read_text()) if summary.exists() else {}
            d2 = result.get("correlation_dimension", {})
            cs = result.get("correlation_sums", {})
            line = (
                f"N = {n:>11}  drift {args.drift:g} sd  "
                f"warnings {len(result.get('warnings', []))}  "
                f"exit {proc.returncode}  wall {wall:7.1f} s  CPU {cpu:7.1f} s  "
                f"peak RSS {rss:6.0f} MB  verdict {result.get('verdict')}  "
                f"D2 {d2.get('value')} +- {d2.get('uncertainty')}  stride {cs.get('stride')}  "
                f"vectors {cs.get('n_vectors')}  timings {result.get('timings_s')}"
            )
            if proc.returncode != 0:
                line += f"  stderr: {proc.stderr.strip()[-300:]}"
            print(line, flush=True)
            lines.append(line)
    header = (
        f"analyse-file on a 16-bit WAV of oversampled Lorenz x ({OVERSAMPLING} samples per "
        f"dt = 0.01), {RATE} Hz; load average {' '.join(f'{v:.1f}' for v in os.getloadavg())}"
    )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    with RESULTS.open("a") as f:
        f.write(header + "\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
