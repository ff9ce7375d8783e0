"""Reading a long 16-bit WAV: time and peak memory of ``read_series`` and ``analyse-file``.

Issue 12 item 3: a 10^8-sample 16-bit WAV (200 MB) through the whole ``analyse-file``
within 60 s and 2 GB peak memory, 10^7 samples within 15 s. The record is the oversampled
Lorenz x of :mod:`bench_long_record` (100 samples per dt = 0.01, 48 kHz, 90 % of full
scale), written into a temporary directory (never into the repository). Each measurement
runs in a fresh child process, which reports its own wall time, CPU time (user + system)
and peak RSS; ``baseline`` is the child's peak RSS after its imports, before the read.
The float64 samples the analysis works on are 8 bytes per sample (800 MB at 10^8).

    python benchmarks/bench_read.py --samples 10000000 --samples 100000000 [--whole]

Results are appended to benchmarks/results/bench_read.txt.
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

RESULTS = Path(__file__).resolve().parent / "results" / "bench_read.txt"


def _rss_mb() -> float:
    """Peak RSS of this process image (VmHWM; ``ru_maxrss`` would carry the parent's
    peak across fork and exec)."""
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def child(mode: str, path: str, n: int) -> None:
    """Run one measurement in this process and print it as one JSON line."""
    import numpy as np  # noqa: F401  (imports before the baseline)

    from chaosmeas.io import read_series

    if mode == "whole":
        from chaosmeas.cli import main as cli_main
    baseline = _rss_mb()
    t0, c0 = time.perf_counter(), time.process_time()
    info: dict = {}
    if mode == "read":
        series = read_series(path, max_samples=n)
        info = {"n_samples": len(series), "warnings": list(series.warnings)}
    else:
        from chaosmeas.cli import main as cli_main

        summary = Path(path).with_suffix(".json")
        code = cli_main(["analyse-file", path, "--quiet", "--no-plots", "--json", str(summary)])
        result = json.loads(summary.read_text()) if summary.exists() else {}
        info = {
            "exit": code,
            "verdict": result.get("verdict"),
            "timings_s": result.get("timings_s"),
        }
    info.update(
        wall=time.perf_counter() - t0,
        cpu=time.process_time() - c0,
        peak_rss_mb=_rss_mb(),
        baseline_rss_mb=baseline,
    )
    print(json.dumps(info))


def measure(mode: str, path: Path, n: int) -> dict:
    cmd = [sys.executable, __file__, "--child", mode, str(path), str(n)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0 and not proc.stdout.strip():
        return {"error": proc.stderr.strip()[-300:]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, action="append", default=None)
    parser.add_argument("--whole", action="store_true", help="also the whole analyse-file")
    parser.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = parser.parse_args()
    # this checkout's chaosmeas, in the children too (not an installed one)
    root = str(Path(__file__).resolve().parents[1])
    sys.path.insert(0, root)
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")]))
    if args.child:
        mode, path, n = args.child
        child(mode, path, int(n))
        return
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from bench_long_record import OVERSAMPLING, RATE, write_record

    lines = []
    with tempfile.TemporaryDirectory(dir="/tmp") as tmp:
        for n in args.samples or [10_000_000]:
            wav = Path(tmp) / f"lorenz_{n}.wav"
            write_record(wav, n)
            size = wav.stat().st_size / 1e6
            for mode in ("read", "whole") if args.whole else ("read",):
                r = measure(mode, wav, n)
                if "error" in r:
                    line = f"N = {n:>11}  {mode:<5}  failed: {r['error']}"
                else:
                    extra = (
                        f"  exit {r['exit']}  verdict {r['verdict']}  timings {r['timings_s']}"
                        if mode == "whole"
                        else f"  read {r['n_samples']} samples  warnings {len(r['warnings'])}"
                    )
                    line = (
                        f"N = {n:>11} ({size:5.0f} MB)  {mode:<5}  wall {r['wall']:6.1f} s  "
                        f"CPU {r['cpu']:6.1f} s  peak RSS {r['peak_rss_mb']:6.0f} MB "
                        f"(after imports {r['baseline_rss_mb']:4.0f} MB){extra}"
                    )
                print(line, flush=True)
                lines.append(line)
    header = (
        f"read_series / analyse-file on a 16-bit mono WAV of oversampled Lorenz x "
        f"({OVERSAMPLING} samples per dt = 0.01, {RATE} Hz); load average "
        f"{' '.join(f'{v:.1f}' for v in os.getloadavg())}"
    )
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    with RESULTS.open("a") as f:
        f.write(header + "\n" + "\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
