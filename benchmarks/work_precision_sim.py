"""Work-precision diagram of the stick-slip simulator (issue 6): error against wall time.

    python benchmarks/work_precision_sim.py            # full run, ~5-8 min on 2 busy cores
    python benchmarks/work_precision_sim.py --quick    # a few points per method (smoke test)

Writes ``benchmarks/results/work_precision_sim.csv`` (one row per run),
``work_precision_sim_reference.csv`` (engine at rtol 1e-13 against scipy DOP853) and
``work_precision_sim.png``.

Cases (Popp & Stelter 1990, paper parameters, law II): model A at eta = 1.5 and 2.3, which
lock onto period-2 and period-3 orbits (checked below with the section's period); model A
at eta = 2.1625, the paper's "chaotic" figure 9, which is not locked (no period <= 50) but
does not separate either (lambda1 ~ -0.003 per period in benchmarks/results/
lyapunov_scan_focus.csv), so it is scored like the locked cases; and, as the chaotic case
where trajectories do separate, model B at D = 0.04 (lambda1 ~ +0.02, same file), on its
event section (stick -> slip of mass 2). Every model A method starts from the same state
on the attractor (a section point after 1000 forcing periods at reference accuracy) and
integrates 100 forcing periods; model B runs 150 section crossings after 200 settling
ones, with the engine only (the comparison solvers implement model A). Errors, against
our engine at rtol = 1e-13:

* section: the largest max-norm distance of the 100 stroboscopic points (eta tau = 0 mod
  2 pi) from the reference's;
* events: the largest error in the times of the stick/slip transitions (when the method
  found the same number of transitions; a different count is reported as such);
* chaotic case (model B): the section error over the first 10 crossings, before the
  trajectories separate, and the crossing at which the distance first exceeds 0.1.

Timings are CPU seconds of this process for the 100 periods (wall seconds are in the CSV
too), the minimum of 3 repeats for runs shorter than 2 s (one run otherwise), compiled
code warmed up first. The machine is shared (2 cores, often 4-8 runnable jobs), so the wall
clock mostly measures the scheduler; compare methods within one run of this script.
Smoothed-friction runs are capped at ``--budget`` wall seconds; a capped run's time is
extrapolated to 100 periods from the periods it reached (open markers in the figure).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

import reference_solvers as ref_solvers

from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.period import detect_period
from chaosmeas.sim.scene import load_scene

RESULTS = Path(__file__).resolve().parent / "results"
PERIODS = 100
TRANSIENT_PERIODS = 1000
REFERENCE = IntegratorOptions(rtol=1e-13, atol=1e-15, event_tol=1e-14)
LOCKED_ETAS = (1.5, 2.3)
UNLOCKED_ETA = 2.1625
CHAOTIC = "B, D=0.04"
CHAOTIC_D = 0.04
CHAOTIC_SETTLE = 200
CHAOTIC_CROSSINGS = 150
# distance at which a chaotic run counts as separated from the reference
SEPARATED = 0.1
FIRST_CROSSINGS = 10


@dataclass(frozen=True)
class Case:
    """One model A case: the start state on the attractor and the reference run."""

    eta: float | str
    model: object
    t0: float
    y0: np.ndarray
    t_end: float
    section_y: np.ndarray
    event_t: np.ndarray
    period: int | None


def make_case(eta: float) -> Case:
    scene = load_scene("model_a").with_overrides({"eta": eta})
    model = scene.build_model()
    period_t = 2 * math.pi / eta
    settle = simulate(
        model, scene.y0, TRANSIENT_PERIODS * period_t + 1e-9, options=REFERENCE,
        section_phase=0.0, transient=TRANSIENT_PERIODS - 1, log_events=False,
    )  # fmt: skip
    t0, y0 = float(settle.section_t[-1]), settle.section_y[-1].copy()
    t_end = t0 + PERIODS * period_t + 1e-9
    run = simulate(model, y0, t_end, t0=t0, options=REFERENCE, section_phase=0.0)
    keep = run.section_t > t0 + 1e-9
    points = run.section_y[keep]
    return Case(eta, model, t0, y0, t_end, points, run.events.t.copy(), detect_period(points, 50))


def make_chaotic_case() -> Case:
    """Model B at D = 0.04 on its event section, after CHAOTIC_SETTLE crossings."""
    scene = load_scene("model_b").with_overrides({"D": CHAOTIC_D})
    model = scene.build_model()
    settle = simulate(
        model, scene.y0, 1e7, options=REFERENCE, section_target=CHAOTIC_SETTLE, log_events=False
    )
    t0, y0 = float(settle.section_t[-1]), settle.section_y[-1].copy()
    run = simulate(model, y0, 1e7, t0=t0, options=REFERENCE, section_target=CHAOTIC_CROSSINGS)
    return Case(CHAOTIC, model, t0, y0, run.final_t, run.section_y, run.events.t.copy(), None)


def timed(fn, *, repeats: int = 3, long_run: float = 2.0):
    """(result, (min CPU seconds, min wall seconds), repeats used).

    CPU time of this process is the cost measure: on 2 cores shared with other jobs the
    wall clock mostly measures the scheduler (wall times are kept in the table too).
    Only runs shorter than ``long_run`` CPU seconds are repeated.
    """
    best_cpu = best_wall = math.inf
    result = None
    used = 0
    while used < repeats:
        wall, cpu = time.perf_counter(), time.process_time()
        out = fn()
        best_cpu = min(best_cpu, time.process_time() - cpu)
        best_wall = min(best_wall, time.perf_counter() - wall)
        result = out if result is None else result
        used += 1
        if best_cpu >= long_run:
            break
    return result, (best_cpu, best_wall), used


def section_error(points: np.ndarray, reference: np.ndarray, first: int | None = None) -> float:
    n = min(len(points), len(reference) if first is None else first)
    if n == 0:
        return math.nan
    return float(np.max(np.abs(points[:n] - reference[:n])))


def separation_period(points: np.ndarray, reference: np.ndarray) -> int | None:
    n = min(len(points), len(reference))
    far = np.nonzero(np.max(np.abs(points[:n] - reference[:n]), axis=1) > SEPARATED)[0]
    return int(far[0]) + 1 if far.size else None


def event_error(times: np.ndarray, reference: np.ndarray) -> float:
    if len(times) != len(reference):
        return math.nan
    return float(np.max(np.abs(times - reference))) if len(times) else math.nan


def row(case: Case, method: str, setting: str, seconds, repeats: int, points, events,
        *, n_rhs: int | None = None, finished: bool = True, note: str = "") -> dict:  # fmt: skip
    chaotic = case.eta == CHAOTIC
    cpu, wall = seconds
    out = {
        "eta": case.eta,
        "method": method,
        "setting": setting,
        "seconds": cpu,
        "wall_seconds": wall,
        "repeats": repeats,
        "n_rhs": n_rhs if n_rhs is not None else "",
        "n_points": len(points),
        "section_error": section_error(
            points, case.section_y, FIRST_CROSSINGS if chaotic else None
        ),
        "event_time_error": event_error(events, case.event_t) if events is not None else math.nan,
        "n_events": len(events) if events is not None else "",
        "reference_events": len(case.event_t),
        "separation_period": (separation_period(points, case.section_y) or "") if chaotic else "",
        "finished": finished,
        "note": note,
    }
    if not finished and len(points):
        # a capped run: its cost for 100 periods extrapolated from the periods it reached
        scale = (CHAOTIC_CROSSINGS if chaotic else PERIODS) / len(points)
        out["seconds"] = cpu * scale
        out["wall_seconds"] = wall * scale
        out["note"] = (note + " capped; time extrapolated from "
                       f"{len(points)} periods").strip()  # fmt: skip
    return out


# the engine's two Runge-Kutta methods (IntegratorOptions.method), by their labels
ENGINE_METHODS = {"DP54": "engine DP5 (events)", "DOP853": "engine DOP853 (events)"}


def engine_runs(case: Case, rtols, method: str = "DP54") -> list[dict]:
    rows = []
    for rtol in rtols:
        options = IntegratorOptions(rtol=rtol, atol=rtol * 1e-2, method=method)

        section = {} if case.eta == CHAOTIC else {"section_phase": 0.0}

        def run(options=options, section=section):
            return simulate(case.model, case.y0, case.t_end, t0=case.t0, options=options, **section)

        result, seconds, used = timed(run)
        points = result.section_y[result.section_t > case.t0 + 1e-9]
        if case.eta == CHAOTIC:
            # the event section includes the breakaway at t0 itself only if it recurs
            points = result.section_y
        # DP5(4): 6 new stages per attempt (FSAL); DOP853: 11 per attempt, 4 more (the
        # last stage and the dense output's 3) per accepted step
        accepted = result.n_steps - result.n_rejected
        n_rhs = 6 * result.n_steps if method == "DP54" else 11 * result.n_steps + 4 * accepted
        rows.append(
            row(
                case,
                ENGINE_METHODS[method],
                f"rtol={rtol:.0e}",
                seconds,
                used,
                points,
                result.events.t,
                n_rhs=n_rhs,
            )
        )
    return rows


def rk4_runs(case: Case, steps) -> list[dict]:
    rows = []
    for h in steps:
        result, seconds, used = timed(
            lambda h=h: ref_solvers.rk4_event_bisection(case.model, case.t0, case.y0, case.t_end, h)
        )
        rows.append(
            row(
                case,
                "RK4 fixed step + bisection",
                f"h={h:g}",
                seconds,
                used,
                result.section_y,
                result.event_t,
                n_rhs=result.n_rhs,
            )
        )
    return rows


def scipy_event_runs(case: Case, methods, rtols, budget: float) -> list[dict]:
    rows = []
    for method in methods:
        for rtol in rtols:
            result, seconds, used = timed(
                lambda method=method, rtol=rtol: ref_solvers.scipy_event_driven(
                    case.model,
                    case.t0,
                    case.y0,
                    case.t_end,
                    method=method,
                    rtol=rtol,
                    atol=rtol * 1e-2,
                    budget_s=budget,
                )
            )
            rows.append(
                row(
                    case,
                    f"scipy {method} (events)",
                    f"rtol={rtol:.0e}",
                    seconds,
                    used,
                    result.section_y,
                    result.event_t,
                    n_rhs=result.n_rhs,
                    finished=result.finished,
                )
            )
    return rows


def smoothed_runs(case: Case, solvers, epsilons, rtols, budget: float, smoothing="arctan"):
    rows = []
    for method in solvers:
        for rtol in rtols:
            hopeless = False
            for eps in epsilons:
                label = f"smoothed {smoothing} {method}"
                setting = f"eps={eps:.0e} rtol={rtol:.0e}"
                if hopeless:
                    rows.append(
                        row(
                            case,
                            label,
                            setting,
                            (math.nan, math.nan),
                            0,
                            np.empty((0, 2)),
                            None,
                            finished=False,
                            note="skipped: capped at a smaller eps",
                        )
                    )
                    continue
                result, seconds, used = timed(
                    lambda method=method, rtol=rtol, eps=eps: ref_solvers.scipy_smoothed(
                        case.model,
                        case.t0,
                        case.y0,
                        case.t_end,
                        eps=eps,
                        method=method,
                        rtol=rtol,
                        atol=rtol * 1e-2,
                        smoothing=smoothing,
                        budget_s=budget,
                    ),
                    long_run=0.5,
                )
                rows.append(
                    row(
                        case,
                        label,
                        setting,
                        seconds,
                        used,
                        result.section_y,
                        None,
                        n_rhs=result.n_rhs,
                        finished=result.finished,
                    )
                )
                # a run that reached less than 5 periods in its budget: larger eps is stiffer
                hopeless = not result.finished and len(result.section_y) < 5
    return rows


def reference_check(case: Case) -> dict:
    """Our engine at rtol 1e-13 against scipy DOP853 event-driven at the same tolerance."""
    run = ref_solvers.scipy_event_driven(
        case.model, case.t0, case.y0, case.t_end, method="DOP853",
        rtol=REFERENCE.rtol, atol=REFERENCE.atol,
    )  # fmt: skip
    return {
        "eta": case.eta,
        "period": case.period or "none <= 50",
        "section_difference": section_error(run.section_y, case.section_y),
        "event_time_difference": event_error(run.event_t, case.event_t),
        "n_events": len(case.event_t),
        "scipy_n_events": len(run.event_t),
        "separation_period": separation_period(run.section_y, case.section_y) or "",
        "scipy_seconds": run.seconds,
    }


def write_csv(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})


_STYLE = {
    "engine DOP853": ("C9", "*", "-"),
    "engine": ("C0", "o", "-"),
    "RK4": ("C1", "s", "-"),
    "scipy DOP853": ("C2", "^", "-"),
    "scipy RK45": ("C2", "v", "--"),
    "smoothed arctan Radau": ("C3", "D", ":"),
    "smoothed arctan BDF": ("C4", "D", ":"),
    "smoothed arctan LSODA": ("C5", "D", ":"),
    "smoothed arctan RK45": ("C6", "x", ":"),
    "smoothed arctan DOP853": ("C7", "x", ":"),
    "smoothed tanh LSODA": ("C8", "P", ":"),
}


def _style(method: str):
    for key, value in _STYLE.items():
        if method.startswith(key):
            return value
    return ("k", ".", "-")


def plot(rows: list[dict], floors: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(18, 10))
    panels = [
        (axes[0, 0], 1.5, "section_error", "model A, eta = 1.5 (period 2): section points"),
        (axes[0, 1], 2.3, "section_error", "model A, eta = 2.3 (period 3): section points"),
        (axes[0, 2], None, "event_time_error", "model A: stick/slip transition times"),
        (axes[1, 0], UNLOCKED_ETA, "section_error",
         f"model A, eta = {UNLOCKED_ETA} (not locked): section points"),
        (axes[1, 1], CHAOTIC, "section_error",
         f"model {CHAOTIC} (chaotic): first {FIRST_CROSSINGS} event-section points"),
    ]  # fmt: skip
    axes[1, 2].axis("off")
    for ax, eta, key, title in panels:
        groups: dict[tuple, list] = {}
        for r in rows:
            if eta is not None and r["eta"] != eta:
                continue
            if eta is None and r["eta"] not in LOCKED_ETAS:
                continue
            value, seconds = r[key], r["seconds"]
            if not (isinstance(value, float) and math.isfinite(value) and value > 0):
                continue
            if not math.isfinite(seconds):
                continue
            method = r["method"]
            if r["method"].startswith("smoothed"):
                # one line per solver and tolerance: the eps sweep
                method += " " + r["setting"].split()[1]
            label = method if eta is not None else f"{method}, eta = {r['eta']}"
            groups.setdefault((label, r["method"]), []).append((seconds, value, r["finished"]))
        for (label, method), pts in groups.items():
            color, marker, line = _style(method)
            if eta is None and "2.3" in label:
                line = "--"
            pts.sort()
            xs, ys, done = zip(*pts)
            ax.plot(xs, ys, line, color=color, alpha=0.8, label=label)
            for x, y, d in zip(xs, ys, done):
                ax.plot(x, y, marker, color=color, mfc=color if d else "none", ms=6)
        if eta == 1.5:
            for eps, floor in floors.items():
                ax.axhline(floor, color="grey", lw=0.8, ls="-.")
                ax.text(ax.get_xlim()[0] if False else 1e-3, floor * 1.15,
                        f"smoothing floor eps={eps:.0e}", fontsize=7, color="grey")  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(
            "CPU time [s] for "
            + (f"{CHAOTIC_CROSSINGS} crossings" if eta == CHAOTIC else f"{PERIODS} forcing periods")
        )
        ax.set_ylabel("max error" + (" [time units]" if key == "event_time_error" else ""))
        ax.set_title(title, fontsize=10)
        ax.grid(True, which="major", alpha=0.3)
        ax.legend(fontsize=6, loc="best")
    fig.suptitle(
        "Model A (Popp & Stelter 1990): work-precision, reference = engine at rtol 1e-13 "
        "(open markers: runs capped by their time budget, time extrapolated)",
        fontsize=10,
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few points per method")
    parser.add_argument("--budget", type=float, default=4.0, help="seconds per capped run")
    args = parser.parse_args(argv)
    RESULTS.mkdir(parents=True, exist_ok=True)

    if args.quick:
        rtols = (1e-4, 1e-8, 1e-12)
        steps = (0.03, 0.003)
        event_rtols = (1e-6, 1e-10)
        event_methods = ("DOP853",)
        epsilons = (1e2, 1e4)
        smooth_solvers = ("LSODA", "Radau")
        smooth_rtols = (1e-8,)
    else:
        rtols = tuple(10.0**-k for k in range(4, 13))
        steps = (0.1, 0.03, 0.01, 0.003, 0.001, 0.0003)
        event_rtols = (1e-4, 1e-6, 1e-8, 1e-10, 1e-12)
        event_methods = ("DOP853", "RK45")
        epsilons = (1e2, 1e3, 1e4, 1e5, 1e6)
        smooth_solvers = ("Radau", "BDF", "LSODA", "RK45", "DOP853")
        smooth_rtols = (1e-6, 1e-9)

    started = time.perf_counter()
    cases = {eta: make_case(eta) for eta in (*LOCKED_ETAS, UNLOCKED_ETA)}
    checks = [reference_check(case) for case in cases.values()]
    chaotic = make_chaotic_case()
    # the chaotic reference's own horizon: the engine at 1e-12 against 1e-13
    near = simulate(
        chaotic.model, chaotic.y0, chaotic.t_end, t0=chaotic.t0,
        options=IntegratorOptions(rtol=1e-12, atol=1e-14, event_tol=1e-14),
    )  # fmt: skip
    checks.append({
        "eta": CHAOTIC, "period": "chaotic", "section_difference":
        section_error(near.section_y, chaotic.section_y, FIRST_CROSSINGS),
        "event_time_difference": math.nan, "n_events": len(chaotic.event_t),
        "scipy_n_events": "", "separation_period":
        separation_period(near.section_y, chaotic.section_y) or "", "scipy_seconds": "",
        "note": "no independent solver for model B: engine rtol 1e-12 vs 1e-13",
    })  # fmt: skip
    for c in checks[:-1]:
        c["note"] = "engine rtol 1e-13 vs scipy DOP853 event-driven rtol 1e-13"
    for c in checks:
        print(
            f"reference {c['eta']}: period {c['period']}; {c['note']}: section "
            f"{c['section_difference']:.2e}, event times "
            f"{c['event_time_difference']:.2e} ({c['n_events']} vs {c['scipy_n_events']} "
            f"transitions)"
            + (
                f", separate after {c['separation_period']} section points"
                if c["separation_period"]
                else ""
            )
        )
    write_csv(RESULTS / "work_precision_sim_reference.csv", checks)

    # warm the compiled kernels (engine and RK4) outside the timings
    warm = cases[LOCKED_ETAS[0]]
    for method in ENGINE_METHODS:
        simulate(
            warm.model, warm.y0, warm.t0 + 1.0, t0=warm.t0, section_phase=0.0,
            options=IntegratorOptions(method=method),
        )  # fmt: skip
    ref_solvers.rk4_event_bisection(warm.model, warm.t0, warm.y0, warm.t0 + 1.0, 0.01)

    rows: list[dict] = []
    for eta, case in cases.items():
        for method in ENGINE_METHODS:
            rows += engine_runs(case, rtols, method)
        rows += rk4_runs(case, steps)
        methods = event_methods if eta in LOCKED_ETAS else event_methods[:1]
        rows += scipy_event_runs(case, methods, event_rtols, budget=4 * args.budget)
        print(f"eta={eta}: {len(rows)} runs so far, {time.perf_counter() - started:.0f} s")
    for method in ENGINE_METHODS:
        rows += engine_runs(chaotic, rtols, method)
    smooth_case = cases[LOCKED_ETAS[0]]
    rows += smoothed_runs(smooth_case, smooth_solvers, epsilons, smooth_rtols, args.budget)
    rows += smoothed_runs(
        smooth_case, ("LSODA",), epsilons[:3], (1e-9,), args.budget, smoothing="tanh"
    )
    write_csv(RESULTS / "work_precision_sim.csv", rows)

    floors = {}
    for r in rows:
        if r["method"].startswith("smoothed arctan") and isinstance(r["section_error"], float):
            eps = float(r["setting"].split()[0].split("=")[1])
            if math.isfinite(r["section_error"]):
                floors[eps] = min(floors.get(eps, math.inf), r["section_error"])
    plot(rows, floors, RESULTS / "work_precision_sim.png")

    print(f"\n{'eta':>6} {'method':<30} {'setting':<22} {'time[s]':>9} {'section':>9} "
          f"{'events':>9} {'sep':>4} note")  # fmt: skip
    for r in rows:
        print(
            f"{r['eta']:>6} {r['method']:<30} {r['setting']:<22} {r['seconds']:>9.3g} "
            f"{r['section_error']:>9.2e} {r['event_time_error']:>9.2e} "
            f"{r['separation_period']!s:>4} {r['note']}"
        )
    print("\nsmoothing floor (best section error over all solvers, eta = 1.5):")
    for eps, floor in sorted(floors.items()):
        print(f"  eps = {eps:.0e}: {floor:.3g}")
    print(f"total {time.perf_counter() - started:.0f} s; results in {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
