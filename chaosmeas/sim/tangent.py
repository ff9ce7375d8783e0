"""The tangent flow integrated with the state, under the engine's error control.

The Lyapunov exponents of :mod:`chaosmeas.sim.lyapunov` need the variational equations
dQ/dt = J(y(t), modes) Q (Jacobians of :mod:`chaosmeas.sim.variational`) along the
engine's trajectory. Here they are integrated inside one compiled driver together with
the state, with the engine's own parts:

* the state takes exactly the engine's steps with the engine's method, DP5(4)
  (:mod:`chaosmeas.sim.integrator`) or DOP853 (:mod:`chaosmeas.sim.dop853`): the same
  stepper, step-size control and dense output, the same events on it (DOP853's through
  :mod:`chaosmeas.sim.bernstein`) and the same closed-form stick phases, so its trajectory
  is the one :func:`chaosmeas.sim.engine.simulate` computes;
* the tangent columns take the same Runge-Kutta stages: the stage derivative of a column
  is J(y_s) Q_s with y_s the state's stage value, i.e. the Runge-Kutta method applied to
  the augmented system (y, Q) (Hairer, Norsett & Wanner, *Solving ODEs I*, II.5 and the
  variational equation I.14): DP5(4)'s seven stages, or DOP853's twelve with its weights
  b (its three extra dense-output stages and the last one f(t + h, y_new) likewise, for
  the tangent's 7th-order dense output). Their dense output is the state's continuous
  extension applied column by column (:func:`tangent_dense_dp54`,
  :func:`tangent_dense_dop853`);
* optionally (``tangent_error``) the tangent columns enter the error norm too (the
  method's own norm over all m + m k components, the columns being orthonormal after
  every step: Hairer's err of DOPRI5, or DOP853's |h| E5^2 / sqrt(N (E5^2 + 0.01 E3^2))
  with the sums E5^2, E3^2 over state and columns, see :mod:`chaosmeas.sim.dop853`);
* at every located transition Q <- S Q with the saltation matrix S (Mueller 1995; Leine &
  Nijmeijer 2004, eq. 7.23) of :func:`chaosmeas.sim.variational.saltation`;
* Gram-Schmidt (modified, twice) at the end of every step and at every event, log R_ii
  accumulated per direction (Benettin et al. 1980). The running sums at the sample times
  the caller asks for are read from the dense output of Q (a QR of Q(t_s) on a copy), so
  the samples do not cut the steps.

The tableau enters the tangent stages only through the arrays (A, b, e) handed to
:func:`tangent_stages` and :func:`tangent_update`. The driver takes the engine's method
argument (:func:`chaosmeas.sim.integrator.scheme`: None for DP5(4)) and selects each
method's functions as the engine does, by ``if method is None:`` statements numba prunes
before typing, one compiled driver per method.

The same driver without tangent columns (:func:`state_run`) is the engine's run of the
state alone, with the engine's section recorder on the same dense output: a Lyapunov run's
warm-up and section probe take it, so that a first ``chaosmeas lyapunov`` compiles this one
kernel and not the engine's beside it (issue 16: two kernels of the same size, about 29 s
of compilation each).

A stick makes S singular: the column that collapses there (|R_ii| below COLLAPSE_TOL
times the size of S) is dropped (exponent minus infinity). For an autonomous model the
first column is held on the flow f(y) at every QR (its exponent is the trivial 0).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit

from chaosmeas.errors import InputError, SimulationError
from chaosmeas.sim import bernstein, dop853, dynamics, events, integrator, observe, variational
from chaosmeas.sim.bernstein import first_slip_event_poly, poly_scratch
from chaosmeas.sim.compiled import COMPILED_ONLY, announce_compilation, refresh_if_sources_changed
from chaosmeas.sim.dop853 import (
    DOP_A,
    DOP_B,
    DOP_E3,
    DOP_E5,
    DOP_FSAL,
    DOP_STAGES,
    DOP_STAGES_DENSE,
    dense_rows,
)
from chaosmeas.sim.dynamics import (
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
from chaosmeas.sim.engine import (
    BUFFER_FULL,
    CLOCK_T,
    DONE,
    ERR_BREAKAWAY,
    ERR_CHATTER,
    ERR_MAX_EVENTS,
    ERR_MAX_STEPS,
    ERR_NONFINITE,
    ERR_STIFF,
    ERR_UNDERFLOW,
    N_CLOCK,
    SECTION_TARGET,
    IntegratorOptions,
    RunState,
    Status,
    Trajectory,
    checked_start,
    event_buffer,
    finished_trajectory,
    model_tolerances,
    new_recorder,
    partial_stick,
    simulate,
)
from chaosmeas.sim.events import (
    first_slip_event,
    first_stuck_release,
    new_scratch,
    stuck_breakaway,
)
from chaosmeas.sim.integrator import (
    DP_A,
    DP_DENSE_ROWS,
    DP_STAGES,
    E1,
    E3,
    E4,
    E5,
    E6,
    E7,
    attempt_step,
    dense_value,
    fill_dense,
    linear_dense,
    new_stepper,
    next_step_size,
    scheme,
)
from chaosmeas.sim.models import friction
from chaosmeas.sim.models.friction import dmu_slip
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.observe import (
    C_EVENTS,
    C_REJECTED,
    C_SECTIONS,
    C_STEPS,
    N_COUNTERS,
    SECTION_EVENT,
    SECTION_NONE,
    Recorder,
    next_record_time,
    record_until,
)
from chaosmeas.sim.variational import (
    flow,
    projected_inverse_mass,
    saltation,
    workspace,
)

# |R_ii| below this (relative to the saltation matrix's size) right after a stick: the
# direction collapsed onto the constraint (exact zero up to round-off, ~1e-16)
COLLAPSE_TOL = 1e-8
# the error weights of DP5(4) (b - b_hat) as a row over the stages, for the tangent norm
DP_E = np.array([E1, 0.0, E3, E4, E5, E6, E7])
# the weights b of the solution: DP5's last stage row (FSAL)
DP_B = DP_A[DP_STAGES - 1].copy()


# ---------------------------------------------------------------------------------------
# compiled pieces: tangent stages, Gram-Schmidt, saltation on the columns


@njit(cache=True, error_model="numpy", inline="always")
def phase_jacobian(g, fp, fcode, v0, vs, lin, slip_dir, modes, y, jac):
    """jac <- the Jacobian at y of the assembled phase's vector field
    (:func:`chaosmeas.sim.dynamics.phase_field`): p' = lin y + drive cos(eta t) + const
    + sum_j slip_dir[j] mu_j(s_j v_r,j), so d p'/d y = lin + sum over slipping contacts of
    slip_dir[j] mu_j' s_j vs G_j (on the p columns), and d q'/d p = I. The same matrix
    as :func:`chaosmeas.sim.variational.jacobian_at`, from the operators the stages use
    (the arrays one by one, see :func:`chaosmeas.sim.integrator.attempt_step`)."""
    n = g.shape[1]
    m = 2 * n
    for i in range(n):
        for col in range(m):
            jac[2 * i, col] = 0.0
            jac[2 * i + 1, col] = lin[i, col]
        jac[2 * i, 2 * i + 1] = 1.0
    for j in range(g.shape[0]):
        s_j = modes[j]
        if s_j == 0:
            continue
        w = 0.0
        for col in range(n):
            w += g[j, col] * y[2 * col + 1]
        slope = dmu_slip(fcode, fp, s_j * (vs * w - v0)) * s_j * vs
        for i in range(n):
            coeff = slip_dir[j, i] * slope
            for col in range(n):
                jac[2 * i + 1, 2 * col + 1] += coeff * g[j, col]


@njit(cache=True, error_model="numpy", inline="always")
def tangent_stages(
    g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, a, first, last, qt, kc, kq, q_stage,
    y_s, jac,
):  # fmt: skip
    """Stage derivatives first..last-1 of the tangent columns for the step of size h from
    (y, Q).

    g ... slip_dir: the model's contacts and friction law and the assembled phase's
    operators (see :func:`phase_jacobian`); ks: the state's stage derivatives of the same
    step (rows), a: the tableau's stage matrix; qt[c] is column c of Q (c < kc),
    kq[c, st] <- J(y_st) (Q_c + h sum_j a[st, j] kq[c, j]) with
    y_st = y + h sum_j a[st, j] ks[j] the state's stage value."""
    m = y.size
    for st in range(first, last):
        for i in range(m):
            acc = 0.0
            for prior in range(st):
                acc += a[st, prior] * ks[prior, i]
            y_s[i] = y[i] + h * acc
        phase_jacobian(g, fp, fcode, v0, vs, lin, slip_dir, modes, y_s, jac)
        for c in range(kc):
            for i in range(m):
                acc = 0.0
                for prior in range(st):
                    acc += a[st, prior] * kq[c, prior, i]
                q_stage[i] = qt[c, i] + h * acc
            for i in range(m):
                acc = 0.0
                for col in range(m):
                    acc += jac[i, col] * q_stage[col]
                kq[c, st, i] = acc


@njit(cache=True, error_model="numpy", inline="always")
def tangent_update(h, qt, kc, kq, b, q_new):
    """q_new[c] <- Q_c + h sum_j b[j] kq[c, j] over the weights b of the solution."""
    m = qt.shape[1]
    for c in range(kc):
        for i in range(m):
            acc = 0.0
            for st in range(b.size):
                acc += b[st] * kq[c, st, i]
            q_new[c, i] = qt[c, i] + h * acc


@njit(cache=True, error_model="numpy", inline="always")
def scaled_error_sum(err2, q, kq, e, factor, q_new, rtol, atol):
    """err2 + sum_i (factor sum_s e[s] kq[s, i] / sc_i)^2 with sc_i = atol + rtol
    max(|q_i|, |q_new,i|): the squared error estimate of one vector (the state or a
    tangent column) of a step, scaled as the engine scales the state's, for the error row
    e, added term by term to the running sum err2."""
    for i in range(q.size):
        est = 0.0
        for st in range(e.size):
            est += e[st] * kq[st, i]
        scale = atol + rtol * max(abs(q[i]), abs(q_new[i]))
        err2 += (factor * est / scale) ** 2
    return err2


@njit(cache=True, error_model="numpy", inline="always")
def tangent_step_dp54(g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, y_new, qt, kc, kq,
                      q_new, q_stage, y_s, jac, err_state, tangent_error, rtol, atol):  # fmt: skip
    """The tangent columns' part of a DP5(4) step after the state's (stages ks, y_new, its
    error norm err_state): kq <- the columns' stage derivatives, q_new <- the columns at
    t + h. Returns the norm the step control takes: err_state, or with ``tangent_error``
    Hairer's err over the state and the columns."""
    tangent_stages(g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, DP_A, 0, DP_STAGES,
                   qt, kc, kq, q_stage, y_s, jac)  # fmt: skip
    tangent_update(h, qt, kc, kq, DP_B, q_new)
    if not tangent_error:
        return err_state
    # Hairer's err of DOPRI5, sqrt(sum / N), over the state's m and the columns' m kc entries
    m = y.size
    err2 = 0.0
    for c in range(kc):
        err2 = scaled_error_sum(err2, qt[c], kq[c], DP_E, h, q_new[c], rtol, atol)
    return math.sqrt((err_state * err_state * m + err2) / (m + m * kc))


@njit(cache=True, error_model="numpy", inline="always")
def tangent_step_dop853(g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, y_new, qt, kc,
                        kq, q_new, q_stage, y_s, jac, err_state, tangent_error, rtol,
                        atol):  # fmt: skip
    """The tangent columns' part of a DOP853 step, as :func:`tangent_step_dp54`: the
    twelve stages of the step, the 8th-order weights b, and with ``tangent_error`` DOP853's
    norm over the state and the columns."""
    tangent_stages(g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, DOP_A, 0, DOP_STAGES,
                   qt, kc, kq, q_stage, y_s, jac)  # fmt: skip
    tangent_update(h, qt, kc, kq, DOP_B, q_new)
    if not tangent_error:
        return err_state
    # DOP853's norm with the 5th- and 3rd-order sums over the state and the columns
    err5 = scaled_error_sum(0.0, y, ks, DOP_E5, 1.0, y_new, rtol, atol)
    err3 = scaled_error_sum(0.0, y, ks, DOP_E3, 1.0, y_new, rtol, atol)
    for c in range(kc):
        err5 = scaled_error_sum(err5, qt[c], kq[c], DOP_E5, 1.0, q_new[c], rtol, atol)
        err3 = scaled_error_sum(err3, qt[c], kq[c], DOP_E3, 1.0, q_new[c], rtol, atol)
    if err5 == 0.0 and err3 == 0.0:
        return 0.0
    return abs(h) * err5 / math.sqrt(y.size * (1 + kc) * (err5 + 0.01 * err3))


@njit(cache=True, error_model="numpy", inline="always")
def tangent_dense_dp54(h, qt, kc, kq, q_new, rq):
    """rq[c] <- the CONTD5 rows of column c over an accepted DP5(4) step."""
    for c in range(kc):
        fill_dense(qt[c], h, kq[c], q_new[c], rq[c])


@njit(cache=True, error_model="numpy", inline="always")
def tangent_dense_dop853(g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, qt, kc, kq,
                         q_new, rq, q_stage, y_s, jac):  # fmt: skip
    """rq[c] <- the CONTD8 rows of column c over an accepted DOP853 step, after the
    state's (:func:`chaosmeas.sim.dop853.fill_dense_at`: its last and extra stages are in
    ks); the columns' last stage (row b: at y_new, Q_new) and three extra ones here."""
    tangent_stages(g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, DOP_A, DOP_FSAL,
                   DOP_STAGES_DENSE, qt, kc, kq, q_stage, y_s, jac)  # fmt: skip
    for c in range(kc):
        dense_rows(qt[c], h, kq[c], q_new[c], rq[c])


@njit(**COMPILED_ONLY)
def gram_schmidt(q, k, sums, collapse_tol):
    """Orthonormalise the rows 0..k-1 of q (the tangent columns; modified Gram-Schmidt,
    twice) and add log |R_ii| to sums[i]. A row whose norm falls below collapse_tol times
    its norm before orthogonalisation is dropped (later rows shift up). Returns the new
    number of rows."""
    m = q.shape[1]
    i = 0
    while i < k:
        before = 0.0
        for r in range(m):
            before += q[i, r] * q[i, r]
        before = math.sqrt(before)
        for _ in range(2):
            for c in range(i):
                dot = 0.0
                for r in range(m):
                    dot += q[c, r] * q[i, r]
                for r in range(m):
                    q[i, r] -= dot * q[c, r]
        norm = 0.0
        for r in range(m):
            norm += q[i, r] * q[i, r]
        norm = math.sqrt(norm)
        if norm <= collapse_tol * before or norm < 1e-300:
            for c in range(i, k - 1):
                sums[c] = sums[c + 1]
                for r in range(m):
                    q[c, r] = q[c + 1, r]
            sums[k - 1] = 0.0
            k -= 1
            continue
        for r in range(m):
            q[i, r] /= norm
        sums[i] += math.log(norm)
        i += 1
    return k


@njit(**COMPILED_ONLY)
def set_flow_column(mdl, t, y, modes, q, vwork, reference_norm):
    """Row 0 of q <- f(t, y) / reference_norm (the propagated flow direction, exactly).
    Returns |f(t, y)|."""
    fy = vwork[6]
    flow(mdl, t, y, modes, vwork, fy)
    return set_direction_row(q, fy, reference_norm)


@njit(cache=True, error_model="numpy", inline="always")
def set_direction_row(q, fy, reference_norm):
    """Row 0 of q <- fy / reference_norm; returns |fy|."""
    norm = 0.0
    for i in range(fy.size):
        norm += fy[i] * fy[i]
    norm = math.sqrt(norm)
    for i in range(fy.size):
        q[0, i] = fy[i] / reference_norm
    return norm


@njit(**COMPILED_ONLY)
def apply_saltation(sal, q, k, tmp):
    """q[c] <- S q[c] for the rows c < k; returns max(1, max |S_rc|) (the scale of S)."""
    m = q.shape[1]
    size = 1.0
    for r in range(m):
        for c in range(m):
            size = max(size, abs(sal[r, c]))
    for c in range(k):
        for r in range(m):
            acc = 0.0
            for col in range(m):
                acc += sal[r, col] * q[c, col]
            tmp[r] = acc
        for r in range(m):
            q[c, r] = tmp[r]
    return size


@njit(**COMPILED_ONLY)
def project_on_stick(mdl, modes, q, tmp_q):
    """Project the velocity parts of the tangent rows onto the stick constraints of
    ``modes`` (Pi_S = (Pi_S M^-1) M): a start with stuck contacts."""
    n = q.shape[1] // 2
    mask = stuck_mask(modes)
    if mask == 0:
        return
    pm = np.empty((n, n))
    projected_inverse_mass(mdl, mask, pm)
    mass = np.linalg.inv(mdl.minv)
    for c in range(q.shape[0]):
        for i in range(n):
            acc = 0.0
            for a in range(n):
                for b in range(n):
                    acc += pm[i, a] * mass[a, b] * q[c, 2 * b + 1]
            tmp_q[i] = acc
        for i in range(n):
            q[c, 2 * i + 1] = tmp_q[i]


@njit(**COMPILED_ONLY)
def _record_sums(q, kc, sums, scratch_q, scratch_sums, autonomous, flow_norm, mdl, t, y_s,
                 modes, vwork, sums_out, k_out, i_s):  # fmt: skip
    """sums_out[i_s] <- the running log sums with the QR of the tangent rows q at a sample
    (on copies: the integration's Q and sums are not touched)."""
    m = q.shape[1]
    for c in range(kc):
        scratch_sums[c] = sums[c]
        for i in range(m):
            scratch_q[c, i] = q[c, i]
    for c in range(kc, m):
        scratch_sums[c] = 0.0
    if autonomous:
        set_flow_column(mdl, t, y_s, modes, scratch_q, vwork, flow_norm)
    k = gram_schmidt(scratch_q, kc, scratch_sums, 1e-300)
    for c in range(m):
        sums_out[i_s, c] = scratch_sums[c]
    k_out[i_s] = k


# ---------------------------------------------------------------------------------------
# the driver


class StateWatch(NamedTuple):
    """What the tangent driver records of the state itself, and when it stops early: the
    engine's section recorder (:class:`~chaosmeas.sim.observe.Recorder`, stroboscopic or
    event section, no uniform samples) with its counters, and the engine's section target
    (stop once that many section points exist; -1: never). A :func:`state_run` needs it;
    a :func:`tangent_run` records nothing (section kind none)."""

    rec: Recorder
    counters: np.ndarray
    section_target: np.int64


@njit(cache=True, error_model="numpy")
def integrate_tangent(mdl, tol, y, modes, t0, t_end, s_t, autonomous, tangent_error,
                      sums_out, k_out, stats, method, partial_stick, directions,
                      watch):  # fmt: skip
    """Integrate the state y (modes ``modes``, both updated in place) from t0 to t_end
    with the tangent columns Q (start: identity, projected onto a stick), as the engine's
    :func:`~chaosmeas.sim.engine.integrate` does the state alone (same steps, events and
    stick phases). sums_out[i], k_out[i] <- the accumulated log R_ii and the number of
    columns left at the sample times s_t[i] (increasing, in (t0, t_end]). stats <-
    (steps, rejected, events). method: the engine's method argument
    (:func:`chaosmeas.sim.integrator.scheme`: None for DP5(4), a DOP853 tag otherwise;
    one compiled driver per method, the DP5(4) one without DOP853's code);
    partial_stick: as for the engine's kernel (None compiles it without the stuck-release
    search, :func:`chaosmeas.sim.engine.partial_stick`). directions: carry the tangent
    columns (False: the state alone, with no tangent work; a runtime flag, not a compiled
    branch, so that a Lyapunov run's warm-up and section probe share this one compiled
    driver). watch: :class:`StateWatch`, the section points recorded as the engine
    records them (:func:`chaosmeas.sim.observe.record_interval` on the same dense output,
    the event section's state after the switch) and the section target.
    Returns (code, t): an engine code (DONE, SECTION_TARGET, BUFFER_FULL, ERR_*)."""
    rtol, atol, event_tol = tol.rtol, tol.atol, tol.event_tol
    rec, counters, section_target = watch.rec, watch.counters, watch.section_target
    sections_t, sections_y = rec.sections_t, rec.sections_y
    section_room = sections_t.size
    event_section = rec.section_kind == SECTION_EVENT
    section_contact = rec.section_contact
    t_record = next_record_time(rec, counters)
    autonomous = autonomous and directions  # the flow column is a tangent direction
    k = modes.size
    m = y.size
    n = m // 2
    if method is None:  # DP5(4); every "method is None" is a compile-time branch
        stepper = new_stepper(m, DP_STAGES, DP_DENSE_ROWS)
        fsal = DP_STAGES - 1
    else:
        stepper = new_stepper(m, DOP_STAGES_DENSE, dop853.DOP_DENSE_ROWS)
        fsal = method.fsal
    ks, y_stage, y_new, rc = stepper.ks, stepper.y_stage, stepper.y_new, stepper.dense
    poly = poly_scratch(rc.shape[0])
    phase = new_phase(n, k)
    lin, drive, const, slip_dir = phase.lin, phase.drive, phase.const, phase.slip_dir
    phase_modes = phase.modes
    g, fp, fcode, eta = mdl.contacts, mdl.friction_params, mdl.friction_code, mdl.eta
    v0, vs, sub_full = mdl.v0, mdl.velocity_scale, mdl.sub_full
    w_belt = v0 / vs
    work = new_scratch(n, k, rc.shape[0])
    vwork = workspace(n, k)
    y_event = np.empty(m)
    y_minus = np.empty(m)
    armed = np.zeros(k, dtype=np.int64)
    armed_next = np.zeros(k, dtype=np.int64)
    before = np.empty(k, dtype=np.int64)
    touch_tol = atol + rtol * abs(w_belt)
    # the tangent: rows of qt are the columns of Q
    qt = np.zeros((m, m))
    q_new = np.zeros((m, m))
    q_event = np.zeros((m, m))
    kq = np.zeros((m, ks.shape[0], m))
    rq = np.zeros((m, rc.shape[0], m))
    q_stage = np.empty(m)
    y_s = np.empty(m)
    jac = np.empty((m, m))
    sal = np.empty((m, m))
    tmp = np.empty(m)
    scratch_q = np.empty((m, m))
    scratch_sums = np.empty(m)
    sums = np.zeros(m)
    rec_y = np.empty(m)
    for i in range(m):
        qt[i, i] = 1.0
    if directions:
        project_on_stick(mdl, modes, qt, tmp)
    t = t0
    flow_norm = 1.0
    flow_new = 1.0
    if autonomous:
        flow_norm = set_flow_column(mdl, t, y, modes, qt, vwork, 1.0)
        for i in range(m):
            qt[0, i] /= flow_norm
    kc = gram_schmidt(qt, m, sums, COLLAPSE_TOL) if directions else 0
    for i in range(m):
        sums[i] = 0.0
    h_clock = 1e-3
    # DOP853: cos and sin of eta t at the step's start (t_phase: the t they belong to)
    cos_a, sin_a, t_phase = 1.0, 0.0, math.nan
    facold = 1e-4
    h_acc = 0.0  # the last accepted step (DOP853's predictive control; 0 after a switch)
    window = t0
    window_events = 0
    small_steps = 0
    n_steps = 0
    n_rejected = 0
    n_events = 0
    need_k1 = True
    rejected = False  # the last step attempt was rejected (as in the engine, for DOP853)
    i_s = np.int64(0)  # not a literal 0: one compiled _record_sums (see stuck_mask)
    n_s = s_t.size
    code = DONE
    while True:
        if t - window >= 1.0:
            window = t
            window_events = 0
        if t >= t_end:
            break
        if section_target >= 0 and counters[C_SECTIONS] >= section_target:
            code = SECTION_TARGET
            break
        if n_steps >= tol.max_steps:
            code = ERR_MAX_STEPS
            break
        if counters[C_SECTIONS] > section_room:
            code = BUFFER_FULL
            break
        if window_events > tol.max_events_per_time:
            code = ERR_CHATTER
            break
        if tol.max_events >= 0 and n_events > tol.max_events:
            code = ERR_MAX_EVENTS
            break
        mask = stuck_mask(modes)
        contact = -1
        if sub_full[mask] == 1:
            # every dof stuck: q(t) = q0 + p (t - t_a), dq' = dp (Pi_S = 0: dp' = 0)
            for i in range(n):
                y[2 * i + 1] = mdl.sub_p[mask, i]
            t_b, hit = stuck_breakaway(mdl, t, y, mask, t_end, event_tol, work.la, work.lb, work.lc)
            if hit == -2:
                code = ERR_BREAKAWAY
                break
            while i_s < n_s and s_t[i_s] <= t_b:
                span = s_t[i_s] - t
                for i in range(m):
                    y_s[i] = y[i]
                for i in range(n):
                    y_s[2 * i] += y[2 * i + 1] * span
                for c in range(kc):
                    for i in range(m):
                        q_event[c, i] = qt[c, i]
                    for i in range(n):
                        q_event[c, 2 * i] += qt[c, 2 * i + 1] * span
                _record_sums(q_event, kc, sums, scratch_q, scratch_sums, autonomous,
                             flow_norm, mdl, s_t[i_s], y_s, modes, vwork, sums_out, k_out,
                             i_s)  # fmt: skip
                i_s += 1
            span = t_b - t
            if t_b >= t_record:  # the section points of the phase, as the engine's
                linear_dense(rc, y, span)
                t_record = record_until(rc, t, span, t_b, rec, counters, rec_y)
                if t_record < 0.0:
                    code = BUFFER_FULL
                    break
            for i in range(n):
                y[2 * i] += y[2 * i + 1] * span
            for c in range(kc):
                for i in range(n):
                    qt[c, 2 * i] += qt[c, 2 * i + 1] * span
            t = t_b
            n_steps += 1
            need_k1 = True
            if autonomous:
                flow_new = set_flow_column(mdl, t, y, modes, qt, vwork, flow_norm)
            kc = gram_schmidt(qt, kc, sums, 1e-300)
            if autonomous:
                flow_norm = flow_new
            if hit < 0:
                continue
            contact = hit
            for i in range(m):
                y_minus[i] = y[i]
        else:
            h = min(h_clock, tol.h_max)
            last = False
            if t + h >= t_end:
                h = t_end - t
                last = True
            resolution = 8.0 * 2.220446049250313e-16 * max(1.0, abs(t))
            if last and h <= resolution:
                # as the engine: the time left is below the resolution of t
                if t_end >= t_record:
                    linear_dense(rc, y, h)
                    t_record = record_until(rc, t, h, t_end, rec, counters, rec_y)
                    if t_record < 0.0:
                        code = BUFFER_FULL
                        break
                for i in range(n):
                    y[2 * i] += y[2 * i + 1] * h
                for c in range(kc):
                    for i in range(n):
                        qt[c, 2 * i] += qt[c, 2 * i + 1] * h
                t = t_end
                continue
            if h <= resolution:
                code = ERR_UNDERFLOW
                break
            if phase_stale(phase_modes, modes):
                update_phase(mdl, phase, modes, mask, partial_stick)
            first_stage = 0 if need_k1 else 1
            if method is None:
                err = attempt_step(
                    g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
                    y_stage, y_new, first_stage, rtol, atol,
                )  # fmt: skip
            else:
                if t != t_phase:  # the forcing's phase once per step start, as the engine
                    cos_a, sin_a = dop853.forcing_phase(eta, t)
                    t_phase = t
                err = dop853.attempt_step_at(
                    g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y, ks,
                    y_stage, y_new, first_stage, rtol, atol, cos_a, sin_a,
                )  # fmt: skip
            need_k1 = False
            n_steps += 1
            if not math.isfinite(err):
                if h < 1e-3 * h_clock + 1e-300:
                    code = ERR_NONFINITE
                    break
                h_clock = 0.1 * h
                n_rejected += 1
                rejected = True
                continue
            if directions and (err <= 1.0 or tangent_error):
                if method is None:
                    err = tangent_step_dp54(
                        g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, y_new, qt, kc,
                        kq, q_new, q_stage, y_s, jac, err, tangent_error, rtol, atol,
                    )  # fmt: skip
                else:
                    err = tangent_step_dop853(
                        g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, y_new, qt, kc,
                        kq, q_new, q_stage, y_s, jac, err, tangent_error, rtol, atol,
                    )  # fmt: skip
                if not math.isfinite(err):
                    err = 2.0
            if method is None:
                h_next = next_step_size(err, h, facold)
            else:
                h_next = dop853.next_step_size(err, h, rejected, facold, h_acc)
            if err > 1.0:
                h_clock = h_next
                n_rejected += 1
                rejected = True
                continue
            rejected = False
            if h < tol.stiff_h:
                small_steps += 1
                if small_steps >= tol.stiff_steps:
                    code = ERR_STIFF
                    break
            else:
                small_steps = 0
            if method is None:
                fill_dense(y, h, ks, y_new, rc)
                if directions:
                    tangent_dense_dp54(h, qt, kc, kq, q_new, rq)
                theta_event, contact = first_slip_event(
                    g, w_belt, rc, modes, armed, armed_next, touch_tol, event_tol / h
                )
            else:
                dop853.fill_dense_at(
                    g, fp, fcode, v0, vs, eta, lin, drive, const, slip_dir, modes, t, h, y,
                    ks, y_stage, y_new, rc, cos_a, sin_a,
                )  # fmt: skip
                if directions:
                    tangent_dense_dop853(
                        g, fp, fcode, v0, vs, lin, slip_dir, modes, h, y, ks, qt, kc, kq,
                        q_new, rq, q_stage, y_s, jac,
                    )  # fmt: skip
                theta_event, contact = first_slip_event_poly(
                    g, w_belt, rc, modes, armed, armed_next, touch_tol, event_tol / h, poly
                )
            if partial_stick is not None:  # a compile-time branch, as in the engine
                if mask != 0:
                    theta_stuck, stuck = first_stuck_release(
                        mdl, phase, modes, rc, t, h, min(theta_event, 1.0), event_tol, work
                    )
                    if theta_stuck < theta_event:
                        theta_event, contact = theta_stuck, stuck
            t_stop = t_end if (contact < 0 and last) else t + h
            if contact >= 0:
                t_stop = t + theta_event * h
            # the section points up to t + h or the event, as the engine records them
            t_seen = t + h if contact < 0 else t_stop
            if t_seen >= t_record:
                t_record = record_until(rc, t, h, t_seen, rec, counters, rec_y)
                if t_record < 0.0:
                    code = BUFFER_FULL
                    break
            while i_s < n_s and s_t[i_s] <= t_stop:
                theta = min(max((s_t[i_s] - t) / h, 0.0), 1.0)
                dense_value(rc, theta, y_s)
                for c in range(kc):
                    dense_value(rq[c], theta, q_event[c])
                _record_sums(q_event, kc, sums, scratch_q, scratch_sums, autonomous,
                             flow_norm, mdl, s_t[i_s], y_s, modes, vwork, sums_out, k_out,
                             i_s)  # fmt: skip
                i_s += 1
            h_clock = h_next
            facold = max(err, 1e-4)
            h_acc = h if contact < 0 else 0.0  # as the engine's CLOCK_HACC
            if contact < 0:
                t = t_stop
                for i in range(m):
                    y[i] = y_new[i]
                    ks[0, i] = ks[fsal, i]
                for c in range(kc):
                    for i in range(m):
                        qt[c, i] = q_new[c, i]
                for j in range(k):
                    if modes[j] != 0:
                        armed[j] = armed_next[j]
                if mask != 0:
                    snap(mdl, y, modes, work.r, work.u)
                    need_k1 = True
                if autonomous and mask != 0:
                    flow_new = set_flow_column(mdl, t, y, modes, qt, vwork, flow_norm)
                elif autonomous:
                    # no snap: the last stage is f(t + h, y_new) already (FSAL)
                    flow_new = set_direction_row(qt, ks[0], flow_norm)
                kc = gram_schmidt(qt, kc, sums, 1e-300)
                if autonomous:
                    flow_norm = flow_new
                continue
            dense_value(rc, theta_event, y_event)
            for c in range(kc):
                dense_value(rq[c], theta_event, qt[c])
            for i in range(m):
                y[i] = y_event[i]
                y_minus[i] = y_event[i]
            t = t_stop
            need_k1 = True
        # ---- the transition of ``contact`` at t (y = y_minus on the switching surface),
        # as the engine's switch: stick or breakaway, then the release of overloaded ones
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
        sticks = False
        for j in range(k):
            if modes[j] != before[j]:
                armed[j] = 0
                n_events += 1
                window_events += 1
                if modes[j] == 0:
                    sticks = True
                if event_section and j == section_contact and before[j] == 0:
                    # the event section: the state after the breakaway, as the engine's
                    # log_changes records it (a full buffer ends the run at the loop top)
                    i_sec = counters[C_SECTIONS]
                    if i_sec < section_room:
                        sections_t[i_sec] = t
                        for i in range(m):
                            sections_y[i_sec, i] = y[i]
                    counters[C_SECTIONS] = i_sec + 1
        # the tangent: QR before the jump (so a collapse under S is unambiguous), Q <- S Q
        if autonomous:
            flow_new = set_flow_column(mdl, t, y_minus, before, qt, vwork, flow_norm)
        kc = gram_schmidt(qt, kc, sums, 1e-300)
        if autonomous:
            flow_norm = flow_new
        if directions and saltation(mdl, t, y_minus, before, y, modes, vwork, sal) >= 0:
            size = apply_saltation(sal, qt, kc, tmp)
            if autonomous:
                flow_new = set_flow_column(mdl, t, y, modes, qt, vwork, flow_norm)
            kc = gram_schmidt(qt, kc, sums, COLLAPSE_TOL * size if sticks else 1e-300)
            if autonomous:
                flow_norm = flow_new
    # samples left at t_end (round-off of the sample grid)
    while i_s < n_s:
        _record_sums(qt, kc, sums, scratch_q, scratch_sums, autonomous, flow_norm, mdl, t,
                     y, modes, vwork, sums_out, k_out, i_s)  # fmt: skip
        i_s += 1
    stats[0] = n_steps
    stats[1] = n_rejected
    stats[2] = n_events
    return code, t


# numba's cache stamp covers the defining file only; the kernel compiles in these modules
refresh_if_sources_changed(
    integrate_tangent, sys.modules[__name__], variational, dynamics, events, integrator,
    dop853, bernstein, observe, friction,
)  # fmt: skip


# ---------------------------------------------------------------------------------------
# Python face


@dataclass(frozen=True)
class TangentRun:
    """Result of :func:`tangent_run`: at each sample time ``t`` the accumulated log R_ii
    (``log_r``, one column per tangent direction, the dropped ones last and 0) and the
    number of directions left (``n_directions``); the final state and the step counts."""

    t: np.ndarray
    log_r: np.ndarray
    n_directions: np.ndarray
    initial_modes: np.ndarray
    final_t: float
    final_y: np.ndarray
    final_modes: np.ndarray
    n_steps: int
    n_rejected: int
    n_events: int


def tangent_run(
    model: StickSlipModel,
    y0,
    t_end: float,
    sample_times,
    *,
    t0: float = 0.0,
    options: IntegratorOptions | None = None,
    tangent_error: bool = False,
) -> TangentRun:
    """Integrate ``model`` from (t0, y0) to t_end with its tangent flow (Benettin QR, the
    saltation matrix at every transition) under the engine's error control.

    ``sample_times`` (increasing, in (t0, t_end]) are where the running log R sums are
    read. ``tangent_error``: the tangent columns enter the step-size control too (else the
    state alone decides the steps, and the trajectory is exactly the engine's).
    ``options.method`` picks the Runge-Kutta method of state and tangent alike."""
    y, t0, t_end = checked_start(model, y0, t0, t_end)
    options = options or IntegratorOptions()
    s_t = np.ascontiguousarray(sample_times, dtype=np.float64)
    if s_t.size and (s_t[0] <= t0 or s_t[-1] > t_end or np.any(np.diff(s_t) <= 0)):
        raise InputError("sample times must increase within (t0, t_end]")
    y_start = y.copy()
    watch = _watch(_no_section(model), 0, None)
    code, t_final, sums, k_out, stats, modes, initial_modes = _drive(
        model, y, t0, t_end, s_t, options, True, tangent_error, watch
    )
    if code != DONE:
        # the engine meets the same trouble on the same steps: let it say what it is
        simulate(model, y_start, t_end, t0=t0, options=options, log_events=False)
        raise SimulationError(f"tangent integration stopped near t = {t_final:.9g} (code {code})")
    return TangentRun(
        t=s_t,
        log_r=sums,
        n_directions=k_out,
        initial_modes=initial_modes,
        final_t=float(t_final),
        final_y=y,
        final_modes=modes,
        n_steps=int(stats[0]),
        n_rejected=int(stats[1]),
        n_events=int(stats[2]),
    )


def state_run(
    model: StickSlipModel,
    y0,
    t_end: float,
    *,
    t0: float = 0.0,
    options: IntegratorOptions | None = None,
    section_phase: float | None = None,
    transient: float = 0.0,
    event_section_contact: int | None = None,
    section_target: int | None = None,
    log_events: bool = False,
) -> Trajectory:
    """:func:`chaosmeas.sim.engine.simulate` without samples and event log, through the
    tangent driver with no tangent columns: the same steps, events and section points
    (bit for bit: the driver takes the engine's steps and records the section with the
    engine's recorder on the same dense output), from the one kernel a Lyapunov run
    compiles anyway.

    Why (issue 16): a first ``chaosmeas lyapunov`` compiled the engine's kernel for its
    warm-up and section probe beside the tangent driver for the exponents, two kernels of
    the same size; with this, the protocols of :mod:`chaosmeas.sim.protocols` run on the
    tangent driver alone (their ``simulator``). The arguments mean what they mean for
    ``simulate``; ``log_events`` must be False (no event log is kept, as with
    ``simulate(..., log_events=False)``). A run the driver cannot finish (a failure, a
    full section buffer) is left to the engine, which says what stopped it or finishes
    it: only such a run compiles the engine.
    """
    if log_events:
        raise InputError("state_run keeps no event log: use simulate for one")
    y, t0, t_end = checked_start(model, y0, t0, t_end, transient)
    options = options or IntegratorOptions()
    rec, m_start = new_recorder(model, t0, t_end, None, section_phase, transient,
                                event_section_contact)  # fmt: skip
    if rec.section_kind == SECTION_EVENT:
        # the rows the run can fill before it stops (the engine grows its buffer)
        rows = (section_target if section_target is not None else 0) + model.n_contacts + 1
        rec = rec._replace(
            sections_t=np.zeros(max(rows, rec.sections_t.size)),
            sections_y=np.zeros((max(rows, rec.sections_t.size), model.n_state)),
        )
    y_start = y.copy()
    watch = _watch(rec, m_start, section_target)
    code, t_final, _, _, stats, modes, initial_modes = _drive(
        model, y, t0, t_end, np.empty(0), options, False, False, watch
    )
    if code not in (DONE, SECTION_TARGET):
        return simulate(
            model, y_start, t_end, t0=t0, options=options, section_phase=section_phase,
            transient=transient, event_section_contact=event_section_contact,
            section_target=section_target, log_events=False,
        )  # fmt: skip
    # the engine's Trajectory of the run, its step counts in the counters it reads
    counters = watch.counters
    counters[C_STEPS], counters[C_REJECTED], counters[C_EVENTS] = stats
    clock = np.zeros(N_CLOCK)
    clock[CLOCK_T] = t_final
    run = RunState(y=y, modes=modes, clock=clock, counters=counters, armed=np.zeros_like(modes))
    status = Status.REACHED_END if code == DONE else Status.SECTION_TARGET
    no_log = event_buffer(model.n_state, False)
    return finished_trajectory(model, run, rec, no_log, initial_modes, transient, status)


def _no_section(model: StickSlipModel) -> Recorder:
    """A recorder that records nothing (a tangent run's): of the engine's types, so that
    both kinds of run call the one compiled driver."""
    return Recorder(
        t0=0.0,
        rate=0.0,
        section_kind=np.int64(SECTION_NONE),
        phi=0.0,
        eta=1.0,
        section_contact=np.int64(-1),
        samples_t=np.zeros(0),
        samples_y=np.zeros((0, model.n_state)),
        sections_t=np.zeros(0),
        sections_y=np.zeros((0, model.n_state)),
    )


def _watch(rec: Recorder, m_start: int, section_target: int | None) -> StateWatch:
    counters = np.zeros(N_COUNTERS, dtype=np.int64)
    counters[observe.C_SECTION_NEXT] = m_start
    target = np.int64(-1 if section_target is None else section_target)
    return StateWatch(rec=rec, counters=counters, section_target=target)


def _drive(model, y, t0, t_end, s_t, options, directions, tangent_error, watch):
    """One call of the compiled driver from (t0, y) (y and the modes updated in place):
    (code, t, log sums, directions left, stats, final modes, initial modes)."""
    mdl = kernel_model(model)
    tol = model_tolerances(model, options)
    modes = np.zeros(model.n_contacts, dtype=np.int64)
    sums = np.zeros((s_t.size, model.n_state))
    k_out = np.zeros(s_t.size, dtype=np.int64)
    stats = np.zeros(3, dtype=np.int64)
    args = (mdl, tol, y, modes, t0, t_end, s_t, not model.forced, bool(tangent_error), sums,
            k_out, stats, scheme(options.method), partial_stick(mdl), bool(directions),
            watch)  # fmt: skip
    # one specialisation per method and partial_stick: announce the one this scene needs
    announce_compilation((integrate_tangent, args), decide_initial_modes)
    decide_initial_modes(mdl, t0, y, modes)
    initial_modes = modes.copy()
    code, t_final = integrate_tangent(*args)
    return code, t_final, sums, k_out, stats, modes, initial_modes


__all__ = [
    "COLLAPSE_TOL",
    "StateWatch",
    "TangentRun",
    "gram_schmidt",
    "phase_jacobian",
    "state_run",
    "tangent_run",
    "tangent_stages",
]
