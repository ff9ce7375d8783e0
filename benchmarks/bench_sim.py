"""Speed of the event-driven stick-slip engine (issue 2): python benchmarks/bench_sim.py

Prints and writes benchmarks/results/bench_sim.txt:
1. model A (eta = 2.1625, paper defaults, rtol 1e-10): forcing periods per second with our
   engine, DP5(4) and DOP853 (IntegratorOptions.method), and with scipy.integrate.solve_ivp
   (DOP853, events, mode switching in Python), same tolerance, fewer periods, best CPU time
   of 5 alternating runs; the ratios (targets >= 200x for DP5(4), >= 500x for DOP853, issue
   16), with the error each method achieves against a reference run (rtol 1e-13) on the
   stroboscopic points of the first 200 periods;
2. a 400-value eta sweep, 300 transient + 200 recorded periods, 2 threads vs 2 processes
   (target < 15 s after compilation); compile time reported separately.
The machine is shared: the load average is printed with the numbers. The chaosmeas tree
measured is printed first (run from a checkout with PYTHONPATH=$PWD); ``--compare TREE``
also times the engine of another checkout TREE (e.g. main) in a child process, in the same
run, on the same 20,000 periods, with each method.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

import chaosmeas
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.models.friction import PAPER_LAW_II, friction_force
from chaosmeas.sim.models.paper import model_a
from chaosmeas.sim.sweep import bifurcation

ETA = 2.1625
RTOL = 1e-10
ATOL = 1e-12
REFERENCE = IntegratorOptions(rtol=1e-13, atol=1e-15, event_tol=1e-14)
REPEATS = 5


def scipy_model_a(n_periods: int, eta: float = ETA) -> tuple[float, np.ndarray]:
    """Model A with solve_ivp: one solve per mode phase, events for the switches."""
    law, load, u0, w = PAPER_LAW_II, 10.0, 0.5, 1.0
    x_s = friction_force(law, -1.0, load)
    bound = law.mu0 * load
    t_end = n_periods * 2 * np.pi / eta

    mu0, mu1, lam_, alpha = law.mu0, law.mu1, law.lam, law.alpha

    def slip(t, y):
        # plain-float friction (law II, v_r < 0 branch and its mirror) for a fair baseline
        v_r = y[1] - 1.0
        mu = (mu0 - mu1) / (1.0 + lam_ * abs(v_r)) + mu1 + alpha * v_r * v_r
        f_r = -mu * load * math.copysign(1.0, v_r)
        return [y[1], -y[0] + f_r - x_s + u0 * math.cos(eta * t)]

    def reaches_belt(t, y):
        return y[1] - w

    reaches_belt.terminal = True
    reaches_belt.direction = 1

    def reaction(t, x1):
        return x1 + x_s - u0 * np.cos(eta * t)

    t, y = 0.0, np.array([0.0, 1.0])
    stuck = True
    sections = []
    while t < t_end:
        if stuck:
            # stick: x1 = x1_0 + w (t - t0); breakaway where |reaction| = bound
            grid = np.linspace(t, min(t_end, t + 50.0), 5001)
            lam = reaction(grid, y[0] + w * (grid - t))
            over = np.flatnonzero(np.abs(lam) >= bound)
            if over.size == 0:
                break
            i = over[0]
            x_a = y[0]
            t_new = (
                grid[i]
                if i == 0
                else brentq(
                    lambda s, x_a=x_a, t=t: abs(reaction(s, x_a + w * (s - t))) - bound,
                    grid[i - 1],
                    grid[i],
                    xtol=1e-13,
                )
            )
            y = np.array([y[0] + w * (t_new - t), w])
            t = t_new
            stuck = False
            continue
        sol = solve_ivp(
            slip, (t, t_end), y, method="DOP853", rtol=RTOL, atol=ATOL, events=reaches_belt
        )
        if sol.status == 1:
            t = sol.t_events[0][0]
            y = sol.y_events[0][0]
            y[1] = w
            stuck = abs(reaction(t, y[0])) <= bound
        else:
            t = t_end
        sections.append(y.copy())
    return t_end, np.array(sections)


def fresh_compile_cpu() -> float:
    """CPU seconds of a new process that imports the engine and compiles it from scratch
    (a temporary NUMBA_CACHE_DIR), as a fresh CI checkout does once."""
    code = (
        "from chaosmeas.sim.engine import simulate\n"
        "from chaosmeas.sim.models.friction import PAPER_LAW_II\n"
        "from chaosmeas.sim.models.paper import model_a\n"
        f"simulate(model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta={ETA}), [0.0, 1.0], "
        "10.0, section_phase=0.0)\n"
    )
    before = os.times()
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        subprocess.run([sys.executable, "-c", code], check=True, env=env)
    after = os.times()
    return (after.children_user + after.children_system) - (
        before.children_user + before.children_system
    )


def cpu_with_children() -> float:
    """CPU seconds of this process (all threads) and of its finished child processes."""
    times = os.times()
    return times.user + times.system + times.children_user + times.children_system


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


_COMPARE = """
import math, sys, time
import chaosmeas
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.models.friction import PAPER_LAW_II
from chaosmeas.sim.models.paper import model_a
model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta={eta})
options = IntegratorOptions(rtol={rtol}, atol={atol}, method="{method}")
period = 2 * math.pi / {eta}
simulate(model, [0.0, 1.0], 5 * period, options=options, section_phase=0.0)
best = math.inf
for _ in range({repeats}):
    cpu = time.process_time()
    simulate(model, [0.0, 1.0], {n} * period, options=options, log_events=False)
    best = min(best, time.process_time() - cpu)
print(chaosmeas.__file__, best)
"""


def other_tree_cpu(tree: str, n_periods: int, method: str = "DP54") -> tuple[str, float]:
    """(chaosmeas file, best CPU seconds of REPEATS runs) of the engine in checkout ``tree``
    with the integrator ``method``."""
    code = _COMPARE.format(
        eta=ETA, rtol=RTOL, atol=ATOL, repeats=REPEATS, n=n_periods, method=method
    )
    tree = str(Path(tree).resolve())
    env = dict(os.environ, PYTHONPATH=tree)
    # run in tree: "python -c" puts the working directory first on sys.path
    out = subprocess.run(
        [sys.executable, "-c", code], check=True, env=env, capture_output=True, text=True,
        cwd=tree,
    ).stdout.split()  # fmt: skip
    return out[-2], float(out[-1])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--compare", metavar="TREE", help="also time the engine of this checkout")
    args = parser.parse_args()
    lines = []

    def say(text: str = "") -> None:
        print(text)
        lines.append(text)

    say(f"bench_sim  python {sys.version.split()[0]}  cores {os.cpu_count()}")
    say(f"chaosmeas measured: {chaosmeas.__file__}")
    say(f"load average before: {load_average()}")
    say("CPU time is the measure (the machine is shared); wall time is shown beside it")
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=ETA)
    options = IntegratorOptions(rtol=RTOL, atol=ATOL)
    period = 2 * math.pi / ETA

    start = time.perf_counter()
    simulate(model, [0.0, 1.0], 5 * period, options=options, section_phase=0.0)
    say(f"first call (compile or load from numba cache): {time.perf_counter() - start:.1f} s")
    say(f"compile from an empty numba cache (fresh process): cpu {fresh_compile_cpu():.1f} s")

    # the machine is shared and even CPU time varies by tens of per cent with the load:
    # the two engines are timed in alternation, REPEATS times each, and the best CPU time
    # of each is compared (all runs are listed)
    n_ours, n_scipy = 20_000, 100
    methods = {"DP54": options, "DOP853": replace(options, method="DOP853")}
    for method_options in methods.values():  # compile (or load) each method's kernel first
        simulate(model, [0.0, 1.0], 5 * period, options=method_options, section_phase=0.0)
    method_cpu = {name: [] for name in methods}
    method_runs = {}
    ours_cpu, ours_wall, theirs_cpu, theirs_wall = method_cpu["DP54"], [], [], []
    for _ in range(REPEATS):
        for name, method_options in methods.items():
            wall, cpu = time.perf_counter(), time.process_time()
            run = simulate(
                model, [0.0, 1.0], n_ours * period, options=method_options, log_events=False
            )
            if name == "DP54":
                ours_wall.append(time.perf_counter() - wall)
            method_cpu[name].append(time.process_time() - cpu)
            method_runs[name] = run
        run = method_runs["DP54"]
        wall, cpu = time.perf_counter(), time.process_time()
        scipy_model_a(n_scipy)
        theirs_wall.append(time.perf_counter() - wall)
        theirs_cpu.append(time.process_time() - cpu)
    ours = n_ours / min(ours_cpu)
    theirs = n_scipy / min(theirs_cpu)
    say(
        f"ours   : {n_ours} periods  best of {REPEATS}: wall {min(ours_wall):.2f} s  cpu "
        f"{min(ours_cpu):.2f} s  -> {ours:,.0f} periods/s (cpu)  steps/period "
        f"{run.n_steps / n_ours:.1f}  events/period {run.n_events / n_ours:.2f}"
    )
    say(f"         cpu per run: {' '.join(f'{c:.2f}' for c in ours_cpu)} s")
    say(
        f"scipy  : {n_scipy} periods  best of {REPEATS}: wall {min(theirs_wall):.2f} s  cpu "
        f"{min(theirs_cpu):.2f} s  -> {theirs:,.1f} periods/s (cpu), DOP853 rtol {RTOL:g}, "
        "events, modes switched in Python"
    )
    say(f"         cpu per run: {' '.join(f'{c:.2f}' for c in theirs_cpu)} s")
    say(f"ratio  : {ours / theirs:,.0f}x  (target >= 200x)")
    # the same run with each method: speed, steps and the error it achieves
    reference = simulate(
        model, [0.0, 1.0], 200 * period, options=REFERENCE, section_phase=0.0
    ).section_y
    for name, method_options in methods.items():
        points = simulate(
            model, [0.0, 1.0], 200 * period, options=method_options, section_phase=0.0
        ).section_y
        error = np.abs(points - reference).max()
        best = min(method_cpu[name])
        steps = method_runs[name].n_steps / n_ours
        rejected = method_runs[name].n_rejected / n_ours
        say(
            f"method : {name:6s} cpu {best:.3f} s -> {n_ours / best:,.0f} periods/s = "
            f"{n_ours / best / theirs:,.0f}x solve_ivp  steps/period {steps:.1f} (rejected "
            f"{rejected:.1f})  error vs rtol 1e-13 reference (200 periods, section) {error:.1e}"
        )
        say(f"         cpu per run: {' '.join(f'{c:.3f}' for c in method_cpu[name])} s")
    say("target : DOP853 >= 500x solve_ivp (issue 16)")
    if args.compare:
        for name in methods:
            where, cpu = other_tree_cpu(args.compare, n_ours, name)
            say(
                f"other  : {where} {name:6s}: {n_ours} periods  best of {REPEATS}: cpu "
                f"{cpu:.3f} s  -> {n_ours / cpu:,.0f} periods/s = "
                f"{n_ours / cpu / theirs:,.0f}x solve_ivp; this tree is "
                f"{cpu / min(method_cpu[name]):.2f}x faster"
            )

    values = np.linspace(0.5, 3.0, 400)
    for backend in ("threads", "processes"):
        wall, cpu = time.perf_counter(), cpu_with_children()
        result = bifurcation(
            model, "eta", values, [0.0, 1.0], 300, 200, options=options, progress=False,
            backend=backend,
        )  # fmt: skip
        wall, cpu = time.perf_counter() - wall, cpu_with_children() - cpu
        say(
            f"sweep  : 400 eta values x (300 + 200) periods, 2 {backend}: wall {wall:.1f} s "
            f"cpu {cpu:.1f} s (target < 15 s wall); values with a period <= 50: "
            f"{np.count_nonzero(result.periods)}"
        )
    say(f"load average after: {load_average()}")
    out = Path(__file__).parent / "results" / "bench_sim.txt"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
