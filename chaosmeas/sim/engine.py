"""Event-driven integration of stick-slip models (one compiled engine for every model).

The motion is piecewise smooth (Popp & Stelter 1990, eqs. 1-4): each contact slips
(mode -1 or +1, the sign of v_r) or sticks (mode 0) and every mode combination has its
own smooth vector field. A solve is composed of orthogonal parts, as in diffrax:

* :mod:`chaosmeas.sim.dynamics`: the model as kernel data, forces, stick reactions
  (Lagrange multipliers) and the vector field of each phase;
* :mod:`chaosmeas.sim.integrator`: the Runge-Kutta stepper, its error control and dense
  output;
* :mod:`chaosmeas.sim.events`: the transitions located on the dense output (never on step
  endpoints alone), and the closed-form stick of every degree of freedom;
* :mod:`chaosmeas.sim.observe`: samples, sections and the event log;
* this module: the driver that joins them, :func:`simulate` and its :class:`Trajectory`.

At a transition:

* slip -> v_r = 0 (crossed or touched): stick if the required reaction
  |lambda_j| <= mu0 F_N (eq. 4), otherwise a reversal of the slip direction without
  sticking (or, after a touch, slip on in the same direction);
* stick -> slip: |lambda_j| reaches mu0 F_N; at +bound friction was dragging the block
  forward and it now falls behind the belt (mode -1), at -bound mode +1.

A touch counts only after the event function has been above the touch tolerance
(atol + rtol |w_belt|) since the contact's last switch. When every degree of freedom is
held by stuck contacts (model A, the violin model, model B with both masses stuck) the
phase is solved in closed form, q(t) = q0 + p (t - t0).

Time is carried as absolute t; the forcing phase eta t is computed from t, never summed.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numba import njit

from chaosmeas.errors import InputError, SimulationError
from chaosmeas.sim import bernstein, dop853, dynamics, events, integrator, observe
from chaosmeas.sim.bernstein import first_slip_event_poly, poly_scratch
from chaosmeas.sim.compiled import COMPILED_ONLY, announce_compilation, refresh_if_sources_changed
from chaosmeas.sim.dynamics import (
    KernelModel,
    contact_reactions,
    contact_slip_velocity,
    decide_initial_modes,
    forces,
    kernel_model,
    new_phase,
    phase_stale,
    resolve,
    snap,
    stuck_mask,
    update_phase,
)
from chaosmeas.sim.events import (
    first_slip_event,
    first_stuck_release,
    new_scratch,
    stuck_breakaway,
)
from chaosmeas.sim.integrator import (
    DP_DENSE_ROWS,
    DP_STAGES,
    IntegratorOptions,
    Tolerances,
    attempt_step,
    dense_value,
    fill_dense,
    kernel_tolerances,
    linear_dense,
    new_stepper,
    next_step_size,
    scheme,
)
from chaosmeas.sim.models import friction
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.observe import (
    C_EVENTS,
    C_LOGGED,
    C_REJECTED,
    C_SAMPLES,
    C_SECTION_NEXT,
    C_SECTIONS,
    C_SMALL_STEPS,
    C_STEPS,
    C_WINDOW_EVENTS,
    N_COUNTERS,
    SECTION_EVENT,
    SECTION_NONE,
    SECTION_STROBOSCOPIC,
    EventBuffer,
    EventLog,
    Recorder,
    log_changes,
    next_record_time,
    record_interval,
    record_until,
)

# kernel return codes
RUNNING = 99
DONE = 0
BUFFER_FULL = 1
YIELDED = 2
SECTION_TARGET = 3
ERR_CHATTER = -1
ERR_UNDERFLOW = -2
ERR_MAX_STEPS = -3
ERR_NONFINITE = -4
ERR_BREAKAWAY = -5
ERR_MAX_EVENTS = -6
ERR_STIFF = -7

# slots of RunState.clock
CLOCK_T = 0  # model time
CLOCK_H = 1  # next step size
CLOCK_FACOLD = 2  # previous error (PI control)
CLOCK_WINDOW = 3  # start of the current unit window of the chattering guard
CLOCK_HACC = 4  # last accepted step (DOP853's predictive control; 0 after a switch)
N_CLOCK = 5  # slots


class Status(IntEnum):
    """How a :func:`simulate` run ended."""

    REACHED_END = 0
    SECTION_TARGET = 1

    @property
    def message(self) -> str:
        return "reached t_end" if self is Status.REACHED_END else "section target reached"


@dataclass(frozen=True)
class Trajectory:
    """Result of :func:`simulate`: samples, section points, event log and diagnostics.

    ``section_t``/``section_y`` hold stroboscopic points (forced models, ``section_phase``)
    or event-section points (states at stick -> slip of ``section_contact``).
    ``status`` says whether ``final_t`` reached ``t_end`` or a section target was met.
    """

    t: np.ndarray
    y: np.ndarray
    state_names: tuple[str, ...]
    section_t: np.ndarray
    section_y: np.ndarray
    section_kind: str
    section_contact: int | None
    events: EventLog
    initial_modes: np.ndarray
    final_t: float
    final_y: np.ndarray
    final_modes: np.ndarray
    n_steps: int
    n_rejected: int
    n_events: int
    status: Status

    @property
    def message(self) -> str:
        return self.status.message

    def _repr_html_(self) -> str:  # Jupyter: a summary table and a thumbnail
        from chaosmeas.sim.display import trajectory_html

        return trajectory_html(self)


class RunState(NamedTuple):
    """Where a run is, resumable: state, modes, clock (CLOCK_* slots), counters (C_* of
    :mod:`chaosmeas.sim.observe`) and, per slip contact, whether a grazing touch counts."""

    y: np.ndarray
    modes: np.ndarray
    clock: np.ndarray
    counters: np.ndarray
    armed: np.ndarray


class Stop(NamedTuple):
    """When the kernel hands back: at t_end, after step_budget steps (YIELDED), or once
    section_target section points exist (-1: never)."""

    t_end: float
    step_budget: np.int64
    section_target: np.int64


# ---------------------------------------------------------------------------------------
# compiled driver


@njit(cache=True, error_model="numpy", inline="always")
def _check_limits(tol, stop, t, counts, window_events, steps_this_call):
    """RUNNING, or the code with which the kernel must hand back before the next step.

    counts: (steps, sections, events, event-log rows free, event-section rows free) and
    window_events the transitions in the current unit window, all scalars: handing the
    counters array to this helper at every step costs an atomic reference count pair
    (see :func:`integrate`)."""
    n_steps, n_sections, n_events, log_free, section_free = counts
    if t >= stop.t_end:
        return DONE
    if stop.section_target >= 0 and n_sections >= stop.section_target:
        return SECTION_TARGET
    if steps_this_call >= stop.step_budget:
        return YIELDED
    if n_steps >= tol.max_steps:
        return ERR_MAX_STEPS
    if log_free < 0 or section_free < 0:
        return BUFFER_FULL
    if window_events > tol.max_events_per_time:
        return ERR_CHATTER
    if tol.max_events >= 0 and n_events > tol.max_events:
        return ERR_MAX_EVENTS
    return RUNNING


@njit(**COMPILED_ONLY)
def _switch(mdl, t, y_event, contact, run, rec, log, work):
    """Apply the transition of ``contact`` at time t to (y, modes): a slip contact at belt
    speed sticks (or reverses), a stuck one breaks away in the direction its reaction
    pushes; other stuck contacts the new balance overloads are released (eq. 4). Then
    disarm the contacts that switched and log the changes (y_event: the state on the
    switching surface, run.y: after the snap onto the stick constraints)."""
    y, modes, before = run.y, run.modes, work.before
    k = modes.size
    for j in range(k):
        before[j] = modes[j]
    if modes[contact] != 0:
        modes[contact] = 0
        snap(mdl, y, modes, work.r, work.u)
    else:
        forces(mdl, t, y, modes, stuck_mask(modes), work.f, work.z, work.lam)
        modes[contact] = -1 if work.lam[contact] > 0.0 else 1
    resolve(mdl, t, y, modes, work.f, work.z, work.lam)
    snap(mdl, y, modes, work.r, work.u)
    for j in range(k):
        if modes[j] != before[j]:
            run.armed[j] = 0
    log_changes(t, y_event, y, before, modes, rec, log, run.counters)


@njit(**COMPILED_ONLY)
def _move_stuck(y, span):
    """Positions of a phase with every dof stuck after ``span``: q += p span."""
    for i in range(y.size // 2):
        y[2 * i] += y[2 * i + 1] * span


@njit(**COMPILED_ONLY)
def _stuck_phase(mdl, tol, run, rec, log, t_end, mask, rc, work):
    """The closed-form phase with every dof stuck, up to its breakaway (or t_end)."""
    y, clock, counters = run.y, run.clock, run.counters
    n = y.size // 2
    t = clock[CLOCK_T]
    for i in range(n):
        y[2 * i + 1] = mdl.sub_p[mask, i]
    t_b, hit = stuck_breakaway(mdl, t, y, mask, t_end, tol.event_tol, work.la, work.lb, work.lc)
    if hit == -2:
        return ERR_BREAKAWAY
    span = t_b - t
    linear_dense(rc, y, span)
    if record_interval(rc, t, span, t_b, rec, counters, work.y):
        return BUFFER_FULL
    _move_stuck(y, span)
    clock[CLOCK_T] = t_b
    counters[C_STEPS] += 1
    if hit >= 0:
        _switch(mdl, t_b, y, hit, run, rec, log, work)
    return RUNNING


@njit(cache=True, error_model="numpy", nogil=True)
def integrate(mdl, tol, run, rec, log, stop, method, partial_stick):
    """Advance ``run`` (t, y, modes) towards stop.t_end; resumable after any return.

    mdl: :class:`~chaosmeas.sim.dynamics.KernelModel`, tol:
    :class:`~chaosmeas.sim.integrator.Tolerances`, run: :class:`RunState`, rec and log:
    the observers' buffers, stop: :class:`Stop`, method: the Runge-Kutta method's tag
    (:func:`chaosmeas.sim.integrator.scheme`: None for DP5(4), whose kernel numba compiles
    without DOP853's stepper, dense output and slip-event search, a DOP853 tag otherwise),
    partial_stick: True when some set of stuck contacts leaves a degree of freedom free
    (model B with one mass stuck), None when stuck contacts always hold every degree of
    freedom (model A, the violin model, the beams: that phase is solved in closed form);
    with None numba prunes the stuck-release search along the dense output before typing
    it, so such a scene compiles a kernel without it (see :func:`partial_stick`). Returns
    a kernel code (DONE, ...).

    Every array the step loop touches is taken out of its named tuple here, once, and
    the per-step helpers get those arrays (or scalars), never a named tuple: numba
    counts the references of every array in a tuple handed to a function (an atomic
    increment and decrement each), and with the model's, phase's and stepper's tuples
    passed to the step helpers that was about 70 atomic pairs per step, 40 % of the
    time (perf) and 2.4x against the monolithic kernel this driver replaced. The kernels
    compile with error_model="numpy" (a division by zero gives inf/nan, which the step
    control and ERR_NONFINITE handle, instead of raising): numba's refcount pruning
    cannot drop a helper's reference counts across the exception path every float
    division otherwise adds.
    """
    y, modes, clock, counters, armed = run.y, run.modes, run.clock, run.counters, run.armed
    rtol, atol, event_tol = tol.rtol, tol.atol, tol.event_tol
    t_end = stop.t_end
    k = modes.size
    m = y.size
    n = m // 2
    if method is None:  # DP5(4); every "method is None" is a compile-time branch
        stepper = new_stepper(m, DP_STAGES, DP_DENSE_ROWS)
        fsal = DP_STAGES - 1
    else:
        stepper = new_stepper(m, dop853.DOP_STAGES_DENSE, dop853.DOP_DENSE_ROWS)
        fsal = method.fsal
    ks, y_stage, y_new, rc = stepper.ks, stepper.y_stage, stepper.y_new, stepper.dense
    poly = poly_scratch(rc.shape[0])
    phase = new_phase(n, k)
    lin, drive, const, slip_dir = phase.lin, phase.drive, phase.const, phase.slip_dir
    phase_modes = phase.modes
    g, fp, fcode, eta = mdl.contacts, mdl.friction_params, mdl.friction_code, mdl.eta
    v0, vs, sub_full = mdl.v0, mdl.velocity_scale, mdl.sub_full
    w_belt = v0 / vs
    log_room = log.t.size if log.enabled == 1 else -1
    section_room = rec.sections_t.size if rec.section_kind == SECTION_EVENT else -1
    work = new_scratch(n, k, rc.shape[0])
    y_event = np.empty(m)
    armed_next = np.zeros(k, dtype=np.int64)
    # a slip whose v_r comes within the integration tolerance of 0 touches belt speed
    touch_tol = atol + rtol * abs(w_belt)
    steps_this_call = 0
    need_k1 = True
    rejected = False  # the last step attempt was rejected (DOP853 does not grow h then)
    # DOP853: cos and sin of eta t at the step's start, taken once for the attempts from t
    # and the dense output (t_phase: the t they belong to)
    cos_a, sin_a, t_phase = 1.0, 0.0, math.nan
    t_record = next_record_time(rec, counters)
    while True:
        t = clock[CLOCK_T]
        if t - clock[CLOCK_WINDOW] >= 1.0:
            clock[CLOCK_WINDOW] = t
            counters[C_WINDOW_EVENTS] = 0
        # rows the next transition may need: k + 1 (log_room/section_room -1: unbounded)
        log_free = log_room - counters[C_LOGGED] - k - 1 if log_room >= 0 else 0
        section_free = section_room - counters[C_SECTIONS] - k - 1 if section_room >= 0 else 0
        counts = (counters[C_STEPS], counters[C_SECTIONS], counters[C_EVENTS], log_free,
                  section_free)  # fmt: skip
        code = _check_limits(tol, stop, t, counts, counters[C_WINDOW_EVENTS], steps_this_call)
        if code != RUNNING:
            return code
        mask = stuck_mask(modes)
        if sub_full[mask] == 1:
            code = _stuck_phase(mdl, tol, run, rec, log, t_end, mask, rc, work)
            if code != RUNNING:
                return code
            t_record = next_record_time(rec, counters)
            steps_this_call += 1
            need_k1 = True
            continue

        h = min(clock[CLOCK_H], tol.h_max)
        last = False
        if t + h >= t_end:
            h = t_end - t
            last = True
        resolution = 8.0 * 2.220446049250313e-16 * max(1.0, abs(t))
        if last and h <= resolution:
            # an event (a breakaway) located within round-off of t_end: the time left is
            # below the resolution of t, so finish with the state as it is (positions
            # moved on), instead of a step that would underflow
            linear_dense(rc, y, h)
            t_record = record_until(rc, t, h, t_end, rec, counters, work.y)
            if t_record < 0.0:
                return BUFFER_FULL
            _move_stuck(y, h)
            clock[CLOCK_T] = t_end
            continue
        if h <= resolution:
            return ERR_UNDERFLOW
        if phase_stale(phase_modes, modes):
            update_phase(mdl, phase, modes, mask, partial_stick)
        first_stage = 0 if need_k1 else 1
        if method is None:
            err = attempt_step(
                g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
                y_stage, y_new, first_stage, rtol, atol,
            )  # fmt: skip
        else:
            if t != t_phase:
                cos_a, sin_a = dop853.forcing_phase(eta, t)
                t_phase = t
            err = dop853.attempt_step_at(
                g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
                y_stage, y_new, first_stage, rtol, atol, cos_a, sin_a,
            )  # fmt: skip
        need_k1 = False
        counters[C_STEPS] += 1
        steps_this_call += 1
        if not math.isfinite(err):
            if h < 1e-3 * clock[CLOCK_H] + 1e-300:
                return ERR_NONFINITE
            clock[CLOCK_H] = 0.1 * h
            counters[C_REJECTED] += 1
            rejected = True
            continue
        if method is None:
            h_next = next_step_size(err, h, clock[CLOCK_FACOLD])
        else:
            h_next = dop853.next_step_size(err, h, rejected, clock[CLOCK_FACOLD], clock[CLOCK_HACC])
        if err > 1.0:
            clock[CLOCK_H] = h_next
            counters[C_REJECTED] += 1
            rejected = True
            continue
        rejected = False
        # stiffness guard: steps collapsed against the motion's time scale, in a row
        if h < tol.stiff_h:
            counters[C_SMALL_STEPS] += 1
            if counters[C_SMALL_STEPS] >= tol.stiff_steps:
                return ERR_STIFF
        else:
            counters[C_SMALL_STEPS] = 0
        # ---- dense output; events: slip contacts exactly on their polynomial (DP5(4)'s
        # quartic in closed form, DOP853's through its Bernstein form), stuck ones on a
        # bound of their reaction along the dense output (both up to the first slip event)
        if method is None:
            fill_dense(y, h, ks, y_new, rc)
            theta_event, contact = first_slip_event(
                g, w_belt, rc, modes, armed, armed_next, touch_tol, event_tol / h
            )
        else:
            dop853.fill_dense_at(
                g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
                y_stage, y_new, rc, cos_a, sin_a,
            )  # fmt: skip
            theta_event, contact = first_slip_event_poly(
                g, w_belt, rc, modes, armed, armed_next, touch_tol, event_tol / h, poly
            )
        if partial_stick is not None:  # a compile-time branch: see the docstring
            if mask != 0:
                theta_stuck, stuck = first_stuck_release(
                    mdl, phase, modes, rc, t, h, min(theta_event, 1.0), event_tol, work
                )
                if theta_stuck < theta_event:
                    theta_event, contact = theta_stuck, stuck

        if contact < 0:
            # most steps hold no sample and no section point: skip the call for them
            if t + h >= t_record:
                t_record = record_until(rc, t, h, t + h, rec, counters, work.y)
                if t_record < 0.0:
                    return BUFFER_FULL
            clock[CLOCK_T] = t_end if last else t + h
            for i in range(m):
                y[i] = y_new[i]
                ks[0, i] = ks[fsal, i]
            for j in range(k):
                if modes[j] != 0:
                    armed[j] = armed_next[j]
            if mask != 0:
                # keep the linear stick invariants exact against round-off
                snap(mdl, y, modes, work.r, work.u)
                need_k1 = True
            clock[CLOCK_H] = h_next
            clock[CLOCK_FACOLD] = max(err, 1e-4)
            clock[CLOCK_HACC] = h
            continue

        t_event = t + theta_event * h
        dense_value(rc, theta_event, y_event)
        t_record = record_until(rc, t, h, t_event, rec, counters, work.y)
        if t_record < 0.0:
            return BUFFER_FULL
        for i in range(m):
            y[i] = y_event[i]
        clock[CLOCK_T] = t_event
        clock[CLOCK_H] = h_next
        clock[CLOCK_FACOLD] = max(err, 1e-4)
        clock[CLOCK_HACC] = 0.0  # the step history belongs to the phase before the switch
        need_k1 = True
        _switch(mdl, t_event, y_event, contact, run, rec, log, work)


# ---------------------------------------------------------------------------------------
# Python driver


def _grow(array: np.ndarray) -> np.ndarray:
    new = np.zeros((max(2 * array.shape[0], 16), *array.shape[1:]), dtype=array.dtype)
    new[: array.shape[0]] = array
    return new


_MESSAGES = {
    ERR_CHATTER: "chattering: more than {rate:g} stick/slip transitions within one unit of "
    "model time near t = {t:.9g}; the motion is Zeno-like or the friction parameters are "
    "degenerate (raise IntegratorOptions.max_events_per_time only if this is physical)",
    ERR_UNDERFLOW: "step size underflow near t = {t:.9g}: the vector field is too stiff "
    "or singular for rtol/atol",
    ERR_MAX_STEPS: "more than max_steps integration steps before t = {t:.9g}",
    ERR_NONFINITE: "non-finite state near t = {t:.9g}: the motion diverges",
    ERR_BREAKAWAY: "closed-form stick phase: breakaway search did not converge near t = {t:.9g}",
    ERR_MAX_EVENTS: "more than max_events transitions before t = {t:.9g}",
}


def partial_stick(mdl: KernelModel) -> bool | None:
    """The ``partial_stick`` argument of :func:`integrate` for ``mdl``: True if a set of
    stuck contacts leaves some degree of freedom free, else None (numba then compiles the
    kernel without the stick-release search such a phase needs)."""
    return True if bool(np.any(mdl.sub_full[1:] == 0)) else None


def slowest_period(model: StickSlipModel) -> float:
    """The time scale of the motion that the stiffness guard compares the steps with: the
    slowest period 2 pi / omega_min of the undamped structure M q'' + K q = 0, or the
    forcing period 2 pi / eta if that is shorter (inf for a structure without springs)."""
    omega2 = np.linalg.eigvals(np.linalg.solve(model.mass, model.stiffness)).real
    positive = omega2[omega2 > 0.0]
    period = 2.0 * math.pi / math.sqrt(positive.min()) if positive.size else math.inf
    if model.forced:
        period = min(period, 2.0 * math.pi / model.eta)
    return period


def _fastest_rate(model: StickSlipModel, y: np.ndarray, modes: np.ndarray) -> float:
    """Spectral radius of the vector field's Jacobian in the phase ``modes`` at y."""
    from chaosmeas.sim.variational import jacobian

    return float(np.abs(np.linalg.eigvals(jacobian(model, y, modes))).max())


def stiffening_parameter(model: StickSlipModel, y, modes) -> tuple[str, float, float] | None:
    """The parameter that makes the phase ``modes`` at y stiff: (name, value, exponent).

    Among the parameters on which the fastest rate |lambda|max of the phase depends
    (|lambda|max ~ value^exponent with |exponent| >= 1/2, from a 25 % change), the one
    farthest from order one, since the paper models are non-dimensional; None if the
    model cannot be rebuilt with a changed parameter or nothing qualifies."""
    from chaosmeas.sim.models.registry import replace_parameter

    y = np.asarray(y, dtype=np.float64)
    modes = np.asarray(modes, dtype=np.int64)
    rate = _fastest_rate(model, y, modes)
    friction_keys = {
        key: getattr(model.friction, attr)
        for key, attr in (("mu0", "mu0"), ("mu", "mu"), ("mu1", "mu1"), ("lambda", "lam"))
        if hasattr(model.friction, attr)
    }
    best = None
    for name, value in {**model.parameters, **friction_keys}.items():
        if value is None or not (value > 0.0) or not math.isfinite(value):
            continue
        try:
            changed = replace_parameter(model, name, 1.25 * value)
        except InputError:
            return None
        exponent = math.log(_fastest_rate(changed, y, modes) / rate) / math.log(1.25)
        if abs(exponent) < 0.5:
            continue
        if best is None or abs(math.log10(value)) > abs(math.log10(best[1])):
            best = (name, float(value), exponent)
    return best


def _stiff_message(model: StickSlipModel, options: IntegratorOptions, run: RunState) -> str:
    t, h = float(run.clock[CLOCK_T]), float(run.clock[CLOCK_H])
    period = slowest_period(model)
    rate = _fastest_rate(model, run.y, run.modes)
    where = (
        f"stiff scene: near t = {t:.6g} the explicit Runge-Kutta steps collapsed to "
        f"h = {h:.2g} for {options.stiff_steps} steps in a row, against the motion's time "
        f"scale {period:.3g} (its fastest rate is {rate * period / (2.0 * math.pi):.2g} "
        "times faster)"
    )
    culprit = stiffening_parameter(model, run.y, run.modes)
    if culprit is None:
        return (
            f"{where}; make the mass, stiffness and damping ratios less extreme, or raise "
            f"the integrator option stiff_ratio (now {options.stiff_ratio:g}) to let it run slowly"
        )
    name, value, exponent = culprit
    return (
        f"{where}: parameter {name} = {value:g} makes it stiff (the fastest rate grows like "
        f"{name}^{exponent:.2g}); choose {name} closer to 1, or raise "
        f"the integrator option stiff_ratio (now {options.stiff_ratio:g}) to let it run slowly"
    )


def _grown_recorder(rec: Recorder, counters: np.ndarray, k: int) -> Recorder:
    samples_t, samples_y = rec.samples_t, rec.samples_y
    sections_t, sections_y = rec.sections_t, rec.sections_y
    if counters[C_SAMPLES] >= samples_t.size - 1:
        samples_t, samples_y = _grow(samples_t), _grow(samples_y)
    if counters[C_SECTIONS] + k + 1 >= sections_t.size:
        sections_t, sections_y = _grow(sections_t), _grow(sections_y)
    return rec._replace(
        samples_t=samples_t, samples_y=samples_y, sections_t=sections_t, sections_y=sections_y
    )


def _grown_log(log: EventBuffer, counters: np.ndarray, k: int) -> EventBuffer:
    if log.enabled == 1 and counters[C_LOGGED] + k + 1 >= log.t.size:
        return EventBuffer(log.enabled, *(_grow(a) for a in log[1:]))
    return log


def new_recorder(
    model: StickSlipModel,
    t0: float,
    t_end: float,
    sample_rate: float | None,
    section_phase: float | None,
    transient: float,
    event_section_contact: int | None,
) -> tuple[Recorder, int]:
    """The :class:`Recorder` of a run and the index of its first stroboscopic point (the
    engine's and the tangent driver's, :func:`chaosmeas.sim.tangent.state_run`)."""
    k = model.n_contacts
    section_kind = SECTION_NONE
    phi = 0.0
    m_start = 0
    contact = -1
    if section_phase is not None:
        if not model.forced:
            raise InputError(
                "a stroboscopic section needs a forced model (an [excitation] table); "
                "autonomous models use the event section"
            )
        section_kind = SECTION_STROBOSCOPIC
        phi = float(section_phase)
        t_first = t0 + transient * 2.0 * math.pi / model.eta
        m_start = math.ceil((model.eta * t_first - phi) / (2.0 * math.pi) - 1e-9)
    elif event_section_contact is not None or not model.forced:
        contact = k - 1 if event_section_contact is None else int(event_section_contact)
        if not 0 <= contact < k:
            raise InputError(f"event section contact {contact} must be in 0..{k - 1}")
        section_kind = SECTION_EVENT
    rate = float(sample_rate) if sample_rate is not None else 0.0
    n_state = model.n_state
    n_samples = math.floor((t_end - t0) * rate * (1 + 1e-12)) + 2 if rate > 0 else 1
    if section_kind == SECTION_STROBOSCOPIC and math.isfinite(t_end):
        n_sec = max(int((t_end - t0) * model.eta / (2 * math.pi)) - int(transient) + 2, 1)
    else:
        n_sec = 256
    rec = Recorder(
        t0=t0,
        rate=rate,
        section_kind=np.int64(section_kind),
        phi=phi,
        eta=float(model.eta) if model.forced else 1.0,
        section_contact=np.int64(contact),
        samples_t=np.zeros(n_samples),
        samples_y=np.zeros((n_samples, n_state)),
        sections_t=np.zeros(n_sec),
        sections_y=np.zeros((n_sec, n_state)),
    )
    return rec, m_start


def event_buffer(n_state: int, log_events: bool) -> EventBuffer:
    """The event log's buffer (empty and disabled without ``log_events``)."""
    n_ev = 1024 if log_events else 0
    return EventBuffer(
        enabled=np.int64(1 if log_events else 0),
        t=np.zeros(n_ev),
        contact=np.zeros(n_ev, dtype=np.int64),
        mode_from=np.zeros(n_ev, dtype=np.int64),
        mode_to=np.zeros(n_ev, dtype=np.int64),
        y=np.zeros((n_ev, n_state)),
    )


def finished_trajectory(
    model: StickSlipModel,
    run: RunState,
    rec: Recorder,
    log: EventBuffer,
    initial_modes: np.ndarray,
    transient: float,
    status: Status,
) -> Trajectory:
    """The :class:`Trajectory` of a finished run (buffers cut to what was recorded): of
    :func:`simulate` and of the tangent driver's state runs."""
    counters = run.counters
    n_s = counters[C_SAMPLES]
    n_sec_found = counters[C_SECTIONS]
    section_kind = int(rec.section_kind)
    first = int(transient) if section_kind == SECTION_EVENT else 0
    n_log = counters[C_LOGGED]
    events = EventLog(
        t=log.t[:n_log].copy(),
        contact=log.contact[:n_log].copy(),
        mode_from=log.mode_from[:n_log].copy(),
        mode_to=log.mode_to[:n_log].copy(),
        y=log.y[:n_log].copy(),
    )
    kind = {SECTION_NONE: "none", SECTION_STROBOSCOPIC: "stroboscopic", SECTION_EVENT: "event"}
    contact = int(rec.section_contact)
    return Trajectory(
        t=rec.samples_t[:n_s].copy(),
        y=rec.samples_y[:n_s].copy(),
        state_names=model.state_names,
        section_t=rec.sections_t[first:n_sec_found].copy(),
        section_y=rec.sections_y[first:n_sec_found].copy(),
        section_kind=kind[section_kind],
        section_contact=None if contact < 0 else contact,
        events=events,
        initial_modes=initial_modes,
        final_t=float(run.clock[CLOCK_T]),
        final_y=run.y.copy(),
        final_modes=run.modes.copy(),
        n_steps=int(counters[C_STEPS]),
        n_rejected=int(counters[C_REJECTED]),
        n_events=int(counters[C_EVENTS]),
        status=status,
    )


def model_tolerances(model: StickSlipModel, options: IntegratorOptions) -> Tolerances:
    """The kernel's tolerances for ``model``: ``options`` with the step limited to an
    eighth of a forcing period for a forced model, and the slowest period of its motion
    for the stiffness guard (used by :func:`simulate` and the tangent driver alike)."""
    h_max = options.h_max
    if model.forced:
        h_max = min(h_max, 2.0 * math.pi / model.eta / 8.0)
    return kernel_tolerances(options, h_max, slowest_period(model))


def checked_start(
    model: StickSlipModel, y0, t0: float, t_end: float, transient: float = 0.0
) -> tuple[np.ndarray, float, float]:
    """(y, t0, t_end) of a run, checked: the initial state as a fresh float array of
    ``model.n_state`` finite numbers, t_end not before t0, a transient >= 0 (the checks of
    :func:`simulate` and of the tangent driver's runs)."""
    y = np.array(y0, dtype=np.float64).ravel()
    if y.size != model.n_state or not np.all(np.isfinite(y)):
        raise InputError(
            f"initial state must be {model.n_state} finite numbers {model.state_names}, got {y0!r}"
        )
    t0 = float(t0)
    t_end = float(t_end)
    if not (t_end >= t0):
        raise InputError(f"t_end = {t_end} must not be before t0 = {t0}")
    if transient < 0:
        raise InputError(f"transient {transient!r} must be >= 0")
    return y, t0, t_end


def simulate(
    model: StickSlipModel,
    y0,
    t_end: float,
    *,
    t0: float = 0.0,
    options: IntegratorOptions | None = None,
    sample_rate: float | None = None,
    section_phase: float | None = None,
    transient: float = 0.0,
    event_section_contact: int | None = None,
    progress: Callable[[float], None] | None = None,
    log_events: bool = True,
    section_target: int | None = None,
) -> Trajectory:
    """Integrate ``model`` from (t0, y0) to t_end (model time), event-driven.

    sample_rate: uniform samples at t0 + k/rate. section_phase phi (forced models):
    stroboscopic points at eta t = phi + 2 pi m, recorded from ``transient`` forcing periods
    after t0 on. Autonomous models always get an event section (state at each stick ->
    slip of ``event_section_contact``, default the last contact); there ``transient``
    counts section crossings to drop. ``section_target`` ends the run early once that
    many section points (including dropped ones) exist. ``progress(t)`` is called between
    compiled segments.
    """
    options = options or IntegratorOptions()
    y, t0, t_end = checked_start(model, y0, t0, t_end, transient)
    if sample_rate is not None and not (sample_rate > 0 and math.isfinite(sample_rate)):
        raise InputError(f"sample rate {sample_rate!r} must be a positive number")
    k = model.n_contacts
    rec, m_start = new_recorder(
        model, t0, t_end, sample_rate, section_phase, transient, event_section_contact
    )
    log = event_buffer(model.n_state, log_events)
    mdl: KernelModel = kernel_model(model)
    tol = model_tolerances(model, options)
    counters = np.zeros(N_COUNTERS, dtype=np.int64)
    counters[C_SECTION_NEXT] = m_start
    method = scheme(options.method)
    stick_search = partial_stick(mdl)
    modes = np.zeros(k, dtype=np.int64)
    run = RunState(
        y=y,
        modes=modes,
        clock=np.array([t0, 1e-3, 1e-4, t0, 0.0]),
        counters=counters,
        armed=np.zeros(k, dtype=np.int64),
    )
    stop = Stop(
        t_end=t_end,
        step_budget=np.int64(200_000 if progress is not None else 2**62),
        section_target=np.int64(-1 if section_target is None else section_target),
    )
    # integrate has one specialisation per method and partial_stick: announce the one
    # this scene needs
    announce_compilation(
        (integrate, (mdl, tol, run, rec, log, stop, method, stick_search)), decide_initial_modes
    )
    decide_initial_modes(mdl, t0, y, modes)  # y and modes of run, in place
    initial_modes = modes.copy()
    while True:
        code = integrate(mdl, tol, run, rec, log, stop, method, stick_search)
        if code in (DONE, SECTION_TARGET):
            break
        if code == YIELDED:
            progress(float(run.clock[CLOCK_T]))
            continue
        if code == BUFFER_FULL:
            rec = _grown_recorder(rec, counters, k)
            log = _grown_log(log, counters, k)
            continue
        if code == ERR_STIFF:
            raise InputError(_stiff_message(model, options, run))
        raise SimulationError(
            _MESSAGES[code].format(t=run.clock[CLOCK_T], rate=options.max_events_per_time)
        )
    if progress is not None:
        progress(float(run.clock[CLOCK_T]))
    status = Status.REACHED_END if code == DONE else Status.SECTION_TARGET
    return finished_trajectory(model, run, rec, log, initial_modes, transient, status)


# numba's cache stamp covers the defining file only; the kernels compile in these modules.
# Every compiled function of them is guarded, not the kernel alone: a callee loaded from
# its own cache (observe.record_interval, events' dense-output searches) keeps the
# dense_value it was compiled with when integrator.py changes (this gave DOP853 samples
# of the 5-row interpolant, errors 1e-8, until the callees' caches were dropped)
_ENGINE_MODULES = (
    sys.modules[__name__],
    dynamics,
    events,
    integrator,
    dop853,
    bernstein,
    observe,
    friction,
)
for _module in _ENGINE_MODULES:
    for _value in list(vars(_module).values()):
        if getattr(_value, "__module__", None) == _module.__name__ and hasattr(_value, "_cache"):
            refresh_if_sources_changed(_value, *_ENGINE_MODULES)
# (decide_initial_modes, of dynamics, is among them: a second guard with other modules
# would see another fingerprint and drop its cache on every import)

__all__ = [
    "IntegratorOptions",
    "Status",
    "Trajectory",
    "checked_start",
    "contact_reactions",
    "contact_slip_velocity",
    "event_buffer",
    "finished_trajectory",
    "kernel_model",
    "new_recorder",
    "partial_stick",
    "simulate",
    "slowest_period",
    "stiffening_parameter",
]
