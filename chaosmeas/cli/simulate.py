"""``chaosmeas simulate`` and ``chaosmeas bifurcation``: thin shells over the simulator.

    chaosmeas simulate SCENE [--duration T] [--rate R] [--transient P]
                             [--out run.csv|run.wav] [--plot FILE.png] [--set NAME=VALUE ...]
                             [--preset fast|default|accurate] [--rtol RTOL]
                             [--integrator DP54|DOP853]
    chaosmeas bifurcation SCENE --param NAME --values A:B:N|v1,v2,... [--transient P]
                             [--points K] --out points.csv [--plot FILE.png] [--analyse]
                             [--set ...] [--preset fast|default|accurate] [--rtol RTOL]
                             [--integrator DP54|DOP853]

SCENE is a TOML file or the name of a bundled scene (``model_a``, ``model_b``, ...). Times
are in the models' time tau = omega0 t (dimensionless; tau = t in seconds for the paper's
omega0 = 1 rad/s). ``--transient`` counts what the section counts
(:mod:`chaosmeas.sim.protocols`). The computing is done by the library
(:mod:`chaosmeas.sim.protocols`, :mod:`chaosmeas.sim.sweep`), the files are written by
:mod:`chaosmeas.io.write`; nothing heavy is imported before a command runs.
"""

from __future__ import annotations

import argparse
import math
from collections import Counter
from pathlib import Path

from chaosmeas.cli.arguments import add_scene_overrides, scene_with_overrides
from chaosmeas.errors import InputError

_SET_HELP = "override a scene value (repeatable): eta=2.2, excitation.u0=0.3, D=0.05"
# what --transient counts (chaosmeas.sim.protocols), in the words of every command's --help
# (simulate, bifurcation, lyapunov, map)
TRANSIENT_HELP = (
    "forcing periods 2 pi/eta for a forced scene, stick -> slip crossings of the section "
    "mass for an autonomous one: the first P section points are dropped"
)
TIME_UNIT = (
    "tau = omega0 t for the paper's models violin, A and B (omega2 t for B), dimensionless; "
    "seconds for the structures beam_C and plate_D"
)


def register(subparsers) -> None:
    sim = subparsers.add_parser(
        "simulate",
        help="simulate a scene: time series, summary, CSV/WAV, plots",
        description="Simulate a stick-slip scene (Popp & Stelter 1990) and summarise the "
        f"run. Time is the model time {TIME_UNIT}.",
    )
    sim.add_argument("scene", help="scene TOML file or bundled scene name (e.g. model_a)")
    sim.add_argument(
        "--duration",
        type=float,
        metavar="T",
        help="time recorded after the transient, in the model's time (tau, dimensionless, "
        "for violin/A/B; seconds for beam_C/plate_D) (default: the scene's [simulation] "
        "duration, else 50 natural periods, tau = 100 pi = 314.16)",
    )
    sim.add_argument(
        "--rate",
        type=float,
        metavar="R",
        help="uniform samples per unit of the model's time (per unit tau for violin/A/B, "
        "i.e. about 63 per natural period at 10; Hz for beam_C/plate_D) (default: the "
        "scene's [simulation] sample_rate, else 10)",
    )
    sim.add_argument(
        "--transient",
        type=float,
        metavar="P",
        help=f"discard first: {TRANSIENT_HELP} (default: the scene's [simulation] transient, "
        "which is a model time, else 0)",
    )
    sim.add_argument(
        "--out",
        help="write the samples: run.csv (t, x1, x2, ...; a scene with [measurement] writes "
        "its recording, displacements as time_s,displacement_um) or run.wav (16-bit PCM, "
        "peak at 90 %% of full scale)",
    )
    sim.add_argument("--plot", help="write a PNG: time history, phase plane, section")
    add_scene_overrides(sim, _SET_HELP)
    _add_tolerance(sim)
    sim.set_defaults(func=run_simulate)

    bif = subparsers.add_parser(
        "bifurcation",
        help="sweep a scene parameter and record Poincare-section points",
        description="Bifurcation diagram of a scene over one parameter (figures 8, 11).",
    )
    bif.add_argument("scene", help="scene TOML file or bundled scene name")
    bif.add_argument("--param", required=True, help="parameter to sweep (eta, D, u0, ...)")
    bif.add_argument("--values", required=True, help="A:B:N (N values from A to B) or a comma list")
    bif.add_argument(
        "--transient",
        type=float,
        default=300,
        metavar="P",
        help=f"discard first: {TRANSIENT_HELP} (default 300)",
    )
    bif.add_argument(
        "--points", type=int, default=100, help="section points recorded per value (default 100)"
    )
    bif.add_argument(
        "--out",
        required=True,
        help="points.csv: one row per section point (first line '# chaosmeas-kind: map')",
    )
    bif.add_argument("--plot", help="write the bifurcation diagram as PNG")
    bif.add_argument(
        "--analyse",
        action="store_true",
        help="also analyse each value's section points (x1) as a map record "
        "(chaosmeas.analysis.analyse): verdict and D2 beside the period, printed and "
        "written to <out>_values.csv",
    )
    bif.add_argument(
        "--lyapunov",
        type=float,
        metavar="PERIODS",
        help="also compute lambda1 per value over PERIODS periods after the transient "
        "(forcing periods, or natural periods 2 pi for autonomous scenes) with the "
        "saltation method, and plot it under the diagram",
    )
    add_scene_overrides(bif, _SET_HELP)
    _add_tolerance(bif)
    bif.set_defaults(func=run_bifurcation)


def _add_tolerance(parser: argparse.ArgumentParser) -> None:
    from chaosmeas.presets import PRESET_NAMES, SIMULATION_PRESETS, help_text

    parser.add_argument(
        "--preset",
        choices=PRESET_NAMES,
        help="integrator tolerances measured in docs/accuracy_vs_time.md (replace the "
        "scene's [integrator] rtol/atol/event_tol; none = the scene's, by default rtol "
        "1e-10): " + help_text(SIMULATION_PRESETS),
    )
    parser.add_argument(
        "--rtol",
        type=float,
        help="relative tolerance of the integrator (atol = rtol/100); applied after --preset",
    )
    add_integrator_method(parser)


def add_integrator_method(parser: argparse.ArgumentParser) -> None:
    """``--integrator``: the Runge-Kutta method, replacing the scene's [integrator] method."""
    parser.add_argument(
        "--integrator",
        metavar="METHOD",
        help="Runge-Kutta method of the engine: DP54 (Dormand-Prince 5(4), the default) or "
        "DOP853 (Dormand-Prince 8(5,3)); replaces the scene's [integrator] method",
    )


def with_integrator_method(options, args):
    """``options`` with the method given by --integrator (a clear error for an unknown one)."""
    from dataclasses import replace

    method = getattr(args, "integrator", None)
    return options if method is None else replace(options, method=method)


def _options(scene, args):
    """The scene's integrator options, then --preset, then --rtol, then --integrator."""
    from dataclasses import replace

    options = scene.integrator_options()
    if getattr(args, "preset", None) is not None:
        from chaosmeas.presets import integrator_options

        options = integrator_options(args.preset, options)
    rtol = getattr(args, "rtol", None)
    if rtol is not None:
        if not (math.isfinite(rtol) and 0 < rtol < 1):
            raise InputError(f"--rtol must be a number between 0 and 1, got {rtol}")
        options = replace(options, rtol=rtol, atol=rtol * 1e-2)
    return with_integrator_method(options, args)


def _positive(name: str, value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value > 0):
        raise InputError(f"{name} must be a positive number, got {value}")


def _transient(value: float | None) -> None:
    if value is not None and not (math.isfinite(value) and value >= 0):
        raise InputError(f"--transient must be >= 0, got {value}")


def _png(path: str | None) -> Path | None:
    if path is None:
        return None
    if Path(path).suffix.lower() != ".png":
        raise InputError(f"--plot {path}: give a .png file name")
    return Path(path)


def _scene_label(scene) -> str:
    return Path(scene.source).name if scene.source else "scene"


def _section_text(scene) -> str:
    if scene.is_forced:
        return f"stroboscopic at eta tau = {scene.simulation.section_phase:g} rad (mod 2 pi)"
    return f"stick -> slip of {scene.spec.contact} {scene.simulation.section_mass}"


def _time_symbol(scene) -> str:
    return "t" if scene.spec.time_unit == "s" else "tau"


def _units(names, units) -> str:
    return ", ".join(f"{n} in {u}" for n, u in zip(names, units))


# --------------------------------------------------------------------------------------
# simulate
# --------------------------------------------------------------------------------------
def run_simulate(args) -> int:
    from chaosmeas.io.write import wav_rate
    from chaosmeas.sim.protocols import record

    scene = scene_with_overrides(args)
    _positive("--duration", args.duration)
    _positive("--rate", args.rate)
    _transient(args.transient)
    out = Path(args.out) if args.out else None
    if out is not None and out.suffix.lower() not in (".csv", ".wav"):
        raise InputError(f"--out {out}: give a .csv or .wav file name")
    plot = _png(args.plot)
    duration = args.duration or scene.simulation.duration
    rate = args.rate or scene.simulation.sample_rate
    if out is not None and out.suffix.lower() == ".wav" and scene.measurement is None:
        wav_rate(rate)  # refuse before simulating, not after

    model = scene.build_model()
    # resolved before simulating, so a measurement spot off the structure costs no run
    observable = scene.observable(model) if scene.measurement is not None else None
    run = record(
        model,
        scene.y0,
        duration,
        sample_rate=rate,
        transient=args.transient or 0.0,
        transient_time=None if args.transient is not None else scene.simulation.transient,
        section=scene.section,
        options=_options(scene, args),
    )
    if run.t.size < 2:
        raise InputError(
            f"only {run.t.size} sample(s) in a duration of {duration} at rate {rate}; "
            "raise --rate or --duration"
        )
    measured = None
    if scene.measurement is not None:
        measured = scene.measurement.measure(
            run.t, run.y, run.trajectory.state_names, observable=observable
        )
    if out is not None:
        _write_run(out, scene, run, measured, rate)
    if plot is not None:
        from chaosmeas.io.write import save_figure
        from chaosmeas.sim.plots import plot_run

        section = (
            rf"$\eta\tau$ = {scene.simulation.section_phase:.4g} rad"
            if scene.is_forced
            else f"stick -> slip of {scene.spec.contact} {scene.simulation.section_mass}"
        )
        figure = plot_run(
            run.t,
            run.y,
            run.trajectory.state_names,
            scene.stick_velocity,
            section_y=run.section_y,
            section=section,
            title=scene.title or f"model {scene.model_name} ({_scene_label(scene)})",
            measured=(measured.t, measured.x, measured.quantity) if measured else None,
            time_label=scene.spec.time_label,
        )
        save_figure(figure, plot)
    print(_summary(scene, run, duration, measured, out))
    return 0


def _write_run(out: Path, scene, run, measured, rate: float) -> None:
    import numpy as np

    from chaosmeas.io.write import write_csv, write_wav

    if out.suffix.lower() == ".wav":
        if measured is not None:
            write_wav(out, measured.x, measured.sample_rate)
        else:
            write_wav(out, run.y[:, 0], rate)
    elif measured is not None:
        _write_recording(out, scene, measured)
    else:
        metadata = {
            "scene": _scene_label(scene),
            "units": f"t in {scene.spec.time_unit}; "
            + _units(scene.state_names, scene.state_units),
            "sample rate": f"{rate!r} per unit of t",
        }
        names = ["t", *run.trajectory.state_names]
        write_csv(out, names, np.column_stack([run.t, run.y]), metadata, kind="flow")


def _write_recording(path: Path, scene, measured) -> None:
    """The measured signal in a vibrometer's layout: ``# key: value`` metadata lines, then
    ``time_s,displacement_um`` for a displacement in metres (converted to um, as the
    instruments export it), else ``t,<quantity>`` in the model's units and time."""
    import numpy as np

    from chaosmeas.io.write import write_csv

    position = ", ".join(f"{k} = {v:g}" for k, v in scene.measurement.position.items())
    metadata = {
        "instrument": "simulated measurement chain (chaosmeas simulate)",
        "scene": _scene_label(scene),
        "quantity": measured.quantity + (f" at {position}" if position else ""),
        "effects": ", ".join(measured.effects) or "none",
        "sample rate": f"{measured.sample_rate!r} Hz",
    }
    if measured.unit == "m":
        columns, values = ["time_s", "displacement_um"], measured.x * 1e6
    else:
        columns, values = ["t", measured.quantity], measured.x
    write_csv(path, columns, np.column_stack([measured.t, values]), metadata, kind="flow")


def _summary(scene, run, duration, measured, out) -> str:
    import numpy as np

    from chaosmeas.sim.observe import stick_intervals

    trajectory = run.trajectory
    t_start, t_end = run.t_start, run.t_start + duration
    # one stick/slip mode per belt contact: a mass of the discrete models, the single
    # contact point of beam C / plate D (whose states are modal, not per contact)
    fractions = []
    for j in range(len(trajectory.initial_modes)):
        intervals = stick_intervals(
            trajectory.events, j, trajectory.t[0] if trajectory.t.size else 0.0, t_end,
            int(trajectory.initial_modes[j]),
        )  # fmt: skip
        stuck = np.clip(intervals, t_start, t_end)
        fractions.append(float(np.sum(stuck[:, 1] - stuck[:, 0])) / (t_end - t_start))
    contact = scene.spec.contact
    stuck_text = ", ".join(
        f"{contact} {j + 1} stuck {100 * f:.1f} % of the time" for j, f in enumerate(fractions)
    )
    parts = [
        f"Simulated model {scene.model_name} ({_scene_label(scene)}) from "
        f"{_time_symbol(scene)} = {t_start:g} to {t_end:g} in {trajectory.n_steps} steps "
        f"({trajectory.n_rejected} rejected) "
        f"with {trajectory.n_events} stick/slip transitions; {stuck_text}."
    ]
    section_y = run.section_y
    if scene.is_forced:
        parts.append(_period_sentence(section_y, "forcing periods"))
    elif section_y.shape[0] > 0:
        parts.append(
            f"{section_y.shape[0]} stick -> slip transitions of {contact} "
            f"{scene.simulation.section_mass} recorded as section points."
        )
    if measured is not None:
        effects = ", ".join(measured.effects) or "no effects"
        parts.append(
            f"Measured {measured.quantity} through {effects}: {measured.x.size} samples at "
            f"{measured.sample_rate:g} per unit time."
        )
    if out is not None:
        if out.suffix.lower() == ".wav":
            what = "16-bit audio (peak at 90 % of full scale) of " + (
                f"{measured.quantity} as measured" if measured else "x1 (no [measurement])"
            )
        elif measured is not None:
            what = f"the recording of {measured.quantity} as measured"
        else:
            what = "samples"
        parts.append(f"Wrote {what} to {out}.")
    return " ".join(parts)


def _period_sentence(section_y, unit: str) -> str:
    from chaosmeas.sim.period import detect_period

    n = section_y.shape[0]
    if n < 4:
        return f"Only {n} section points: too few to detect a period."
    period = detect_period(section_y, max_period=min(50, n // 2))
    if period is None:
        return f"No period <= {min(50, n // 2)} {unit} in {n} section points."
    return f"The section repeats with period p = {period} ({unit}) over {n} points."


# --------------------------------------------------------------------------------------
# bifurcation
# --------------------------------------------------------------------------------------
def parse_values(text: str):
    """``A:B:N`` -> N values from A to B inclusive; ``v1,v2,...`` -> those values."""
    import numpy as np

    try:
        if ":" in text:
            parts = text.split(":")
            if len(parts) != 3:
                raise ValueError
            start, stop, count = float(parts[0]), float(parts[1]), parts[2]
            if not count.strip().isdigit() or int(count) < 1:
                raise InputError(f"--values {text}: N must be a positive integer")
            values = np.linspace(start, stop, int(count))
        else:
            values = np.array([float(v) for v in text.split(",") if v.strip()])
    except ValueError:
        raise InputError(
            f"--values {text!r}: write A:B:N (e.g. 2.0:2.3:31) or a comma list (2.1,2.16)"
        ) from None
    if values.size == 0 or not np.all(np.isfinite(values)):
        raise InputError(f"--values {text!r}: need at least one finite value")
    return values


def run_bifurcation(args) -> int:
    import numpy as np

    from chaosmeas.sim.sweep import sweep_scenes

    scene = scene_with_overrides(args)
    name = scene.resolve(args.param)
    table = name.split(".")[0]
    if table in ("integrator", "simulation"):
        raise InputError(
            f"--param {args.param}: {name} is a numerical setting, not a parameter of the "
            f"model; sweep one of {', '.join(scene.param_names())}"
        )
    values = parse_values(args.values)
    _transient(args.transient)
    if args.points < 1:
        raise InputError(f"--points must be >= 1, got {args.points}")
    _positive("--lyapunov", args.lyapunov)
    plot = _png(args.plot)
    # every value is validated like a scene file before the first simulation runs
    scenes = [scene.with_overrides({name: float(v)}) for v in values]
    result = sweep_scenes(
        scenes, name, values, args.transient, args.points, options=_options(scene, args),
        n_jobs=2, progress=True,
    )  # fmt: skip
    column = name.split(".")[-1]
    state_names = scene.state_names
    unit = "forcing periods" if scene.is_forced else "section crossings"
    metadata = {
        "scene": _scene_label(scene),
        "section": _section_text(scene),
        "transient": f"{args.transient:g} {unit}",
        "parameter": f"{column} ({scene.meaning(name)})",
        "units": _units(state_names, scene.state_units),
    }
    from chaosmeas.io.write import write_csv

    write_csv(args.out, [column, *state_names], result.points, metadata, kind="map")

    periods = [result.period_of(i) for i in range(values.size)]
    analysis_text = ""
    if args.analyse:
        analysis_text = _analyse_sections(args.out, result, column, periods)
    lyapunov_text = ""
    if args.lyapunov is not None:
        from chaosmeas.sim.lyapunov import classify
        from chaosmeas.sim.sweep import lambda1_sweep

        lam, err = lambda1_sweep(scenes, args.transient, args.lyapunov)
        verdicts = Counter(classify(a, b) for a, b in zip(lam, err))
        lyapunov_text = " lambda1: " + ", ".join(f"{verdicts[k]} {k}" for k in sorted(verdicts))
        lyapunov_text += f" (max {np.max(lam):.3g} at {name} = {values[np.argmax(lam)]:g})."
    if plot is not None:
        from chaosmeas.io.write import save_figure
        from chaosmeas.sim.plots import plot_bifurcation

        title = scene.title or f"model {scene.model_name}: bifurcation over {name}"
        lambda1 = (values, lam, err) if args.lyapunov is not None else None
        figure = plot_bifurcation(
            result.points[:, 0], result.points[:, 1:], state_names, name, title=title,
            lambda1=lambda1,
        )  # fmt: skip
        save_figure(figure, plot)

    counts_per_value = [int(np.sum(result.value_index == i)) for i in range(values.size)]
    counts = Counter(periods)
    found = ", ".join(f"p = {p} at {counts[p]}" for p in sorted(k for k in counts if k is not None))
    short = [v for v, n in zip(values, counts_per_value) if n < args.points]
    text = (
        f"Swept {name} over {values.size} values ({values[0]:g} .. {values[-1]:g}) of model "
        f"{scene.model_name} ({_scene_label(scene)}), {args.transient:g} {unit} of transient, "
        f"{result.points.shape[0]} section points written to {args.out}. "
        f"Periods found: {found or 'none'}; no period <= 50 at {counts[None]} values "
        "(not periodic yet is not chaotic: slow orbits need longer transients)."
    )
    if short:
        text += (
            f" {len(short)} values gave fewer than {args.points} section points "
            f"(first at {short[0]:g}): the motion stopped crossing the section."
        )
    print(text + lyapunov_text + analysis_text)
    return 0


def _analyse_sections(out: str, result, column: str, periods) -> str:
    """Verdict and D2 of each value's section points (x1), written beside ``out``."""
    from chaosmeas.io.write import write_csv
    from chaosmeas.sim.sweep import analyse_sections

    rows = analyse_sections(result)
    path = Path(out)
    target = path.with_name(f"{path.stem}_values{path.suffix or '.csv'}")
    table = [
        [r.value, r.n_points, periods[i], r.verdict, r.d2, r.d2_uncertainty, r.note]
        for i, r in enumerate(rows)
    ]
    names = [column, "n_points", "period", "verdict", "D2", "D2_uncertainty", "note"]
    metadata = {
        "analysed": "x1 of each value's section points, as a map record (chaosmeas.analysis)",
        "period": "empty: none <= 50 found",
    }
    write_csv(target, names, table, metadata)
    lines = [f"\n{column:>12} {'period':>6} {'verdict':>13} {'D2':>16}"]
    for i, r in enumerate(rows):
        d2 = "-" if r.d2 is None else f"{r.d2:.3g} +- {r.d2_uncertainty:.2g}"
        lines.append(f"{r.value:>12.6g} {periods[i] or '-':>6} {r.verdict:>13} {d2:>16}")
    return "\n".join(lines) + f"\nPer-value verdicts written to {target}."
