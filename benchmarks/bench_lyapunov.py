"""eq. (19) mapping approach against the full simulation (model A, law I): agreement, speed.

For a grid of excitation amplitudes u0 and frequency ratios eta, with the law I of figure
3c (mu0 = 0.4, mu = 0.23, F_N/c = 10, v0 = omega0 = 1):

* one-step error: the next breakaway time from eq. (19) against the exact breakaway map
  (event-driven engine), max over 8 phases;
* lambda1 from eq. (19) (implicit derivative, 3000 iterates after 500) against lambda1 of
  the saltation-matrix method (600 forcing periods after 1500);
* CPU seconds of each, and eq. (19)'s validity ratio (what it neglects / what it keeps).

Also the cost of the saltation method per 100 periods for models A and B, and the CPU
seconds (user + sys of the child) of ``chaosmeas lyapunov model_a`` with cached kernels in
fresh interpreters (median of 3), beside the floor of any such process: a fresh
interpreter that imports numba and calls one trivial cached kernel. ``--before PATH``
times the command from another source tree too (e.g. an export of the commit before).
Prints a table and writes benchmarks/results/bench_lyapunov.txt.

    python benchmarks/bench_lyapunov.py [--before PATH] [--cli-only]
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from chaosmeas.sim.breakaway_map import (
    breakaway_return,
    eq19_exponent,
    eq19_iterates,
    eq19_parameters,
    eq19_validity,
)
from chaosmeas.sim.engine import IntegratorOptions
from chaosmeas.sim.lyapunov import lyapunov_spectrum
from chaosmeas.sim.models.friction import LawI
from chaosmeas.sim.models.paper import model_a
from chaosmeas.sim.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
RESULTS = Path(__file__).parent / "results"
TARGET_CLI_S = 1.0
_FLOOR = "from numba import njit\n@njit(cache=True)\ndef f(x):\n    return x + 1\nf(1)\n"
OPTIONS = IntegratorOptions(rtol=1e-12, atol=1e-14, event_tol=1e-13)


def _cpu(func):
    start = time.process_time()
    value = func()
    return value, time.process_time() - start


def eq19_table() -> list[str]:
    law = LawI(mu0=0.4, mu=0.23)
    lines = [
        "eq. (19) map vs full simulation, model A, law I (mu0 0.4, mu 0.23, F_N/c 10)",
        f"{'u0':>5} {'eta':>5} {'ratio':>6} {'max|dt_A|':>10} {'lambda1 eq19':>13} "
        f"{'lambda1 full':>13} {'+-':>8} {'cpu eq19':>9} {'cpu full':>9}",
    ]
    for u0 in (0.05, 0.1, 0.2):
        for eta in (1.5, 2.1, 2.5):
            model = model_a(1.0, 10.0, 1.0, law, u0=u0, eta=eta)
            params = eq19_parameters(model)
            period = 2 * math.pi / eta
            phases = np.linspace(0.0, period, 9)[:-1]
            step_error = max(
                abs(breakaway_return(model, t, OPTIONS) - eq19_iterates(params, t, 1)[0][1])
                for t in phases
            )
            mapped, cpu_map = _cpu(
                lambda m=model: eq19_exponent(m, n_iterations=3000, transient_iterations=500)
            )
            full, cpu_full = _cpu(
                lambda m=model: lyapunov_spectrum(
                    m, [0.0, 1.0], periods=600, transient_periods=1500, options=OPTIONS
                )
            )
            lines.append(
                f"{u0:5.2f} {eta:5.2f} {eq19_validity(params):6.3f} {step_error:10.2e} "
                f"{mapped.exponent:13.5f} {full.lambda1:13.5f} {full.uncertainty:8.1e} "
                f"{cpu_map:9.3f} {cpu_full:9.2f}"
            )
            print(lines[-1], flush=True)
    return lines


def cost_table() -> list[str]:
    lines = ["", "saltation method: CPU seconds per 100 periods (after compilation)"]
    for name, param, value in (("model_a", "eta", 2.1625), ("model_b", "D", 0.04)):
        scene = load_scene(name).with_overrides({param: value})
        model = scene.build_model()
        for rtol, atol in ((1e-10, 1e-12), (1e-12, 1e-14)):
            options = IntegratorOptions(rtol=rtol, atol=atol)
            _, cpu = _cpu(
                lambda m=model, o=options, y=scene.y0: lyapunov_spectrum(
                    m, y, periods=300, transient_periods=0, options=o
                )
            )
            lines.append(f"  {name} {param}={value} rtol={rtol:.0e}: {cpu / 3:.3f} s")
            print(lines[-1], flush=True)
    return lines


def _child_cpu(argv: list[str], source: Path, repeats: int = 3) -> float:
    """Median CPU seconds (user + sys) of ``python argv`` with ``source`` on the path."""
    env = {**os.environ, "PYTHONPATH": str(source)}
    times = []
    for _ in range(repeats + 1):  # the first run fills the kernel cache if needed
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        # cwd = the tree: ``python -m`` puts the working directory first on sys.path
        subprocess.run(
            [sys.executable, *argv], env=env, cwd=source, check=True, capture_output=True
        )
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        times.append(after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return statistics.median(times[1:])


def cli_table(before: Path | None = None) -> list[str]:
    lines = [
        "",
        "chaosmeas lyapunov model_a (1000 periods after 2000, cached kernels): CPU s of a "
        f"fresh interpreter, median of 3 (load average {os.getloadavg()[0]:.1f})",
    ]
    command = ["-m", "chaosmeas", "lyapunov", "model_a"]
    with tempfile.TemporaryDirectory() as tmp:
        floor_script = Path(tmp) / "floor.py"
        floor_script.write_text(_FLOOR, encoding="utf-8")
        rows = [("floor: import numba, call one cached kernel", [str(floor_script)], ROOT)]
        rows.append(("chaosmeas lyapunov model_a (this tree)", command, ROOT))
        if before is not None:
            rows.append((f"chaosmeas lyapunov model_a ({before})", command, before))
        for label, argv, source in rows:
            lines.append(f"  {label:<58} {_child_cpu(argv, source):6.2f}")
            print(lines[-1], flush=True)
    lines.append(f"  target {TARGET_CLI_S:g} s")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", type=Path, help="another source tree to time the CLI of")
    parser.add_argument("--cli-only", action="store_true", help="only the CLI timings")
    args = parser.parse_args()
    lines = []
    if not args.cli_only:
        # compile once outside the timings
        lyapunov_spectrum(load_scene("model_a").build_model(), [0.0, 1.0], periods=3,
                          transient_periods=0)  # fmt: skip
        eq19_exponent(model_a(1.0, 10.0, 1.0, LawI(0.4, 0.23), u0=0.05, eta=2.1), n_iterations=5)
        lines = eq19_table() + cost_table()
    lines += cli_table(args.before)
    if args.cli_only:
        return
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "bench_lyapunov.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
