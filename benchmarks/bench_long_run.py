"""1e6 forcing periods of model A: the forcing phase does not drift (issue 7).

The locked orbit of tests/test_hard_cases_sim.py (law I, F_N/c = 100, u0 = 2, eta = 10,
one breakaway every 54 forcing periods) run for 1e6 periods: the breakaway phase at the
end against the phase after locking, the cycle length in periods, the stroboscopic times
against (2 pi k)/eta, and a fresh run started from a late section state against the
continued run. Writes benchmarks/results/bench_long_run.txt.

    python benchmarks/bench_long_run.py [--periods 1000000]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from chaosmeas.sim.engine import simulate
from chaosmeas.sim.models.friction import LawI
from chaosmeas.sim.models.paper import model_a


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=1_000_000)
    args = parser.parse_args()
    eta = 10.0
    period = 2 * np.pi / eta
    model = model_a(1.0, 100.0, 1.0, LawI(0.4, 0.23), u0=2.0, eta=eta)
    start = time.perf_counter()
    run = simulate(model, [0.0, 1.0], args.periods * period, section_phase=0.0)
    wall = time.perf_counter() - start
    k = np.arange(run.section_t.size)
    section_time_error = float(np.abs(run.section_t - 2 * np.pi * k / eta).max())
    breaks = run.events.t[run.events.mode_from == 0]
    phases = np.mod(eta * breaks, 2 * np.pi)
    settled = breaks > 10_000 * period
    phase_drift = float(abs(phases[-1] - phases[settled][0]))
    cycle = np.diff(breaks[settled]) / period
    late = run.section_t.size - 200
    fresh = simulate(
        model, run.section_y[late], run.section_t[-1], t0=run.section_t[late], section_phase=0.0
    )
    restart = float(np.abs(fresh.section_y - run.section_y[late:]).max())
    rows = [
        ("forcing periods", f"{args.periods}"),
        ("wall time (s)", f"{wall:.1f}"),
        ("steps", f"{run.n_steps}"),
        ("breakaways", f"{breaks.size}"),
        ("max |t_k - 2 pi k / eta|", f"{section_time_error:.3g}"),
        ("breakaway phase drift (rad), end vs locked start", f"{phase_drift:.3g}"),
        ("cycle length (periods), min..max", f"{cycle.min():.12f} .. {cycle.max():.12f}"),
        ("fresh restart vs continued run, max |dy|", f"{restart:.3g}"),
    ]
    width = max(len(name) for name, _ in rows)
    text = "\n".join(f"{name:<{width}}  {value}" for name, value in rows)
    print(text)
    out = Path(__file__).resolve().parent / "results" / "bench_long_run.txt"
    out.write_text(text + "\n")


if __name__ == "__main__":
    main()
