"""A user's first run (issue 16): python benchmarks/bench_first_run.py

Times, each in a fresh process of this checkout with an empty numba cache
(NUMBA_CACHE_DIR = a new temporary directory), and then again with the cache it filled:

1. ``chaosmeas simulate model_a --duration 200`` (target: first run within 8 s);
2. ``chaosmeas lyapunov model_a`` (target: first run within 10 s);
3. ``chaosmeas synth --size small`` (the issue's third first-run figure; no target).

``--before PATH``: also time each first and cached run of the checkout at PATH (a ``git
archive`` of the base branch, say), in the same session, for a before/after table.

Wall and CPU seconds (of the child process) are printed with the load average, and the
first line of stderr (the first-run notice); written to benchmarks/results/bench_first_run.txt.
The machine is shared: CPU time is the measure.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = (
    ("simulate model_a --duration 200", ["simulate", "model_a", "--duration", "200"], 8.0),
    ("lyapunov model_a", ["lyapunov", "model_a"], 10.0),
    ("synth --size small", ["synth", "--size", "small", "--quiet"], None),
)


def run(args: list[str], cache: str, out_dir: str, tree: Path = ROOT) -> tuple[float, float, str]:
    """(wall s, child CPU s, first stderr line) of ``python -m chaosmeas args`` of the
    checkout ``tree``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(tree))
    before = os.times()
    wall = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "chaosmeas", *args],
        cwd=out_dir,
        env=env,
        capture_output=True,
        text=True,
    )
    wall = time.perf_counter() - wall
    after = os.times()
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({done.returncode}):\n{done.stderr}")
    cpu = (after.children_user + after.children_system) - (
        before.children_user + before.children_system
    )
    first = done.stderr.strip().splitlines()[0] if done.stderr.strip() else "(nothing)"
    return wall, cpu, first


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="also time this checkout's first runs")
    before = parser.parse_args().before
    lines = []

    def say(text: str = "") -> None:
        print(text, flush=True)
        lines.append(text)

    say(f"bench_first_run  python {sys.version.split()[0]}  cores {os.cpu_count()}")
    say(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if before is not None:
        say(f"before: {before}")
    for label, args, target in COMMANDS:
        if before is not None:
            with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
                wall, cpu, _notice = run(args, cache, out, before.resolve())
                say(f"{label:34s} before, empty: wall {wall:6.1f} s  cpu {cpu:6.1f} s")
                wall, cpu, notice = run(args, cache, out, before.resolve())
                say(f"{label:34s} before, cached: wall {wall:5.1f} s  cpu {cpu:6.1f} s")
                say(f"{'':34s} stderr      : {notice}")
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            wall, cpu, notice = run(args, cache, out)
            say(
                f"{label:34s} empty cache : wall {wall:6.1f} s  cpu {cpu:6.1f} s  "
                + (f"(target <= {target:g} s)" if target is not None else "(no target)")
            )
            say(f"{'':34s} stderr      : {notice}")
            wall, cpu, notice = run(args, cache, out)
            say(f"{label:34s} cached      : wall {wall:6.1f} s  cpu {cpu:6.1f} s")
            say(f"{'':34s} stderr      : {notice}")
    say(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    result = ROOT / "benchmarks" / "results" / "bench_first_run.txt"
    result.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
