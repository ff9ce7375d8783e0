"""Work-precision of lambda1: its error against rtol, with the tangent under error control.

The tangent (:mod:`chaosmeas.sim.tangent`) takes the engine's Runge-Kutta stages and
steps, with either engine method: DP5(4) (``DP54``) or DOP853. Two step-size controls are
compared for each: the error norm over the state alone (the engine's steps, the default)
and over the state and the tangent columns (``tangent``).

* model A at eta = 2.1 (law II, periodic, lambda1 about -0.033), from a breakaway after a
  600-period warm-up, over 60 stick-slip cycles. References: the exact breakaway map
  (every cycle sticks, so lambda1 T = sum log|F'| + log(c_N / c_0), F' by central
  differences of engine runs at rtol 1e-12; tests/test_sim_lyapunov.py) and the run at
  the tightest rtol;
* model B at D = 0.04 (chaotic, lambda1 about +0.02), from a state after 200 natural
  periods, over 40 natural periods (lambda1 T about 5, so trajectories at different rtol
  stay within e^5 of each other). Reference: the run at the tightest rtol.

The reference run ("tightest") is one for both methods: DOP853 with the tangent in the
norm at rtol 1e-13, so DP54's row at 1e-13 shows how far the two methods' tightest runs
are apart.

atol = rtol / 100, event_tol = rtol / 10. CPU seconds: the best of 3 runs (kernels
compiled first). Prints the table and writes benchmarks/results/work_precision_lyapunov.csv
and the work-precision diagram (lambda1's error against CPU time, one line per method and
control) benchmarks/results/work_precision_lyapunov.png.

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
METHODS = ("DP54", "DOP853")
TIGHT = IntegratorOptions(rtol=1e-12, atol=1e-14, event_tol=1e-13)


def _options(rtol: float, method: str) -> IntegratorOptions:
    return IntegratorOptions(rtol=rtol, atol=rtol / 100, event_tol=rtol / 10, method=method)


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
    for method in METHODS:
        for control in ("state", "tangent"):
            for rtol in RTOLS:

                def run(r=rtol, c=control, mt=method):
                    return lyapunov_spectrum(
                        model, y0, periods=periods, transient_periods=0, t0=t0,
                        options=_options(r, mt), n_blocks=4, tangent_error=c == "tangent",
                    )  # fmt: skip

                spectrum, cpu = _best_cpu(run)
                runs[method, control, rtol] = (spectrum, cpu)
    reference = runs["DOP853", "tangent", RTOLS[-1]][0].lambda1
    for (method, control, rtol), (spectrum, cpu) in runs.items():
        row = {
            "case": label,
            "method": method,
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


STYLE = {
    ("DP54", "state"): ("tab:blue", "o-"),
    ("DP54", "tangent"): ("tab:blue", "s--"),
    ("DOP853", "state"): ("tab:red", "o-"),
    ("DOP853", "tangent"): ("tab:red", "s--"),
}


def plot(rows: list[dict], path: Path) -> None:
    """lambda1's error against the tightest run over CPU s, a panel per case; the rtol of
    every point is written beside it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = list(dict.fromkeys(r["case"] for r in rows))
    fig, axes = plt.subplots(1, len(cases), figsize=(7 * len(cases), 5.5))
    for ax, case in zip(axes, cases):
        for (method, control), (color, style) in STYLE.items():
            pts = [
                (r["cpu_s"], r["error_vs_tightest"], r["rtol"])
                for r in rows
                if r["case"] == case and r["method"] == method and r["control"] == control
                and r["error_vs_tightest"] > 0
            ]  # fmt: skip
            if not pts:
                continue
            xs, ys, rtols = zip(*pts)
            label = f"{method}, " + ("state norm" if control == "state" else "state + tangent norm")
            ax.plot(xs, ys, style, color=color, alpha=0.8, label=label, ms=5)
            for x, y, rtol in zip(xs, ys, rtols):
                ax.annotate(f"{rtol:.0e}", (x, y), fontsize=6, color=color,
                            xytext=(3, 3), textcoords="offset points")  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU time [s] (best of 3)")
        ax.set_ylabel("|lambda1 - lambda1(DOP853, state + tangent, rtol 1e-13)|")
        ax.set_title(case, fontsize=10)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    # compile outside the timings (both methods, both controls)
    for method in METHODS:
        for flag in (False, True):
            lyapunov_spectrum(model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1), [0.0, 1.0],
                              periods=2, transient_periods=0, n_blocks=2, tangent_error=flag,
                              options=IntegratorOptions(method=method))  # fmt: skip
    rows = rows_for(model_a_case()) + rows_for(model_b_case())
    header = (
        f"{'case':<22} {'method':<7} {'control':<8} {'rtol':>7} {'lambda1':>17} "
        f"{'err (tightest)':>15} {'err (map)':>10} {'cpu s':>7}"
    )
    print(header)
    for r in rows:
        print(
            f"{r['case']:<22} {r['method']:<7} {r['control']:<8} {r['rtol']:7.0e} "
            f"{r['lambda1']:17.12f} {r['error_vs_tightest']:15.2e} {r['error_vs_map']:10.2e} "
            f"{r['cpu_s']:7.3f}"
        )
    RESULTS.mkdir(parents=True, exist_ok=True)
    with open(RESULTS / "work_precision_lyapunov.csv", "w", newline="", encoding="utf-8") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0]))
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{v:.15g}" if isinstance(v, float) else v) for k, v in r.items()})
    plot(rows, RESULTS / "work_precision_lyapunov.png")


if __name__ == "__main__":
    main()
