"""Work-precision of the analysis pipeline (issue 6): D2 error and verdict reliability
against cost.

    python benchmarks/work_precision_analysis.py              # ~15-25 min on 2 busy cores
    python benchmarks/work_precision_analysis.py --quick      # smoke test
    python benchmarks/work_precision_analysis.py --max-n 100000   # N sweep up to 1e5

Writes ``benchmarks/results/work_precision_analysis.csv`` (D2 sweeps),
``work_precision_analysis_surrogates.csv`` (verdict reliability),
``work_precision_analysis_stages.csv`` (stage timings of one 1e5-sample file) and
``work_precision_analysis.png``.

D2 sweeps: the x coordinate of the Hénon map (reference D2 = 1.22) and of the Lorenz flow
(dt = 0.01, reference 2.05; Grassberger & Procaccia 1983), several seeds (different
trajectories on the attractor), :func:`chaosmeas.analysis.analyse` with surrogates off.
One knob changes at a time from the default :class:`AnalysisConfig` at N = 5000: the
record length N,
the pairs per radius of the fixed-mass correlation sums (``pairs_per_radius``; None =
every pair counted exactly, O(N^2)), the number
of radii (``n_radii``) and the largest embedding dimension M (``max_dim``). The error is
the mean |D2 - reference| over the seeds; a run that reports no D2 counts as a miss.

Verdict reliability: the full pipeline (surrogates always on) over 6 seeds of a chaotic
series (Lorenz x, N = 3000) and of linear noise (AR(1), phi = 0.95, N = 3000) for 19, 39
and 99 surrogates: the fraction of correct verdicts, the fraction of rejected linear nulls
and the cost.

Costs are CPU seconds of this process (numba threads included): on 2 cores shared with
other jobs the wall clock mostly measures the scheduler (wall seconds are in the CSVs too).
Each point is one run per seed (the seeds already repeat the measurement); compare ratios
within one run of this script.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from chaosmeas.analysis import AnalysisConfig, analyse
from chaosmeas.datasets.reference_systems import ar1, henon, lorenz

RESULTS = Path(__file__).resolve().parent / "results"
REFERENCE_D2 = {"henon": 1.22, "lorenz": 2.05}
SURROGATE_N = 3000


def series(system: str, n: int, seed: int) -> np.ndarray:
    if system == "henon":
        return henon(n, seed=seed)[:, 0]
    if system == "lorenz":
        return lorenz(n, seed=seed)[:, 0]
    if system == "ar1":
        return ar1(n, 0.95, seed=seed)
    raise ValueError(system)


def measure(x: np.ndarray, config: AnalysisConfig):
    wall, cpu = time.perf_counter(), time.process_time()
    result = analyse(x, config=config)
    return result, time.process_time() - cpu, time.perf_counter() - wall


def sweep(system: str, knob: str, values, n: int, seeds, base: AnalysisConfig) -> list[dict]:
    rows = []
    for value in values:
        size = value if knob == "n" else n
        config = base if knob == "n" else replace(base, **{knob: value})
        errors, cpus, walls, found = [], [], [], 0
        for seed in seeds:
            result, cpu, wall = measure(series(system, size, seed), config)
            cpus.append(cpu)
            walls.append(wall)
            d2 = result.dimension.value
            if d2 is not None:
                found += 1
                errors.append(abs(d2 - REFERENCE_D2[system]))
        rows.append(
            {
                "system": system,
                "knob": knob,
                "value": "all" if value is None else value,
                "n": size,
                "seeds": len(seeds),
                "found": found,
                "mean_abs_error": float(np.mean(errors)) if errors else math.nan,
                "max_abs_error": float(np.max(errors)) if errors else math.nan,
                "cpu_seconds": float(np.mean(cpus)),
                "wall_seconds": float(np.mean(walls)),
            }
        )
        r = rows[-1]
        print(
            f"{system:7} {knob:11} {r['value']!s:>7} N={size:<7} D2 err "
            f"{r['mean_abs_error']:.3f} (max {r['max_abs_error']:.3f}, found {found}/"
            f"{len(seeds)}) cpu {r['cpu_seconds']:.2f} s",
            flush=True,
        )
    return rows


def surrogate_reliability(counts, seeds, n: int) -> list[dict]:
    expected = {"lorenz": "chaotic", "ar1": "noise"}
    rows = []
    for count in counts:
        for system, label in expected.items():
            correct, rejected, cpus, walls, verdicts = 0, 0, [], [], []
            for seed in seeds:
                config = AnalysisConfig(surrogates="always", n_surrogates=count, seed=seed)
                result, cpu, wall = measure(series(system, n, seed), config)
                cpus.append(cpu)
                walls.append(wall)
                verdicts.append(result.verdict.label)
                correct += result.verdict.label == label
                rejected += bool(result.surrogates and result.surrogates.rejected)
            rows.append(
                {
                    "n_surrogates": count,
                    "system": system,
                    "expected": label,
                    "n": n,
                    "seeds": len(seeds),
                    "correct_fraction": correct / len(seeds),
                    "rejected_fraction": rejected / len(seeds),
                    "verdicts": " ".join(verdicts),
                    "cpu_seconds": float(np.mean(cpus)),
                    "wall_seconds": float(np.mean(walls)),
                }
            )
            r = rows[-1]
            print(
                f"surrogates {count:3} {system:7} correct {r['correct_fraction']:.2f} rejected "
                f"{r['rejected_fraction']:.2f} cpu {r['cpu_seconds']:.2f} s [{r['verdicts']}]",
                flush=True,
            )
    return rows


def stage_timings(n: int) -> list[dict]:
    """analyse-file's stages on one n-sample CSV (Lorenz x at 100 Hz): read + pipeline."""
    from chaosmeas.io import read_series

    x = lorenz(n, seed=3)[:, 0]
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "lorenz.csv"
        np.savetxt(path, np.column_stack([np.arange(n) * 0.01, x]), delimiter=",",
                   header="t,x", comments="", fmt="%.10g")  # fmt: skip
        wall, cpu = time.perf_counter(), time.process_time()
        data = read_series(path, column="x")
        read_wall, read_cpu = time.perf_counter() - wall, time.process_time() - cpu
        result, cpu_total, wall_total = measure(data.values, AnalysisConfig())
    rows = [{"stage": "read", "wall_seconds": read_wall, "cpu_seconds": read_cpu}]
    rows += [{"stage": k, "wall_seconds": v, "cpu_seconds": ""} for k, v in result.timings.items()]
    rows.append({"stage": "analyse total", "wall_seconds": wall_total, "cpu_seconds": cpu_total})
    d = result.dimension
    print(f"stage timings, Lorenz x, N = {n}: verdict {result.verdict.label}, D2 = {d.value}")
    for r in rows:
        print(f"  {r['stage']:14} wall {r['wall_seconds']:8.2f} s  cpu {r['cpu_seconds']}")
    return rows


def write_csv(path: Path, rows: list[dict]) -> None:
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        for r in rows:
            writer.writerow({k: (f"{v:.4g}" if isinstance(v, float) else v) for k, v in r.items()})


def plot(rows: list[dict], surrogate_rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    knobs = ("n", "pairs_per_radius", "n_radii", "max_dim")
    titles = {
        "n": "record length N",
        "pairs_per_radius": "pairs per radius (None: all pairs)",
        "n_radii": "number of radii",
        "max_dim": "largest embedding dimension M",
    }
    fig, axes = plt.subplots(2, 3, figsize=(17, 10))
    for ax, knob in zip(axes.ravel(), knobs):
        for system, color in (("henon", "C0"), ("lorenz", "C3")):
            pts = [r for r in rows if r["system"] == system and r["knob"] == knob]
            pts = [r for r in pts if math.isfinite(r["mean_abs_error"])]
            if not pts:
                continue
            xs = [r["cpu_seconds"] for r in pts]
            ys = [max(r["mean_abs_error"], 1e-3) for r in pts]
            ax.plot(xs, ys, "o-", color=color, label=f"{system} (D2 ref {REFERENCE_D2[system]})")
            for r, x, y in zip(pts, xs, ys):
                ax.annotate(f"{r['value']}", (x, y), fontsize=7, textcoords="offset points",
                            xytext=(3, 3))  # fmt: skip
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("CPU seconds per analysis")
        ax.set_ylabel("mean |D2 - reference|")
        ax.set_title(f"D2 error vs cost: {titles[knob]}", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    ax = axes.ravel()[4]
    for system, marker in (("lorenz", "o"), ("ar1", "s")):
        pts = [r for r in surrogate_rows if r["system"] == system]
        ax.plot([r["cpu_seconds"] for r in pts], [r["correct_fraction"] for r in pts],
                marker + "-", label=f"{system}: correct verdict")  # fmt: skip
        for r in pts:
            ax.annotate(str(r["n_surrogates"]), (r["cpu_seconds"], r["correct_fraction"]),
                        fontsize=7, textcoords="offset points", xytext=(3, 3))  # fmt: skip
    ax.set_xscale("log")
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("CPU seconds per analysis (surrogates always on)")
    ax.set_ylabel("fraction of seeds with the right verdict")
    ax.set_title("verdict reliability vs number of surrogates", fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    axes.ravel()[5].axis("off")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few points, one seed")
    parser.add_argument("--max-n", type=int, default=30000, help="largest N of the N sweep")
    parser.add_argument("--seeds", type=int, default=2, help="seeds per D2 point")
    parser.add_argument("--stages-n", type=int, default=100000, help="N of the stage table")
    args = parser.parse_args(argv)
    RESULTS.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    base = AnalysisConfig(surrogates="never")
    if args.quick:
        seeds = (0,)
        sizes = (1000, 3000)
        n_knob = 3000
        pairs, radii, dims = (1000, None), (25, 100), (6, 10)
        counts, surrogate_seeds, stages_n = (19,), (0, 1), 5000
    else:
        seeds = tuple(range(args.seeds))
        sizes = tuple(n for n in (1000, 3000, 10000, 30000, 100000) if n <= args.max_n)
        n_knob = 5000
        pairs, radii, dims = (300, 1000, 5000, 20000, None), (13, 25, 50, 100, 200), (5, 7, 10, 12)
        counts, surrogate_seeds, stages_n = (19, 39, 99), tuple(range(6)), args.stages_n

    # warm up the compiled kernels outside the timings
    analyse(series("henon", 2000, 0), config=AnalysisConfig(surrogates="always"))

    rows: list[dict] = []
    for system in ("henon", "lorenz"):
        rows += sweep(system, "n", sizes, n_knob, seeds, base)
        rows += sweep(system, "pairs_per_radius", pairs, n_knob, seeds, base)
        rows += sweep(system, "n_radii", radii, n_knob, seeds, base)
        rows += sweep(system, "max_dim", dims, n_knob, seeds, base)
        write_csv(RESULTS / "work_precision_analysis.csv", rows)
    surrogate_rows = surrogate_reliability(counts, surrogate_seeds, SURROGATE_N)
    write_csv(RESULTS / "work_precision_analysis_surrogates.csv", surrogate_rows)
    plot(rows, surrogate_rows, RESULTS / "work_precision_analysis.png")
    stages = stage_timings(stages_n)
    write_csv(RESULTS / "work_precision_analysis_stages.csv", stages)
    print(f"total {time.perf_counter() - started:.0f} s wall; results in {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
