"""Bifurcation sweeps: section points over a parameter (figures 8 and 11 of the paper).

For every parameter value the model is rebuilt (cheap: parameters enter the compiled
kernel as arrays), integrated past a transient and its section points recorded:
stroboscopic points at forcing phase phi for forced models, the event section (state at
each stick -> slip of one contact) for autonomous ones. ``transient`` counts forcing
periods for forced models and section crossings for autonomous ones
(:mod:`chaosmeas.sim.protocols`).

Values run in parallel on threads: the compiled kernel releases the GIL (numba
``nogil``), so threads share the compiled code with no start-up or pickling cost;
``backend="processes"`` (fork) is kept for comparison in ``benchmarks/bench_sim.py``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from chaosmeas.errors import InputError
from chaosmeas.sim.engine import IntegratorOptions
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.models.registry import replace_parameter
from chaosmeas.sim.period import detect_period
from chaosmeas.sim.protocols import Section, section_run


@dataclass(frozen=True)
class BifurcationResult:
    """Section points per parameter value.

    ``points`` is a long array (N, 1 + n_state): column 0 the parameter value, then the
    state (x1, x2, ...); ``value_index`` (N,) says which entry of ``param_values`` a row
    belongs to. ``periods[i]`` is the detected period (0 when none <= max_period was found).
    """

    param_name: str
    param_values: np.ndarray
    points: np.ndarray
    value_index: np.ndarray
    periods: np.ndarray
    state_names: tuple[str, ...]
    transient: float
    n_points: int

    def points_for(self, i: int) -> np.ndarray:
        """Section states (without the parameter column) of the i-th value."""
        return self.points[self.value_index == i, 1:]

    def period_of(self, i: int) -> int | None:
        return int(self.periods[i]) or None


def section_points(
    model: StickSlipModel,
    y0,
    transient: float,
    n_points: int,
    *,
    options: IntegratorOptions | None = None,
    section_phase: float = 0.0,
    event_section_contact: int | None = None,
    max_time: float | None = None,
) -> np.ndarray:
    """n_points section states after the transient (fewer if the section is not reached):
    :func:`chaosmeas.sim.protocols.section_run`, whose protocol every command shares."""
    if n_points < 1:
        raise InputError(f"number of section points {n_points} must be >= 1")
    section = Section(phase=section_phase, contact=event_section_contact)
    run = section_run(
        model, y0, transient, n_points, section=section, options=options, max_time=max_time
    )
    return run.points


def _run_one(task):
    model, y0, transient, n_points, options, section, max_time = task
    return section_run(
        model, y0, transient, n_points, section=section, options=options, max_time=max_time
    ).points


def bifurcation(
    model: StickSlipModel | Callable[[float], StickSlipModel],
    param_name: str | None,
    values: Sequence[float] | np.ndarray,
    y0,
    transient: float,
    n_points: int,
    *,
    options: IntegratorOptions | None = None,
    section_phase: float = 0.0,
    event_section_contact: int | None = None,
    n_jobs: int = 2,
    progress: bool = True,
    max_period: int = 50,
    period_tol: float | None = None,
    max_time: float | None = None,
    backend: str = "threads",
) -> BifurcationResult:
    """Sweep ``param_name`` over ``values`` (figure 8: eta for model A; figure 11: D for B).

    ``model`` is either a model (rebuilt per value by
    :func:`~chaosmeas.sim.models.registry.replace_parameter`) or a factory value -> model.
    Every value starts from the same y0.
    """
    values = _values(values)
    if callable(model) and not isinstance(model, StickSlipModel):
        models = [model(float(v)) for v in values]
        name = param_name or "param"
    else:
        if not param_name:
            raise InputError("name the swept parameter (e.g. eta, D, u0)")
        models = [replace_parameter(model, param_name, float(v)) for v in values]
        name = param_name
    section = Section(phase=section_phase, contact=event_section_contact)
    return _sweep(
        name, values, models, [y0] * len(models), [section] * len(models), transient,
        n_points, options=options, n_jobs=n_jobs, progress=progress, max_period=max_period,
        period_tol=period_tol, max_time=max_time, backend=backend,
    )  # fmt: skip


def sweep_scenes(
    scenes: Sequence,
    param_name: str,
    values: Sequence[float] | np.ndarray,
    transient: float,
    n_points: int,
    *,
    options: IntegratorOptions | None = None,
    n_jobs: int = 2,
    progress: bool = True,
    max_period: int = 50,
    period_tol: float | None = None,
) -> BifurcationResult:
    """The sweep of ``chaosmeas bifurcation``: one scene per value (its model, initial
    state and section; so a swept initial state works too), the protocol of
    :mod:`chaosmeas.sim.protocols` at each."""
    values = _values(values)
    if len(scenes) != values.size:
        raise InputError(f"{len(scenes)} scenes for {values.size} parameter values")
    return _sweep(
        param_name, values, [s.build_model() for s in scenes], [s.y0 for s in scenes],
        [s.section for s in scenes], transient, n_points, options=options, n_jobs=n_jobs,
        progress=progress, max_period=max_period, period_tol=period_tol,
    )  # fmt: skip


def _values(values) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64).ravel()
    if values.size == 0:
        raise InputError("no parameter values to sweep over")
    return values


def _sweep(
    name, values, models, y0s, sections, transient, n_points, *, options, n_jobs, progress,
    max_period, period_tol, max_time=None, backend="threads",
) -> BifurcationResult:  # fmt: skip
    if n_points < 1:
        raise InputError(f"number of section points {n_points} must be >= 1")
    tasks = [
        (m, y0, transient, n_points, options, section, max_time)
        for m, y0, section in zip(models, y0s, sections)
    ]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        # disable=None: drawn on a terminal, silent in a redirected log (like every bar)
        bar = tqdm(total=len(tasks), desc=f"sweep {name}", unit="value", disable=None)
    results: list[np.ndarray] = []
    if n_jobs <= 1:
        for task in tasks:
            results.append(_run_one(task))
            if bar is not None:
                bar.update()
    else:
        if backend == "threads":
            executor = ThreadPoolExecutor(max_workers=n_jobs)
        elif backend == "processes":
            import multiprocessing

            executor = ProcessPoolExecutor(
                max_workers=n_jobs, mp_context=multiprocessing.get_context("fork")
            )
        else:
            raise InputError(f"backend {backend!r}: choose 'threads' or 'processes'")
        with executor:
            for points in executor.map(_run_one, tasks):
                results.append(points)
                if bar is not None:
                    bar.update()
    if bar is not None:
        bar.close()
    n_state = models[0].n_state
    rows = [np.column_stack([np.full(len(p), v), p]) for v, p in zip(values, results)]
    points = np.concatenate(rows) if rows else np.empty((0, 1 + n_state))
    index = np.concatenate([np.full(len(p), i) for i, p in enumerate(results)])
    periods = np.array(
        [detect_period(p, max_period, period_tol) or 0 if len(p) else 0 for p in results]
    )
    return BifurcationResult(
        param_name=name,
        param_values=values,
        points=points.reshape(-1, 1 + n_state),
        value_index=index.astype(np.int64),
        periods=periods.astype(np.int64),
        state_names=models[0].state_names,
        transient=float(transient),
        n_points=int(n_points),
    )


@dataclass(frozen=True)
class SectionVerdict:
    """What :func:`chaosmeas.analysis.analyse` says of one swept value's section points.

    ``verdict`` is the analysis' label, or "not analysed" with the reason in ``note``
    (too few points for the embedding, say); ``d2`` and ``d2_uncertainty`` are None when
    no dimension was estimated.
    """

    value: float
    n_points: int
    verdict: str
    d2: float | None
    d2_uncertainty: float | None
    note: str


def analyse_sections(result: BifurcationResult, component: int = 0) -> list[SectionVerdict]:
    """Analyse each value's section points (state ``component``, x1 by default) as a
    record without a sampling rate (section points are an iterated map, not a sampled
    flow): ``chaosmeas bifurcation --analyse``."""
    from chaosmeas.analysis import analyse
    from chaosmeas.errors import ChaosmeasError

    verdicts = []
    for i, value in enumerate(result.param_values):
        x = result.points_for(i)[:, component] if result.points_for(i).size else np.empty(0)
        try:
            analysis = analyse(x, None)
        except ChaosmeasError as exc:
            verdicts.append(SectionVerdict(float(value), x.size, "not analysed", None, None,
                                           " ".join(str(exc).split())))  # fmt: skip
            continue
        d = analysis.dimension
        finite = d.value is not None and math.isfinite(d.value)
        spread = d.uncertainty if finite and d.uncertainty is not None else None
        reasons = analysis.verdict.reasons
        verdicts.append(
            SectionVerdict(
                value=float(value),
                n_points=int(x.size),
                verdict=analysis.verdict.label,
                d2=float(d.value) if finite else None,
                d2_uncertainty=None if spread is None else float(spread),
                note=reasons[0] if reasons else "",
            )
        )
    return verdicts


def lambda1_sweep(
    scenes: Sequence, transient: float, periods: float, *, progress: bool = True
) -> tuple[np.ndarray, np.ndarray]:
    """lambda1 and its uncertainty for each scene of a sweep (saltation method, after
    the common warm-up; ``chaosmeas bifurcation --lyapunov``)."""
    from tqdm.auto import tqdm

    from chaosmeas.sim.protocols import lyapunov_after

    lam = np.empty(len(scenes))
    err = np.empty(len(scenes))
    quiet = None if progress else True  # silent off a terminal, or always
    for i, scene in enumerate(tqdm(scenes, desc="lambda1", unit="value", disable=quiet)):
        spectrum = lyapunov_after(
            scene.build_model(), scene.y0, transient, periods, section=scene.section,
            options=scene.integrator_options(),
        )  # fmt: skip
        lam[i], err[i] = spectrum.lambda1, spectrum.uncertainty
    return lam, err
