"""The experimentalist's toolbox against the correlation stage: CPU time and the values.

For Hénon x (maps: delay 1) and Lorenz x (dt = 0.01, delay 5 for the spectrum, the ACF
delay for the correlation sums) at N = 5000 and N = 20000, the CPU seconds of

* the correlation stage (correlation sums m = 1..10, the reference),
* Takens-Theiler D2 and K2 (from those sums), FNN and Cao (m = 1..10),
* RQA at a fixed recurrence rate of 5 % (m = 3), the block-averaged recurrence picture,
* simple and locally projective noise reduction (3 passes),
* the Lyapunov spectrum with its time-reversal check,

each also as a multiple of the correlation stage, with the value it found. Compilation is
done first on a short series. Prints the table and writes
benchmarks/results/bench_toolbox.txt.

    python benchmarks/bench_toolbox.py
    python benchmarks/bench_toolbox.py --figures   # the figures of docs/toolbox.md
    python benchmarks/bench_toolbox.py --e2        # Cao's E2 on the labelled set

The ``--e2`` table: max |1 - E2(d)|, d = 1..8, of the first 5000 samples of every CSV of
``data_synthetic/`` (delay chosen as in the analysis, its default Theiler window), by
label; written to benchmarks/results/bench_toolbox_e2.txt. It is the measurement behind a
verdict threshold for E2.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from chaosmeas.analysis.correlation import correlation_sum
from chaosmeas.analysis.delay import estimate_delay
from chaosmeas.analysis.embedding_dimension import cao, false_nearest_neighbours
from chaosmeas.analysis.entropy import correlation_entropy
from chaosmeas.analysis.lyapunov_spectrum import lyapunov_spectrum
from chaosmeas.analysis.noise_reduction import projective_noise_reduction, simple_noise_reduction
from chaosmeas.analysis.recurrence import recurrence_image, recurrence_quantification
from chaosmeas.analysis.takens import takens_theiler
from chaosmeas.datasets.reference_systems import henon, lorenz

RESULTS = Path(__file__).parent / "results"
FIGURES = Path(__file__).parent.parent / "docs" / "figures"


def _cpu(func):
    start = time.process_time()
    value = func()
    return value, time.process_time() - start


def _fmt(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    return np.array2string(np.asarray(value), precision=3, separator=", ")


def case(name: str, n: int) -> list[tuple[str, float, str]]:
    if name == "henon":
        x = henon(n, seed=1)[:, 0]
        delay, r_max, dt, nr, ly = 1, 0.5, None, {}, {"dimension": 2}
        theiler = 0
    else:
        x = lorenz(n, dt=0.01, seed=1)[:, 0]
        delay, r_max, dt = int(estimate_delay(x).samples), 15.0, 0.01
        nr = {"dimension": 15, "manifold_dimension": 3, "neighbours": 40, "theiler": 15}
        ly = {"dimension": 3, "delay": 5, "evolve": 5, "sampling_interval": dt}
        theiler = delay
    rows = []
    cs, t_cs = _cpu(lambda: correlation_sum(x, range(1, 11), delay, r_max=r_max))
    rows.append(("correlation sums m=1..10", t_cs, f"{cs.n_vectors} vectors"))
    tt, t = _cpu(lambda: takens_theiler(cs))
    rows.append(("Takens-Theiler D2", t, f"{_fmt(tt.value)} +- {_fmt(tt.uncertainty)}"))
    k2, t = _cpu(lambda: correlation_entropy(cs, None if dt is None else 1 / dt))
    rows.append(("K2", t, f"{_fmt(k2.value)} +- {_fmt(k2.uncertainty)} {k2.unit}"))
    fnn, t = _cpu(lambda: false_nearest_neighbours(x, 10, delay, theiler=theiler))
    rows.append(("FNN m=1..10", t, f"m = {fnn.embedding_dimension}"))
    c, t = _cpu(lambda: cao(x, 10, delay, theiler=theiler))
    rows.append(("Cao E1/E2 m=1..10", t, f"m = {c.embedding_dimension}"))
    rqa, t = _cpu(lambda: recurrence_quantification(x, 3, delay, recurrence_rate=0.05))
    rows.append(
        ("RQA (RR 5 %, m=3)", t, f"DET {rqa.determinism:.3f} L {rqa.mean_diagonal_line:.2f}")
    )
    img, t = _cpu(lambda: recurrence_image(x, 3, delay, radius=rqa.radius))
    rows.append(("recurrence picture", t, f"block {img.block}"))
    s, t = _cpu(lambda: simple_noise_reduction(x, delay=1, theiler=nr.get("theiler", 0)))
    rows.append(("simple noise reduction", t, f"noise {s.noise_before:.3f}"))
    p, t = _cpu(lambda: projective_noise_reduction(x, **nr))
    rows.append(("projective noise reduction", t, f"noise {p.noise_before:.3f}"))
    spec, t = _cpu(lambda: lyapunov_spectrum(x, **ly))
    rows.append(
        (
            "Lyapunov spectrum (+ reversal)",
            t,
            f"{_fmt(spec.exponents)} D_KY {spec.kaplan_yorke:.3f}",
        )
    )
    return rows


def main() -> None:
    # compile every numba kernel once
    warm = henon(600, seed=2)[:, 0]
    correlation_sum(warm, range(1, 4), 1, r_max=0.5)
    recurrence_quantification(warm, 2, 1, radius=0.1)
    recurrence_image(warm, 2, 1, radius=0.1)
    lines = ["toolbox CPU seconds against the correlation stage (process_time, 1 core)"]
    for name in ("henon", "lorenz"):
        for n in (5000, 20000):
            rows = case(name, n)
            base = rows[0][1]
            lines.append("")
            lines.append(f"{name} x, N = {n}")
            lines.append(f"  {'method':<32} {'cpu s':>8} {'x corr':>7}  value")
            for what, t, value in rows:
                lines.append(f"  {what:<32} {t:8.2f} {t / base:7.2f}  {value}")
            print("\n".join(lines[-(len(rows) + 2) :]), flush=True)
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_toolbox.txt").write_text("\n".join(lines) + "\n")


def figures() -> None:
    """docs/figures/toolbox_{recurrence,denoise,embedding}.png."""
    from matplotlib.figure import Figure

    from chaosmeas.analysis.noise_reduction import noise_level
    from chaosmeas.analysis.recurrence import plot_recurrence
    from chaosmeas.datasets.reference_systems import add_observational_noise, white_noise

    FIGURES.mkdir(parents=True, exist_ok=True)
    t = np.arange(3000)
    cases = [
        ("sine (m=3, T=9)", np.sin(2 * np.pi * t / 37.3), 9),
        ("Henon x (m=3, T=1)", henon(3000, seed=1)[:, 0], 1),
        ("white noise (m=3, T=1)", white_noise(3000, seed=1), 1),
    ]
    fig = Figure(figsize=(12, 4.2), layout="constrained")
    for ax, (title, x, delay) in zip(fig.subplots(1, 3), cases, strict=True):
        rqa = recurrence_quantification(x, 3, delay, recurrence_rate=0.05)
        picture = recurrence_image(x, 3, delay, radius=rqa.radius, max_points=600)
        plot_recurrence(picture, ax)
        ax.set_title(
            f"{title}\nRR 5 %: DET {rqa.determinism:.2f}, L {rqa.mean_diagonal_line:.1f}, "
            f"LAM {rqa.laminarity:.2f}; block {picture.block}",
            fontsize=9,
        )
    fig.savefig(FIGURES / "toolbox_recurrence.png", dpi=110)

    clean = henon(5000, seed=1)[:, 0]
    noisy = add_observational_noise(clean, 0.05, 11)
    cleaned = projective_noise_reduction(noisy).cleaned
    fig = Figure(figsize=(12, 4.2), layout="constrained")
    for ax, (title, x) in zip(
        fig.subplots(1, 3),
        [("clean", clean), ("5 % noise", noisy), ("after projective reduction", cleaned)],
        strict=True,
    ):
        err = np.sqrt(np.mean((x - clean) ** 2)) / np.std(clean)
        ax.plot(x[:-1], x[1:], ",k")
        ax.set_title(
            f"Henon {title}\ndistance to clean {err:.3f}, noise level {noise_level(x):.3f}",
            fontsize=9,
        )
        ax.set_xlabel("x_n")
        ax.set_ylabel("x_(n+1)")
    fig.savefig(FIGURES / "toolbox_denoise.png", dpi=110)

    series = [
        ("Henon x", henon(5000, seed=1)[:, 0], 1, 0),
        ("Lorenz x", lorenz(5000, seed=1)[:, 0], 17, 34),
        ("white noise", white_noise(5000, seed=1), 1, 0),
    ]
    fig = Figure(figsize=(12, 4.2), layout="constrained")
    ax_fnn, ax_e1, ax_e2 = fig.subplots(1, 3)
    for name, x, delay, theiler in series:
        fnn = false_nearest_neighbours(x, 8, delay, theiler=theiler)
        c = cao(x, 8, delay, theiler=theiler)
        ax_fnn.semilogy(fnn.dimensions, np.maximum(fnn.fraction, 1e-4), "o-", label=name)
        ax_e1.plot(c.dimensions, c.E1, "o-", label=name)
        ax_e2.plot(c.dimensions, c.E2, "o-", label=name)
    ax_fnn.axhline(0.01, color="grey", lw=0.8)
    for ax, label in ((ax_fnn, "FNN fraction"), (ax_e1, "Cao E1"), (ax_e2, "Cao E2")):
        ax.set_xlabel("embedding dimension m")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
    fig.savefig(FIGURES / "toolbox_embedding.png", dpi=110)


def e2_table() -> None:
    import csv

    from chaosmeas.analysis.correlation import default_theiler
    from chaosmeas.io import read_series

    folder = Path(__file__).parent.parent / "data_synthetic"
    with open(folder / "manifest.csv", newline="", encoding="utf-8") as stream:
        rows = [r for r in csv.DictReader(stream) if r["file"].endswith(".csv")]
    found = []
    for row in rows:
        x = read_series(folder / row["file"]).values[:5000]
        delay = int(estimate_delay(x).samples)
        c = cao(x, 8, delay, theiler=default_theiler(delay))
        found.append((row["label"], c.e2_deviation, float(row["noise_level"]), row["file"]))
    found.sort()
    lines = ["Cao E2 deviation max |1 - E2(d)|, d = 1..8, first 5000 samples, data_synthetic/"]
    lines.append(f"{'label':<8} {'E2 dev':>7} {'noise':>6}  file")
    lines += [f"{lab:<8} {dev:7.3f} {noise:6.2f}  {name}" for lab, dev, noise, name in found]
    lines.append("")
    for label in ("noise", "regular", "chaotic"):
        devs = [dev for lab, dev, _, _ in found if lab == label]
        lines.append(f"{label:<8} n = {len(devs):2d}  min {min(devs):.3f}  max {max(devs):.3f}")
    print("\n".join(lines))
    RESULTS.mkdir(exist_ok=True)
    (RESULTS / "bench_toolbox_e2.txt").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    if "--figures" in sys.argv[1:]:
        figures()
    elif "--e2" in sys.argv[1:]:
        e2_table()
    else:
        main()
