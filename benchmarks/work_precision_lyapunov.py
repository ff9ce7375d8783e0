"""Work-precision of lambda1: its error against rtol, with the tangent under error control.

The tangent (:mod:`chaosmeas.sim.tangent`) takes the engine's Dormand-Prince stages and
steps. Two step-size controls are compared: the error norm over the state alone (the
engine's steps, the default) and over the state and the tangent columns (``tangent``).

* model A at eta = 2.1 (law II, periodic, lambda1 about -0.033), from a breakaway after a
  600-period warm-up, over 60 stick-slip cycles. References: the exact breakaway map
  (every cycle sticks, so lambda1 T = sum log|F'| + log(c_N / c_0), F' by central
  differences of engine runs at rtol 1e-12; tests/test_sim_lyapunov.py) and the run at
  the tightest rtol;
* model B at D = 0.04 (chaotic, lambda1 about +0.02), from a state after 200 natural
  periods, over 40 natural periods (lambda1 T about 5, so trajectories at different rtol
  stay within e^5 of each other). Reference: the run at the tightest rtol.

atol = rtol / 100, event_tol = rtol / 10. CPU seconds: the best of 3 runs (kernels
compiled first). Prints the table and writes benchmarks/results/work_precision_lyapunov.csv.

    python benchmarks/work_precision_lyapunov.py
"""

from __future__ import annotations

import csv
import math
import time
from pathlib import Path

from chaosmeas.sim.breakaway_map import breakaway_state, exact_map_exponent
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.lyapunov import lyapunov_spectrum
from chaosmeas.sim.models.friction import PAPER_LAW_II
from chaosmeas.sim.models.paper import model_a, model_b

RESULTS = Path(__file__).parent / "results"
RTOLS = (1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13)
TIGHT = IntegratorOptions(rtol=1e-12, atol=1e-14, event_tol=1e-13)


def _options(rtol: float) -> IntegratorOptions:
    return IntegratorOptions(rtol=rtol, atol=rtol / 100, event_tol=rtol / 10)


def _best_cpu(func, repeats: int = 3):
    best = math.inf
    for _ in range(repeats):
        start = time.process_time()
        value = func()
        best = min(best, time.process_time() - start)
    return value, best


def model_a_case():
    """(label, model, y0, t0, periods, exact lambda1 T) for model A at eta = 2.1."""
    eta = 2.1
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=eta)
    period = 2 * math.pi / eta
    warm = simulate(model, [0.0, 1.0], 600 * period, options=TIGHT)
    t0 = float(warm.events.breakaways(0)[-1])
    exact = exact_map_exponent(model, t0, 60, options=TIGHT)
    t_n = float(exact.times[-1])

    def c(t: float) -> float:
        return abs(model.belt_velocity + 0.5 * eta * math.sin(eta * t))

    reference = exact.log_slopes.sum() + math.log(c(t_n) / c(t0))  # lambda1 T
    y0 = breakaway_state(model, t0)
    return "A eta=2.1 (periodic)", model, y0, t0, (t_n - t0) / period, reference


def model_b_case():
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.04, 1.0, PAPER_LAW_II)
    warm = simulate(model, [0.0, 1.0, 0.0, 1.0], 200 * 2 * math.pi, options=TIGHT)
    return "B D=0.04 (chaotic)", model, warm.final_y, warm.final_t, 40.0, None


def rows_for(case) -> list[dict]:
    label, model, y0, t0, periods, exact = case
    rows = []
    runs = {}
    for control in ("state", "tangent"):
        for rtol in RTOLS:

            def run(r=rtol, c=control):
                return lyapunov_spectrum(
                    model, y0, periods=periods, transient_periods=0, t0=t0,
                    options=_options(r), n_blocks=4, tangent_error=c == "tangent",
                )  # fmt: skip

            spectrum, cpu = _best_cpu(run)
            runs[control, rtol] = (spectrum, cpu)
    reference = runs["tangent", RTOLS[-1]][0].lambda1
    for (control, rtol), (spectrum, cpu) in runs.items():
        row = {
            "case": label,
            "control": control,
            "rtol": rtol,
            "lambda1": spectrum.lambda1,
            "error_vs_tightest": abs(spectrum.lambda1 - reference),
            # the map's lambda1 T against the accumulated log R (the last sample may lie
            # a fraction of a period before the last breakaway, inside the stick)
            "error_vs_map": (
                abs(spectrum.lambda1 * spectrum.duration - exact) / spectrum.duration
                if exact is not None
                else math.nan
            ),
            "cpu_s": cpu,
        }
        rows.append(row)
    return rows


def main() -> None:
    # compile outside the timings
    lyapunov_spectrum(model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1), [0.0, 1.0],
                      periods=2, transient_periods=0, n_blocks=2)  # fmt: skip
    rows = rows_for(model_a_case()) + rows_for(model_b_case())
    header = (
        f"{'case':<22} {'control':<8} {'rtol':>7} {'lambda1':>17} {'err (tightest)':>15} "
        f"{'err (map)':>10} {'cpu s':>7}"
    )
    print(header)
    for r in rows:
        print(
            f"{r['case']:<22} {r['control']:<8} {r['rtol']:7.0e} {r['lambda1']:17.12f} "
            f"{r['error_vs_tightest']:15.2e} {r['error_vs_map']:10.2e} {r['cpu_s']:7.3f}"
        )
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(RESULTS / "work_precision_lyapunov.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{v:.15g}" if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    main()
