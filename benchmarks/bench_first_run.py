"""A user's first run (issue 16): python benchmarks/bench_first_run.py

Times, each in a fresh process of this checkout with an empty numba cache
(NUMBA_CACHE_DIR = a new temporary directory), and then again with the cache it filled:

1. ``chaosmeas simulate model_a --duration 200`` (target: first run within 8 s);
2. ``chaosmeas lyapunov model_a`` (target: first run within 10 s);
3. ``chaosmeas synth --size small`` (the issue's third first-run figure; no target).

``--before PATH``: also time each first and cached run of the checkout at PATH (a ``git
archive`` of the base branch, say), in the same session, for a before/after table.
``--cached-runs N`` (default 3): the cached run is repeated N times, alternating between the
checkouts, and the median is printed with every run (a single cached run of about a second
varies by a few tenths on the shared machine). ``--only simulate,lyapunov``: a subset.

Python's bytecode: with PYTHONDONTWRITEBYTECODE set (as in the sessions' environment) every
run compiles chaosmeas's modules from source again, about 0.1 s of a cached run that a
user's second run (with __pycache__ written) does not pay; the header says which applies.
``--bytecode`` measures as a user's clone does: PYTHONDONTWRITEBYTECODE unset and bytecode
in a fresh PYTHONPYCACHEPREFIX per checkout (warmed with the installed packages' imports
first, so that only chaosmeas's own modules start without bytecode).

The floor line is what no change to chaosmeas can remove from a cached run: python, ``import
numba`` and numba's one-time set-up on loading a first cached kernel (a trivial one), in
the same kind of fresh process.

Wall and CPU seconds (of the child process) are printed with the load average, and the
first line of stderr (the first-run notice); written to benchmarks/results/bench_first_run.txt.
The machine is shared: CPU time is the measure.
"""

from __future__ import annotations

import argparse
import os
import statistics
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


FLOOR = """
import numba

@numba.njit(cache=True)
def one_more(x):
    return x + 1.0

one_more(1.0)
"""

#: PYTHONPYCACHEPREFIX per checkout with --bytecode (None: the environment's setting)
PYCACHE: dict[Path, str] = {}


def run(
    args: list[str], cache: str, out_dir: str, tree: Path = ROOT, code: str | None = None
) -> tuple[float, float, str]:
    """(wall s, child CPU s, first stderr line) of ``python -m chaosmeas args`` of the
    checkout ``tree`` (of the script ``code`` when given)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(tree))
    if tree in PYCACHE:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
        env["PYTHONPYCACHEPREFIX"] = PYCACHE[tree]
    before = os.times()
    wall = time.perf_counter()
    command = ["-m", "chaosmeas", *args]
    if code is not None:  # a file: numba caches no kernel of "python -c"
        script = Path(out_dir) / "bench_first_run_probe.py"
        script.write_text(code)
        command = [str(script)]
    done = subprocess.run(
        [sys.executable, *command],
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


def _bytecode_prefixes(trees: list[Path]) -> None:
    """A fresh PYTHONPYCACHEPREFIX per checkout, holding the installed packages' bytecode
    (numba and what it loads, scipy, numpy: what an installed environment has) and none of
    chaosmeas's (the standard library modules only chaosmeas imports start without it)."""
    for tree in trees:
        PYCACHE[tree] = tempfile.mkdtemp(prefix="bench_first_run_pycache_")
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            run([], cache, out, tree, code=FLOOR + "import numpy, scipy.linalg, tomllib\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="also time this checkout's first runs")
    parser.add_argument("--cached-runs", type=int, default=3, help="cached runs (median)")
    parser.add_argument("--only", help="comma-separated commands (simulate,lyapunov,synth)")
    parser.add_argument(
        "--bytecode", action="store_true", help="measure with bytecode caching, as a user"
    )
    options = parser.parse_args()
    before = options.before.resolve() if options.before is not None else None
    trees = ([before] if before is not None else []) + [ROOT]
    commands = [c for c in COMMANDS if options.only is None or c[1][0] in options.only.split(",")]
    lines = []

    def say(text: str = "") -> None:
        print(text, flush=True)
        lines.append(text)

    say(f"bench_first_run  python {sys.version.split()[0]}  cores {os.cpu_count()}")
    say(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if options.bytecode:
        _bytecode_prefixes(trees)
        say("bytecode: written and reused (fresh PYTHONPYCACHEPREFIX per checkout)")
    else:
        no_bytecode = bool(os.environ.get("PYTHONDONTWRITEBYTECODE"))
        say(f"bytecode: {'none (PYTHONDONTWRITEBYTECODE set)' if no_bytecode else 'as set'}")
    if before is not None:
        say(f"before: {before}")
    name = {tree: ("before" if tree == before else "this") for tree in trees}
    with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
        run([], cache, out, ROOT, code=FLOOR)
        floor = [run([], cache, out, ROOT, code=FLOOR)[1] for _ in range(options.cached_runs)]
    say(
        f"{'floor (python, numba, 1 cached kernel)':34s} cached      : cpu "
        f"{statistics.median(floor):6.2f} s median of {len(floor)}"
    )
    for label, args, target in commands:
        caches = {}
        for tree in trees:
            caches[tree] = tempfile.mkdtemp(prefix="bench_first_run_numba_")
            with tempfile.TemporaryDirectory() as out:
                wall, cpu, notice = run(args, caches[tree], out, tree)
            goal = f"(target <= {target:g} s)" if target is not None else "(no target)"
            say(f"{label:34s} {name[tree]}, empty: wall {wall:6.1f} s  cpu {cpu:6.1f} s  {goal}")
            say(f"{'':34s} stderr      : {notice}")
        cached = {tree: [] for tree in trees}
        notices = {}
        for _ in range(options.cached_runs):
            for tree in trees:
                with tempfile.TemporaryDirectory() as out:
                    _wall, cpu, notices[tree] = run(args, caches[tree], out, tree)
                cached[tree].append(cpu)
        for tree in trees:
            runs = " ".join(f"{c:.2f}" for c in cached[tree])
            say(
                f"{label:34s} {name[tree]}, cached: cpu {statistics.median(cached[tree]):5.2f} s "
                f"median (runs {runs})"
            )
            say(f"{'':34s} stderr      : {notices[tree]}")
    say(f"load average after: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    result = ROOT / "benchmarks" / "results" / "bench_first_run.txt"
    result.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
