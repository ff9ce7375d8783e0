"""Start-up time of the command line (issue 13: ``--help`` in <= 0.3 s).

    python benchmarks/bench_cli_startup.py [--repeat N]

Runs ``python -m chaosmeas --help``, ``chaosmeas analyse-file --help`` and
``chaosmeas simulate --help`` in fresh interpreters N times each (default 7) and prints the
median wall time and CPU time (user + sys of the child, which the load of a shared
machine inflates less), next to a bare ``python -c pass`` (interpreter and site start-up,
what no change to chaosmeas can remove), and which heavy packages each command loaded.
Writes ``benchmarks/results/bench_cli_startup.txt``. Baseline before lazy imports: 1.31 to
1.39 s for ``--help``.
"""

from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "bench_cli_startup.txt"
TARGET_S = 0.3
HEAVY = ("numpy", "numba", "scipy", "matplotlib", "pandas", "sklearn", "dask", "distributed")

COMMANDS = {
    "python -c pass": ["-c", "pass"],
    "chaosmeas --help": ["-m", "chaosmeas", "--help"],
    "chaosmeas analyse-file --help": ["-m", "chaosmeas", "analyse-file", "--help"],
    "chaosmeas simulate --help": ["-m", "chaosmeas", "simulate", "--help"],
}

_PROBE = (
    "import sys, runpy\n"
    "sys.argv = ['chaosmeas', *sys.argv[1:]]\n"
    "try:\n    runpy.run_module('chaosmeas', run_name='__main__')\n"
    "except SystemExit:\n    pass\n"
    f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules), file=sys.stderr)\n"
)


def _child_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _time(argv: list[str], repeat: int, root: Path = ROOT) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(root)}
    walls, cpus = [], []
    for _ in range(repeat):
        before, start = _child_cpu(), time.perf_counter()
        subprocess.run([sys.executable, *argv], env=env, capture_output=True, check=True)
        walls.append(time.perf_counter() - start)
        cpus.append(_child_cpu() - before)
    return statistics.median(walls), statistics.median(cpus)


def _loaded(argv: list[str]) -> str:
    if argv[:1] != ["-m"]:
        return "-"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    run = subprocess.run(
        [sys.executable, "-c", _PROBE, *argv[2:]], env=env, capture_output=True, text=True
    )
    return run.stderr.strip().splitlines()[-1] if run.stderr.strip() else "none"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    parser.add_argument(
        "--compare", type=Path, metavar="CHECKOUT", help="also time --help of another checkout"
    )
    args = parser.parse_args()
    lines = [
        f"chaosmeas CLI start-up, median of {args.repeat} fresh interpreters "
        f"({platform.python_implementation()} {platform.python_version()}, "
        f"load average {os.getloadavg()[0]:.1f})",
        f"{'command':<32} {'wall s':>8} {'cpu s':>8}  heavy packages loaded",
    ]
    for name, argv in COMMANDS.items():
        wall, cpu = _time(argv, args.repeat)
        lines.append(f"{name:<32} {wall:>8.3f} {cpu:>8.3f}  {_loaded(argv)}")
    if args.compare is not None:
        for name in ("chaosmeas --help", "chaosmeas analyse-file --help"):
            wall, cpu = _time(COMMANDS[name], args.repeat, args.compare)
            lines.append(f"{name + ' (' + args.compare.name + ')':<32} {wall:>8.3f} {cpu:>8.3f}")
    lines.append(f"target: chaosmeas --help <= {TARGET_S} s (baseline 1.31-1.39 s)")
    text = "\n".join(lines)
    print(text)
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(text + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
