"""Bifurcation sweeps: section points over a parameter (figures 8 and 11 of the paper).

For every parameter value the model is rebuilt (cheap: parameters enter the compiled
kernel as arrays), integrated past a transient and its section points recorded:
stroboscopic points at forcing phase phi for forced models, the event section (state at
each stick -> slip of one contact) for autonomous ones. ``transient`` counts forcing
periods for forced models and section crossings for autonomous ones.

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
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.models.paper import StickSlipModel, replace_parameter
from chaosmeas.sim.period import detect_period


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
    """n_points section states after the transient (fewer if the section is not reached)."""
    if n_points < 1:
        raise InputError(f"number of section points {n_points} must be >= 1")
    if model.forced:
        t_end = (section_phase + 2.0 * math.pi * (math.ceil(transient) + n_points + 1)) / model.eta
        run = simulate(
            model, y0, t_end, options=options, section_phase=section_phase,
            transient=transient, log_events=False, section_target=n_points,
        )  # fmt: skip
    else:
        if max_time is None:
            max_time = 1000.0 * 2.0 * math.pi * (transient + n_points)
        run = simulate(
            model, y0, max_time, options=options, transient=int(transient),
            event_section_contact=event_section_contact, log_events=False,
            section_target=int(transient) + n_points,
        )  # fmt: skip
    return run.section_y[:n_points]


def _run_one(task):
    model, y0, transient, n_points, options, phase, contact, max_time = task
    return section_points(
        model, y0, transient, n_points, options=options, section_phase=phase,
        event_section_contact=contact, max_time=max_time,
    )  # fmt: skip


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

    ``model`` is either a paper model (rebuilt per value by
    :func:`~chaosmeas.sim.models.paper.replace_parameter`) or a factory value -> model.
    Every value starts from the same y0.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    if values.size == 0:
        raise InputError("no parameter values to sweep over")
    if callable(model) and not isinstance(model, StickSlipModel):
        models = [model(float(v)) for v in values]
        name = param_name or "param"
    else:
        if not param_name:
            raise InputError("name the swept parameter (e.g. eta, D, u0)")
        models = [replace_parameter(model, param_name, float(v)) for v in values]
        name = param_name
    tasks = [
        (m, y0, transient, n_points, options, section_phase, event_section_contact, max_time)
        for m in models
    ]
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(tasks), desc=f"sweep {name}", unit="value")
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
