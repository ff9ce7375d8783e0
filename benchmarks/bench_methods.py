"""DP5(4) against DOP853 at the default tolerances (issue 16: the default is whichever is
cheaper there): python benchmarks/bench_methods.py [--repeats 3]

Writes ``benchmarks/results/bench_methods.txt``. Two parts, each method with the options
the user gets (only ``method`` changed):

1. the 11 bundled scenes (chaosmeas/scenes/*.toml) run as ``chaosmeas simulate`` runs them
   (:func:`chaosmeas.sim.protocols.record`: the scene's transient, duration, sample rate,
   section and [integrator] keys, else the :class:`IntegratorOptions` defaults, rtol
   1e-10): CPU seconds (best of ``--repeats``, compiled kernels warmed up first), step
   attempts and rejections, and the error against a tight reference (DP5(4), rtol
   1e-13, atol 1e-15, event_tol 1e-14): the largest max-norm distance of the recorded
   samples, relative to the largest |state|, and the largest event-time error when both
   runs have the same events. ``ref`` is the same distance between the tight DP5(4) and a
   tight DOP853 run (how far the reference itself is to be trusted);
2. the labelled set's generators at their own options (``_OPTIONS`` of
   chaosmeas/datasets/synth.py and ``OPTIONS`` of chaosmeas/datasets/sections.py, rtol
   1e-9): the noise-free series of every simulated generator (small size, 5000 samples;
   for the beam and the plate the simulated states before the sensor chain, whose ADC
   would hide the differences) and the 3000 section points of the sections part, CPU,
   attempts and rejections summed over the generator's engine runs, and the error
   against the same generator at rtol 1e-12 (atol 1e-14, event_tol 1e-13).

The error of a chaotic run (labelled so in data_synthetic/manifest.csv) after a long
transient is the size of the attractor, not the integrator's: those rows are marked.
``attempts`` counts every step attempt (Trajectory.n_steps), ``rejected`` those rejected.
CPU time is the measure (2 shared cores); compare the methods within one run of this
script.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

import chaosmeas
from chaosmeas.datasets import sections, synth
from chaosmeas.sim import engine, protocols
from chaosmeas.sim.engine import IntegratorOptions
from chaosmeas.sim.scene import bundled_scenes, load_scene

METHODS = ("DP54", "DOP853")
TIGHT = {"rtol": 1e-13, "atol": 1e-15, "event_tol": 1e-14}
TIGHT_SET = {"rtol": 1e-12, "atol": 1e-14, "event_tol": 1e-13}
RESULTS = Path(__file__).resolve().parent / "results"


class _Counter:
    """Wraps :func:`chaosmeas.sim.engine.simulate` where the set and the protocols call
    it, summing accepted steps and rejected attempts of every run."""

    def __init__(self) -> None:
        self.steps = 0
        self.rejected = 0
        self._simulate = engine.simulate
        self._modules = (synth, sections, protocols)

    def __call__(self, *args, **kwargs):
        run = self._simulate(*args, **kwargs)
        self.steps += run.n_steps
        self.rejected += run.n_rejected
        return run

    def __enter__(self):
        for module in self._modules:
            module.simulate = self
        return self

    def __exit__(self, *exc) -> None:
        for module in self._modules:
            module.simulate = self._simulate


def _best_cpu(work, repeats: int):
    """(best CPU seconds, result, steps, rejected) of ``repeats`` calls of work()."""
    best = math.inf
    for _ in range(repeats):
        with _Counter() as counter:
            cpu = time.process_time()
            result = work()
            best = min(best, time.process_time() - cpu)
    return best, result, counter.steps, counter.rejected


def _scene_run(scene, options):
    model = scene.build_model()
    settings = scene.simulation
    return protocols.record(
        model, scene.y0, settings.duration, sample_rate=settings.sample_rate,
        transient_time=settings.transient, section=scene.section, options=options,
    )  # fmt: skip


def _relative_distance(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return math.nan
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def _event_error(run, reference) -> str:
    a, b = run.trajectory.events, reference.trajectory.events
    if len(a) != len(b) or not np.array_equal(a.mode_to, b.mode_to):
        return f"events {len(a)} vs {len(b)}"
    if len(a) == 0:
        return "no events"
    return f"{np.abs(a.t - b.t).max():.1e}"


def scenes_part(say, repeats: int) -> dict[str, float]:
    say("## the bundled scenes, default options (the scene's [integrator] keys, else defaults)")
    say(
        f"{'scene':26s} {'method':6s} {'cpu s':>7s} {'attempts':>8s} {'rejected':>8s} "
        f"{'error':>8s} {'ref':>8s} {'event t error':>14s}"
    )
    totals = dict.fromkeys(METHODS, 0.0)
    for name in bundled_scenes():
        scene = load_scene(name)
        base = scene.integrator_options()
        reference = _scene_run(scene, replace(base, **TIGHT, method="DP54"))
        check = _scene_run(scene, replace(base, **TIGHT, method="DOP853"))
        ref_error = _relative_distance(check.y, reference.y)
        for method in METHODS:
            options = replace(base, method=method)

            def timed(scene=scene, options=options):
                return _scene_run(scene, options)

            timed()  # compile or load this kernel first
            cpu, run, steps, rejected = _best_cpu(timed, repeats)
            totals[method] += cpu
            say(
                f"{name:26s} {method:6s} {cpu:7.3f} {steps:8d} {rejected:8d} "
                f"{_relative_distance(run.y, reference.y):8.1e} {ref_error:8.1e} "
                f"{_event_error(run, reference):>14s}"
            )
    say(
        "total cpu: "
        + "  ".join(f"{m} {totals[m]:.3f} s" for m in METHODS)
        + f"  (DOP853 / DP54 = {totals['DOP853'] / totals['DP54']:.2f})"
    )
    return totals


def _with_set_options(options_synth, options_sections, work):
    """Run work() with the set's module options replaced (restored afterwards)."""
    saved = synth._OPTIONS, sections.OPTIONS
    synth._OPTIONS, sections.OPTIONS = options_synth, options_sections
    # the structures' states are cached by scene and length, not by the options
    synth._simulated_states.cache_clear()
    try:
        return work()
    finally:
        synth._OPTIONS, sections.OPTIONS = saved
        synth._simulated_states.cache_clear()


def _manifest_labels() -> dict[str, str]:
    """The label of each generator in the committed manifest of data_synthetic/."""
    path = Path(__file__).resolve().parents[1] / "data_synthetic" / "manifest.csv"
    if not path.exists():
        return {}
    return {row["generator"].split(":")[0]: row["label"] for row in synth.read_manifest(path)}


def set_part(say, repeats: int) -> dict[str, float]:
    say("")
    say("## the labelled set's generators at their options (rtol 1e-9), noise-free series")
    say(
        f"{'generator':34s} {'method':6s} {'cpu s':>7s} {'attempts':>8s} {'rejected':>8s} "
        f"{'error':>8s}  note"
    )
    labels = _manifest_labels()
    base_synth, base_sections = synth._OPTIONS, sections.OPTIONS
    n = synth.SIZES["small"]
    jobs = []
    for name, generator in synth.generators().items():
        if generator.kind not in ("model", "structure"):
            continue

        def series(generator=generator):
            if generator.kind == "structure":
                # the simulated modal states: the sensor chain after them is the same for
                # both methods, and its ADC quantises differences below a step away
                return synth._simulated_states(generator.name, n)[1]
            return np.asarray(synth.series_for(generator, n, 0.0, 0)[0], dtype=float)

        jobs.append((name, series))
    for name in sections.GENERATORS:
        generator = synth.generators()[name]

        def points(generator=generator):
            return sections.section_series(generator)

        jobs.append((f"{name} (sections)", points))
    totals = dict.fromkeys(METHODS, 0.0)
    for label, work in jobs:
        tight_synth = replace(base_synth, **TIGHT_SET, method="DP54")
        tight_sections = replace(base_sections, **TIGHT_SET, method="DP54")
        reference = _with_set_options(tight_synth, tight_sections, work)
        generator = label.split(" ")[0]
        chaotic = labels.get(generator) == "chaotic"
        note = "chaotic: separated during the transient" if chaotic else ""
        for method in METHODS:
            options_synth = replace(base_synth, method=method)
            options_sections = replace(base_sections, method=method)

            def timed(work=work, a=options_synth, b=options_sections):
                return _with_set_options(a, b, work)

            timed()  # compile or load first
            cpu, values, steps, rejected = _best_cpu(timed, repeats)
            totals[method] += cpu
            say(
                f"{label:34s} {method:6s} {cpu:7.3f} {steps:8d} {rejected:8d} "
                f"{_relative_distance(values, reference):8.1e}  {note}"
            )
    say(
        "total cpu: "
        + "  ".join(f"{m} {totals[m]:.3f} s" for m in METHODS)
        + f"  (DOP853 / DP54 = {totals['DOP853'] / totals['DP54']:.2f})"
    )
    return totals


def load_average() -> str:
    try:
        return " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "n/a"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per case (best)")
    parser.add_argument("--out", default=str(RESULTS / "bench_methods.txt"))
    args = parser.parse_args()
    lines: list[str] = []

    def say(text: str = "") -> None:
        print(text, flush=True)
        lines.append(text)

    say(f"bench_methods  python {sys.version.split()[0]}  cores {os.cpu_count()}")
    say(f"chaosmeas measured: {chaosmeas.__file__}")
    say(f"load average before: {load_average()}")
    say(f"defaults: {IntegratorOptions()}")
    scenes_part(say, args.repeats)
    set_part(say, args.repeats)
    say(f"load average after: {load_average()}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
