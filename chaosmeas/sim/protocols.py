"""Warm up, record section points, read the period: the one protocol every command runs.

Popp & Stelter (1990, section 4) read the motion off Poincaré sections after the
transient has died out: stroboscopic points at a fixed forcing phase eta tau = phi
(mod 2 pi) for the harmonically excited model A, and, for the autonomous models, the
state at each stick -> slip transition of one mass (the "event section"). A transient
therefore counts what the section counts:

* a forced model discards ``transient`` **forcing periods** 2 pi/eta;
* an autonomous model discards ``transient`` **section crossings** (rounded up to a
  whole number).

Either way the first ``transient`` section points are dropped and the ones after them
are unchanged (``chaosmeas bifurcation --transient``, ``map --transient``, ``lyapunov
--transient`` and ``simulate --transient`` all mean this). An autonomous run stops once
it has its crossings, or after :data:`MAX_PERIODS_PER_CROSSING` natural periods 2 pi per
crossing wanted (a parameter value may stop the motion from ever sticking): the one stop
rule of every section run.

The runs are the engine's (:func:`~chaosmeas.sim.engine.simulate`) unless a
``simulator`` with its arguments is given: :func:`lyapunov_after` passes
:func:`chaosmeas.sim.tangent.state_run`, the same trajectory and section points bit for bit
from the tangent driver it needs for the exponents anyway, so that a first ``chaosmeas
lyapunov`` compiles one kernel instead of two of the same size (issue 16).

Caution (field notes): some orbits of model A contract by about 1 % per forcing period,
so a few hundred transient periods can leave a long periodic orbit looking aperiodic;
"no period found" means "not periodic yet" (the Lyapunov exponent decides).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from chaosmeas.errors import InputError
from chaosmeas.sim.engine import IntegratorOptions, Trajectory, simulate
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.period import detect_period

__all__ = [
    "MAX_PERIODS_PER_CROSSING",
    "Recording",
    "Section",
    "SectionRun",
    "Simulator",
    "crossing_time_limit",
    "lyapunov_after",
    "period_length",
    "record",
    "section_period",
    "section_run",
    "transient_unit",
    "warm_up",
    "whole_orbit_blocks",
    "with_whole_orbit_blocks",
]

MAX_PERIODS_PER_CROSSING = 200
"""Natural periods 2 pi an autonomous run may take per section crossing it waits for."""

Simulator = Callable[..., Trajectory]
"""A run of the protocols: :func:`~chaosmeas.sim.engine.simulate` or a function taking
its arguments (model, y0, t_end, t0, options, section and transient keywords,
section_target, log_events=False) and returning its :class:`Trajectory`."""


def period_length(model: StickSlipModel) -> float:
    """Forcing period 2 pi/eta of a forced model, else the natural period 2 pi (model time)."""
    return 2.0 * math.pi / model.eta if model.forced else 2.0 * math.pi


def transient_unit(model: StickSlipModel) -> str:
    """What a transient of ``model`` counts: "forcing periods" or "section crossings"."""
    return "forcing periods" if model.forced else "section crossings"


def crossing_time_limit(n_crossings: int) -> float:
    """Longest model time an autonomous run waits for ``n_crossings`` section crossings."""
    return MAX_PERIODS_PER_CROSSING * max(int(n_crossings), 1) * 2.0 * math.pi


@dataclass(frozen=True)
class Section:
    """Where the section is taken: forcing phase ``phase`` (rad) of a forced model, or the
    stick -> slip transitions of contact ``contact`` (0-based; None = the last contact)
    of an autonomous one. Each model uses the field that applies to it."""

    phase: float = 0.0
    contact: int | None = None

    def engine_arguments(self, model: StickSlipModel) -> dict:
        """Keyword arguments of :func:`~chaosmeas.sim.engine.simulate` for this section."""
        if model.forced:
            return {"section_phase": float(self.phase)}
        return {"event_section_contact": self.contact}


@dataclass(frozen=True)
class SectionRun:
    """Section points after the transient and where the run ended.

    ``points`` (n, n_state) and ``times`` (n,) of the recorded section points (fewer
    than asked when an autonomous motion stopped crossing); ``final_t``/``final_y`` the
    state the run ended in (at the last point), from which a further run continues;
    ``period`` is filled in by :func:`section_period`.
    """

    points: np.ndarray
    times: np.ndarray
    final_t: float
    final_y: np.ndarray
    transient: float
    period: int | None = None


def _check_transient(transient: float) -> float:
    if not (math.isfinite(transient) and transient >= 0):
        raise InputError(f"--transient must be >= 0, got {transient}")
    return float(transient)


def _crossings(transient: float) -> int:
    return math.ceil(_check_transient(transient))


def section_run(
    model: StickSlipModel,
    y0,
    transient: float,
    n_points: int,
    *,
    section: Section = Section(),
    options: IntegratorOptions | None = None,
    t0: float = 0.0,
    max_time: float | None = None,
    simulator: Simulator = simulate,
) -> SectionRun:
    """``n_points`` section points after ``transient`` (module docstring), in one run.

    ``max_time`` bounds an autonomous run (default :func:`crossing_time_limit`).
    """
    if n_points < 0:
        raise InputError(f"number of section points {n_points} must be >= 0")
    _check_transient(transient)
    if n_points == 0:
        t, y = warm_up(
            model, y0, transient, section=section, options=options, t0=t0, simulator=simulator
        )
        empty = np.empty((0, model.n_state))
        return SectionRun(empty, np.empty(0), t, y, float(transient))
    if model.forced:
        # one period to spare: the phase of the first point after t0 is at most one away
        dropped, target = transient, n_points
        t_end = t0 + period_length(model) * (math.ceil(transient) + n_points + 2)
    else:
        dropped = _crossings(transient)
        target = dropped + n_points
        t_end = t0 + (crossing_time_limit(target) if max_time is None else max_time)
    run = simulator(
        model, y0, t_end, t0=t0, options=options, transient=dropped, log_events=False,
        section_target=target, **section.engine_arguments(model),
    )  # fmt: skip
    return SectionRun(
        points=run.section_y[:n_points],
        times=run.section_t[:n_points],
        final_t=float(run.final_t),
        final_y=run.final_y.copy(),
        transient=float(transient),
    )


def section_period(
    model: StickSlipModel,
    y0,
    transient: float,
    n_points: int,
    *,
    max_period: int = 50,
    tol: float | None = None,
    section: Section = Section(),
    options: IntegratorOptions | None = None,
    t0: float = 0.0,
    max_time: float | None = None,
    simulator: Simulator = simulate,
) -> SectionRun:
    """The whole protocol: warm up, ``n_points`` section points, then their period.

    The period is the smallest p <= ``max_period`` with every point back within ``tol``
    after p steps (:func:`~chaosmeas.sim.period.detect_period`); None when none is found
    ("not periodic yet", not "chaotic").
    """
    run = section_run(
        model, y0, transient, n_points, section=section, options=options, t0=t0,
        max_time=max_time, simulator=simulator,
    )  # fmt: skip
    found = detect_period(run.points, max_period, tol) if len(run.points) >= 2 else None
    return dataclasses.replace(run, period=found)


def warm_up(
    model: StickSlipModel,
    y0,
    transient: float,
    *,
    section: Section = Section(),
    options: IntegratorOptions | None = None,
    t0: float = 0.0,
    simulator: Simulator = simulate,
) -> tuple[float, np.ndarray]:
    """(t, y) after ``transient`` forcing periods (forced) or section crossings
    (autonomous: the state at the last dropped crossing, so the next run's first
    section point is the first one kept)."""
    y = np.asarray(y0, dtype=np.float64)
    if transient == 0:
        return float(t0), y.copy()
    if model.forced:
        t_end = t0 + _check_transient(transient) * period_length(model)
        run = simulator(model, y, t_end, t0=t0, options=options, log_events=False)
        return float(run.final_t), run.final_y.copy()
    run = section_run(
        model, y, 0.0, _crossings(transient), section=section, options=options, t0=t0,
        simulator=simulator,
    )  # fmt: skip
    return run.final_t, run.final_y


@dataclass(frozen=True)
class Recording:
    """Uniform samples and section points after the transient (``chaosmeas simulate``).

    ``t_start`` is where the transient ended; ``t``/``y`` the samples from there to
    ``t_start + duration``; ``section_t``/``section_y`` the section points after the
    transient; ``trajectory`` the engine's run from t0 (its event log and counters).
    """

    t_start: float
    t: np.ndarray
    y: np.ndarray
    section_t: np.ndarray
    section_y: np.ndarray
    trajectory: Trajectory


def record(
    model: StickSlipModel,
    y0,
    duration: float,
    *,
    sample_rate: float,
    transient: float = 0.0,
    transient_time: float | None = None,
    section: Section = Section(),
    options: IntegratorOptions | None = None,
    t0: float = 0.0,
) -> Recording:
    """Samples at ``sample_rate`` for ``duration`` after the transient, and the section.

    The transient is ``transient`` forcing periods / section crossings (module
    docstring) or, when ``transient_time`` is given, that much model time (a scene's
    ``[simulation] transient``). One engine run from t0 produces everything; the warm-up
    of an autonomous model is run once more before it to find where the crossings end.
    """
    if not (math.isfinite(duration) and duration > 0):
        raise InputError(f"--duration must be a positive number, got {duration}")
    if transient_time is not None:
        if not (math.isfinite(transient_time) and transient_time >= 0):
            raise InputError(f"transient time must be >= 0, got {transient_time}")
        t_start = t0 + transient_time
    elif model.forced:
        t_start = t0 + _check_transient(transient) * period_length(model)
    else:
        t_start = warm_up(model, y0, transient, section=section, options=options, t0=t0)[0]
    dropped = (t_start - t0) / period_length(model) if model.forced else 0.0
    run = simulate(
        model, y0, t_start + duration, t0=t0, options=options, sample_rate=sample_rate,
        transient=dropped, **section.engine_arguments(model),
    )  # fmt: skip
    slack = 1e-12 * max(1.0, abs(t_start))
    keep = run.t >= t_start - slack
    if model.forced:
        kept = np.ones(run.section_t.size, dtype=bool)
    else:
        # the crossing that ends the warm-up is the last one dropped
        kept = run.section_t > t_start + 1e3 * slack
    return Recording(
        t_start=t_start,
        t=run.t[keep],
        y=run.y[keep],
        section_t=run.section_t[kept],
        section_y=run.section_y[kept],
        trajectory=run,
    )


def lyapunov_after(
    model: StickSlipModel,
    y0,
    transient: float,
    periods: float,
    *,
    section: Section = Section(),
    options: IntegratorOptions | None = None,
    n_blocks: int = 10,
    max_period: int = 16,
):
    """Saltation-matrix Lyapunov spectrum (:func:`chaosmeas.sim.lyapunov.lyapunov_spectrum`)
    over ``periods`` forcing periods (natural periods 2 pi of an autonomous model), after
    the warm-up of :func:`warm_up`: the transient means here what it means everywhere.

    The uncertainty is twice the standard error of ``n_blocks`` block estimates. Blocks
    that cut a periodic orbit at different phases differ by the phase, not by chance (a
    period-2 orbit of model A gave blocks alternating -0.0296, -0.0365, ...), so when the
    Poincaré section of a forced model repeats with a period p <= ``max_period`` after
    the warm-up, the blocks are re-cut into whole orbits (:func:`whole_orbit_blocks`);
    the spectrum's notes say so.

    The warm-up and that probe of the section run on the tangent driver
    (:func:`chaosmeas.sim.tangent.state_run`: the engine's trajectory and section points
    bit for bit), so a first run compiles that one kernel, not the engine's beside it.
    """
    from chaosmeas.sim.lyapunov import lyapunov_spectrum
    from chaosmeas.sim.tangent import state_run

    t, y = warm_up(model, y0, transient, section=section, options=options, simulator=state_run)
    spectrum = lyapunov_spectrum(
        model, y, periods=periods, transient_periods=0.0, t0=t, options=options,
        n_blocks=n_blocks,
    )  # fmt: skip
    if not model.forced or not math.isfinite(spectrum.lambda1):
        return spectrum
    probe = section_period(
        model, y, 0.0, 3 * max_period, max_period=max_period, section=section,
        options=options, t0=t, simulator=state_run,
    )  # fmt: skip
    return with_whole_orbit_blocks(spectrum, model, probe.period)


def with_whole_orbit_blocks(spectrum, model: StickSlipModel, period: int | None):
    """``spectrum`` with its blocks re-cut into whole orbits of a forced model whose
    section repeats with ``period`` forcing periods (:func:`whole_orbit_blocks`), its
    uncertainty and verdict recomputed from them and a note saying so; unchanged when
    there is no period, the model is autonomous or the run is too short."""
    from chaosmeas.sim.lyapunov import classify, uncertainty_of

    if not period or not model.forced or not math.isfinite(spectrum.lambda1):
        return spectrum
    found = whole_orbit_blocks(
        spectrum.running, period * period_length(model), len(spectrum.block_estimates)
    )
    if found is None:
        return spectrum
    blocks, n_orbits = found
    uncertainty = uncertainty_of(blocks, spectrum.duration)
    note = (
        f"periodic orbit (p = {period} forcing periods on the section): blocks of "
        f"{n_orbits} whole orbits each"
    )
    return dataclasses.replace(
        spectrum,
        block_estimates=blocks,
        uncertainty=uncertainty,
        classification=classify(spectrum.lambda1, uncertainty),
        notes=(*spectrum.notes, note),
    )


def whole_orbit_blocks(
    running: np.ndarray, orbit: float, n_blocks: int
) -> tuple[np.ndarray, int] | None:
    """Block estimates of lambda1 over whole orbits of duration ``orbit``, from the
    running estimate (rows of elapsed time t and lambda1(t) = S(t)/t, S the summed log
    growth): ``n_blocks`` equal blocks of k whole orbits, the first starting one orbit in
    (after the collapse of the first stick), block j = (S(b_j+1) - S(b_j)) / (k orbit).

    Returns (blocks, k), or None when the run holds fewer than ``n_blocks`` orbits after
    the first or no k puts every edge on a sample of ``running``.
    """
    t = np.asarray(running[:, 0], dtype=np.float64)
    summed = np.asarray(running[:, 1], dtype=np.float64) * t
    tol = 1e-6 * orbit
    first = int(np.searchsorted(t, orbit - tol))
    if first >= t.size or not np.all(np.isfinite(summed)):
        return None
    k_max = math.floor((t[-1] - t[first] + tol) / (orbit * n_blocks))
    for k in range(k_max, 0, -1):
        edges = t[first] + k * orbit * np.arange(n_blocks + 1)
        idx = np.clip(np.searchsorted(t, edges - tol), 0, t.size - 1)
        if np.all(np.abs(t[idx] - edges) <= tol):
            return np.diff(summed[idx]) / np.diff(t[idx]), k
    return None
