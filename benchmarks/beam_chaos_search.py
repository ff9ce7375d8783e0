"""Is beam C chaotic anywhere near the paper's figure 15 C (issue 14)? A bounded search.

    python benchmarks/beam_chaos_search.py [--confirm]

Over a grid of belt load F_N and belt speed v0, each point of the three-mode beam C model
(scene beam_c_fig15c_regular with F_N, v0 overridden): the period on the event section
after a 10 s transient (100 points), and lambda1 by two-trajectory divergence
(:func:`chaosmeas.datasets.synth.divergence_exponent`, 200 intervals of 0.05 s; the
saltation-matrix method collapses every direction of this model, see the report). With
``--confirm`` the positive points and the paper's setting are re-run over 40 s with three
estimator settings (interval 0.05 s x 800, 0.02 s x 1000, d0 = 1e-6). Uncertainty: twice
the standard error of 10 blocks, at least 1/duration; chaotic when lambda1 exceeds it
(else "not chaotic": lambda1 of an autonomous limit cycle is the 0 of the flow direction).
Writes benchmarks/results/beam_chaos_search.txt. About 1 CPU-minute in all.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from chaosmeas.datasets import synth
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.lyapunov import classify
from chaosmeas.sim.scene import load_scene

RESULTS = Path(__file__).parent / "results" / "beam_chaos_search.txt"
SCENE = "beam_c_fig15c_regular"
OPTIONS = IntegratorOptions(rtol=1e-9, atol=1e-12)  # those of the synthetic set
GRID_FN = (20.0, 35.0, 85.0, 150.0, 300.0)
GRID_V0 = (0.005, 0.014, 0.05, 0.143, 0.4)
CONFIRM = ((85.0, 0.143), (150.0, 0.143), (150.0, 0.014), (300.0, 0.005), (150.0, 0.4))


def _model(fn: float, v0: float):
    scene = load_scene(SCENE).with_overrides({"parameters.FN": fn, "parameters.v0": v0})
    return scene.build_model(), scene.y0


def grid_point(fn: float, v0: float) -> dict:
    start = time.process_time()
    model, y0 = _model(fn, v0)
    period, _ = synth.section_period(model, y0, 10.0, 100)
    warm = simulate(model, y0, 10.0, options=OPTIONS, log_events=False)
    lam, err = synth.divergence_exponent(model, warm.final_y, warm.final_t, 0.05, 200)
    return {"FN": fn, "v0": v0, "period": period, "lambda1": lam, "uncertainty": err,
            "verdict": "chaotic" if classify(lam, err) == "chaotic" else "not chaotic",
            "cpu_s": time.process_time() - start}  # fmt: skip


def confirm_point(fn: float, v0: float) -> dict:
    start = time.process_time()
    model, y0 = _model(fn, v0)
    period, _ = synth.section_period(model, y0, 20.0, 200)
    warm = simulate(model, y0, 20.0, options=OPTIONS, log_events=False)
    out = {"FN": fn, "v0": v0, "period": period}
    for label, interval, n, d0 in (("0.05 s x 800", 0.05, 800, 1e-8),
                                   ("0.02 s x 1000", 0.02, 1000, 1e-8),
                                   ("0.05 s x 400, d0 = 1e-6", 0.05, 400, 1e-6)):  # fmt: skip
        lam, err = synth.divergence_exponent(
            model, warm.final_y, warm.final_t, interval, n, d0=d0, seed=3
        )
        out[label] = (lam, err)
    out["cpu_s"] = time.process_time() - start
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--confirm", action="store_true")
    args = parser.parse_args()
    header = f"{'F_N/N':>6} {'v0/(m/s)':>9} {'period':>6} {'lambda1':>9} {'+-':>6}  verdict"
    lines = ["beam C (3 modes, law II): lambda1 by two-trajectory divergence, per second", header]
    for fn in GRID_FN:
        for v0 in GRID_V0:
            r = grid_point(fn, v0)
            lines.append(f"{fn:>6g} {v0:>9g} {r['period'] or '-':>6} {r['lambda1']:>9.2f} "
                         f"{r['uncertainty']:>6.2f}  {r['verdict']}")  # fmt: skip
            print(lines[-1], flush=True)
    if args.confirm:
        lines.append("confirmation over 40 s after a 20 s transient (lambda1 +- uncertainty):")
        for fn, v0 in CONFIRM:
            r = confirm_point(fn, v0)
            cells = "; ".join(f"{k}: {v[0]:.2f} +- {v[1]:.2f}" for k, v in r.items()
                              if isinstance(v, tuple))  # fmt: skip
            lines.append(f"F_N = {fn:g} N, v0 = {v0:g} m/s, period {r['period'] or '-'}: {cells}")
            print(lines[-1], flush=True)
    RESULTS.write_text("\n".join(lines) + "\n", encoding="utf-8")


if __name__ == "__main__":
    main()
