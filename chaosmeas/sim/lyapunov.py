"""Lyapunov spectrum of the non-smooth stick-slip models (Benettin et al. 1980, with
saltation matrices: Mueller 1995; Leine & Nijmeijer 2004).

The event-driven engine (:mod:`chaosmeas.sim.engine`) integrates the trajectory and logs
every mode transition (time, contacts, modes, state on the switching surface) and uniform
samples of its dense output. Along that trajectory the tangent matrix Q (orthonormal
columns) is carried with the variational equations of :mod:`chaosmeas.sim.variational`:

* between events, dQ/dt = J(y(t)) Q by classical RK4 on (y, Q) in the current mode
  combination; y is re-anchored to the engine's state at every sample and every event,
  so the tangent follows the engine's trajectory, not a drifting copy of it;
* at a transition Q <- S Q with the saltation matrix S;
* then Q R = Q (modified Gram-Schmidt, twice) and log R_ii is accumulated per direction.

Exponent i is sum(log R_ii) / T. A stick makes S singular; the Gram-Schmidt column that
collapses there (|R_ii| ~ round-off) is dropped and its exponent is reported as minus
infinity, not as a large negative float.

The forcing phase of model A is time, not a state variable: there is no trivial zero
exponent. An autonomous model (model B, the violin model) has one, along the flow: there
the first tangent column is held exactly on f(y) (invariant: S f- = f+), its exponent is
the trivial 0, and ``lambda1`` is the largest of the others (the exponents of the
Poincare map, per unit time).
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import njit

from chaosmeas.errors import InputError
from chaosmeas.sim import dynamics, events, integrator, variational
from chaosmeas.sim.compiled import announce_compilation, refresh_if_sources_changed
from chaosmeas.sim.dynamics import kernel_model
from chaosmeas.sim.engine import IntegratorOptions, integrate, simulate
from chaosmeas.sim.models import friction
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.variational import (
    flow,
    jacobian_at,
    post_event_state,
    projected_inverse_mass,
    saltation,
    workspace,
)

UNIT = "per unit nondimensional time"
# |R_ii| below this (relative to the saltation matrix's size) right after a stick: the
# direction collapsed onto the constraint (exact zero up to round-off, ~1e-16)
COLLAPSE_TOL = 1e-8
# default RK4 step of the tangent integration (model time units)
TANGENT_STEP = 0.01
# how many points of the running estimate to keep
N_RUNNING = 2000


@dataclass(frozen=True)
class LyapunovSpectrum:
    """Lyapunov exponents of a stick-slip run and the evidence for them.

    ``exponents`` in decreasing order, minus infinity for directions lost in a stick;
    autonomous models list the trivial 0 (flow direction) too. ``lambda1`` is the largest
    finite non-trivial exponent, ``uncertainty`` twice the standard error of its block
    estimates but at least the resolution 1/T of the run (see :func:`uncertainty_of`),
    ``classification`` "periodic" (lambda1 < -uncertainty), "chaotic"
    (lambda1 > +uncertainty) or "quasi-periodic" (|lambda1| <= uncertainty).
    ``running`` holds (t - t_start, running lambda1) rows for a convergence plot.
    """

    exponents: tuple[float, ...]
    lambda1: float
    uncertainty: float
    classification: str
    running: np.ndarray
    block_estimates: np.ndarray
    n_periods: int
    transient: float
    unit: str = UNIT
    notes: tuple[str, ...] = field(default_factory=tuple)
    method: str = "saltation"
    duration: float = 0.0
    final_t: float = math.nan
    final_y: np.ndarray | None = None

    def to_dict(self) -> dict:
        """JSON-safe summary: minus-infinite exponents become null (see ``notes``)."""
        return {
            "exponents": [_json_float(e) for e in self.exponents],
            "lambda1": _json_float(self.lambda1),
            "uncertainty": _json_float(self.uncertainty),
            "unit": self.unit,
            "classification": self.classification,
            "method": self.method,
            "n_periods": int(self.n_periods),
            "transient": float(self.transient),
            "duration": float(self.duration),
            "block_estimates": [_json_float(b) for b in self.block_estimates],
            "notes": list(self.notes),
        }


def _json_float(value: float) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None


def classify(lambda1: float, uncertainty: float) -> str:
    """periodic / quasi-periodic / chaotic from lambda1 and its error."""
    if lambda1 > uncertainty:
        return "chaotic"
    if lambda1 < -uncertainty:
        return "periodic"
    return "quasi-periodic"


def uncertainty_of(blocks: np.ndarray, duration: float) -> float:
    """Error of a finite-time exponent: twice the standard error of the block estimates,
    floored at 1/duration. The floor is the resolution of the run: the log of the tangent
    norm fluctuates by O(1) along any orbit without growing (a quasi-periodic torus drifts
    slowly, so its blocks can agree with each other far better than the total reflects),
    and an exponent worth less than one e-folding over the whole run is not resolved.
    Measured: model A at eta = 0.5 gave lambda1 = 9.4e-6 with a block error of 2.6e-6
    over T = 6283, i.e. 0.06 e-foldings; without the floor it would read "chaotic".
    """
    _, spread = block_statistics(blocks)
    return max(spread, 1.0 / float(duration))


def block_statistics(blocks: np.ndarray) -> tuple[float, float]:
    """Mean of block estimates and twice its standard error (n >= 2 blocks)."""
    blocks = np.asarray(blocks, dtype=np.float64)
    if blocks.size < 2:
        raise InputError("need at least 2 blocks to estimate an uncertainty")
    return float(blocks.mean()), float(2.0 * blocks.std(ddof=1) / math.sqrt(blocks.size))


# ---------------------------------------------------------------------------------------
# compiled tangent propagation


@njit(cache=True)
def _rk4_segment(mdl, t_a, t_b, y, modes, q, k, h_max, work, jac, buf):
    """Advance (y, Q[:, :k]) from t_a to t_b in one mode combination (classical RK4).

    buf: (6, m, m + 1) scratch: column 0 the state, columns 1..k the tangent vectors.
    """
    span = t_b - t_a
    if span <= 0.0:
        return
    m = y.size
    sub_full = mdl.sub_full
    from_mask = 0
    for j in range(modes.size):
        if modes[j] == 0:
            from_mask |= 1 << j
    if sub_full[from_mask] == 1:
        # every degree of freedom stuck: q' = p with p fixed, so exactly
        # dq += dp * span and y_q += p * span (Pi_S = 0: dp' = 0)
        n = m // 2
        for i in range(n):
            y[2 * i] += y[2 * i + 1] * span
            for c in range(k):
                q[2 * i, c] += q[2 * i + 1, c] * span
        return
    n_steps = int(math.ceil(span / h_max))  # noqa: RUF046 (numba: explicit int)
    h = span / n_steps
    x0, x, k1, k2, k3, k4 = buf[0], buf[1], buf[2], buf[3], buf[4], buf[5]
    for i in range(m):
        x0[i, 0] = y[i]
        for c in range(k):
            x0[i, c + 1] = q[i, c]
    for step in range(n_steps):
        t = t_a + step * h
        _augmented(mdl, t, x0, modes, k, work, jac, k1)
        for i in range(m):
            for c in range(k + 1):
                x[i, c] = x0[i, c] + 0.5 * h * k1[i, c]
        _augmented(mdl, t + 0.5 * h, x, modes, k, work, jac, k2)
        for i in range(m):
            for c in range(k + 1):
                x[i, c] = x0[i, c] + 0.5 * h * k2[i, c]
        _augmented(mdl, t + 0.5 * h, x, modes, k, work, jac, k3)
        for i in range(m):
            for c in range(k + 1):
                x[i, c] = x0[i, c] + h * k3[i, c]
        _augmented(mdl, t + h, x, modes, k, work, jac, k4)
        for i in range(m):
            for c in range(k + 1):
                x0[i, c] += h / 6.0 * (k1[i, c] + 2.0 * k2[i, c] + 2.0 * k3[i, c] + k4[i, c])
    for i in range(m):
        y[i] = x0[i, 0]
        for c in range(k):
            q[i, c] = x0[i, c + 1]


@njit(cache=True)
def _augmented(mdl, t, x, modes, k, work, jac, out):
    """out <- (f(t, y), J(y) Q) for x = (y | Q)."""
    m = x.shape[0]
    ys = work[11]
    for i in range(m):
        ys[i] = x[i, 0]
    fy = work[5]
    flow(mdl, t, ys, modes, work, fy)
    jacobian_at(mdl, ys, modes, work, jac)
    for i in range(m):
        out[i, 0] = fy[i]
        for c in range(k):
            acc = 0.0
            for l in range(m):
                acc += jac[i, l] * x[l, c + 1]
            out[i, c + 1] = acc


@njit(cache=True)
def _gram_schmidt(q, k, start, sums, collapse_tol):
    """Orthonormalise columns start..k-1 of q against all earlier ones (MGS, twice) and
    add log |R_ii| to sums[i]. A column whose norm falls below collapse_tol times its
    norm before orthogonalisation is dropped (later columns shift left). Returns the new
    number of columns."""
    m = q.shape[0]
    i = start
    while i < k:
        before = 0.0
        for r in range(m):
            before += q[r, i] * q[r, i]
        before = math.sqrt(before)
        for _ in range(2):
            for c in range(i):
                dot = 0.0
                for r in range(m):
                    dot += q[r, c] * q[r, i]
                for r in range(m):
                    q[r, i] -= dot * q[r, c]
        norm = 0.0
        for r in range(m):
            norm += q[r, i] * q[r, i]
        norm = math.sqrt(norm)
        if norm <= collapse_tol * before or norm < 1e-300:
            for c in range(i, k - 1):
                sums[c] = sums[c + 1]
                for r in range(m):
                    q[r, c] = q[r, c + 1]
            sums[k - 1] = 0.0
            k -= 1
            continue
        for r in range(m):
            q[r, i] /= norm
        sums[i] += math.log(norm)
        i += 1
    return k


@njit(cache=True)
def _set_flow_column(mdl, t, y, modes, q, work, reference_norm):
    """Column 0 <- f(t, y) / reference_norm (the propagated flow direction, exactly).
    Returns |f(t, y)|."""
    fy = work[6]
    flow(mdl, t, y, modes, work, fy)
    norm = 0.0
    for i in range(y.size):
        norm += fy[i] * fy[i]
    norm = math.sqrt(norm)
    for i in range(y.size):
        q[i, 0] = fy[i] / reference_norm
    return norm


class Track(NamedTuple):
    """The engine's trajectory as the tangent integration reads it: the event log
    (time, contact, mode after, state on the switching surface) and the samples."""

    ev_t: np.ndarray
    ev_c: np.ndarray
    ev_to: np.ndarray
    ev_y: np.ndarray
    s_t: np.ndarray
    s_y: np.ndarray


@njit(cache=True)
def _apply_saltation(sal, q, k, tmp):
    """q[:, :k] <- S q[:, :k]; returns max(1, max |S_rc|) (the scale of S)."""
    m = q.shape[0]
    size = 1.0
    for r in range(m):
        for c in range(m):
            size = max(size, abs(sal[r, c]))
    for c in range(k):
        for r in range(m):
            acc = 0.0
            for l in range(m):
                acc += sal[r, l] * q[l, c]
            tmp[r, c] = acc
    for c in range(k):
        for r in range(m):
            q[r, c] = tmp[r, c]
    return size


@njit(cache=True)
def _benettin(mdl, t0, y0, modes0, track, h_max, autonomous, sums_out, k_out):
    """Benettin QR along the engine's trajectory ``track``; returns the final column count.

    sums_out[i] <- accumulated log R sums after sample i (QR at every sample and event).
    """
    ev_t, ev_c, ev_to, ev_y, s_t, s_y = track
    m = y0.size
    n = m // 2
    k_c = modes0.size
    work = workspace(n, k_c)
    jac = np.empty((m, m))
    buf = np.empty((6, m, m + 1))
    sal = np.empty((m, m))
    tmp = np.empty((m, m))
    pm = np.empty((n, n))
    y = y0.copy()
    y_plus = np.empty(m)
    modes = modes0.copy()
    before = modes0.copy()
    q = np.zeros((m, m))
    for i in range(m):
        q[i, i] = 1.0
    sums = np.zeros(m)
    k = m
    # a start with stuck contacts: perturbations off the constraint are not in the
    # tangent space of the stick mode; project them (Pi_S on the velocity rows)
    mask = 0
    for j in range(k_c):
        if modes[j] == 0:
            mask |= 1 << j
    if mask != 0:
        minv = mdl.minv
        projected_inverse_mass(mdl, mask, pm)
        # Pi_S = (Pi_S M^-1) M; M = inverse of minv
        mass = np.linalg.inv(minv)
        for c in range(m):
            for i in range(n):
                acc = 0.0
                for a in range(n):
                    for b in range(n):
                        acc += pm[i, a] * mass[a, b] * q[2 * b + 1, c]
                tmp[i, c] = acc
            for i in range(n):
                q[2 * i + 1, c] = tmp[i, c]
    flow_norm = 1.0
    if autonomous:
        flow_norm = _set_flow_column(mdl, t0, y, modes, q, work, 1.0)
        for i in range(m):
            q[i, 0] /= flow_norm
    k = _gram_schmidt(q, k, 0, sums, COLLAPSE_TOL)
    for i in range(m):
        sums[i] = 0.0
    t = t0
    i_ev = 0
    i_s = 0
    n_ev = ev_t.size
    n_s = s_t.size
    while i_s < n_s:
        t_next = s_t[i_s]
        is_event = False
        if i_ev < n_ev and ev_t[i_ev] <= t_next:
            t_next = ev_t[i_ev]
            is_event = True
        _rk4_segment(mdl, t, t_next, y, modes, q, k, h_max, work, jac, buf)
        if is_event:
            for j in range(k_c):
                before[j] = modes[j]
            first = i_ev
            sticks = False
            while i_ev < n_ev and ev_t[i_ev] == t_next:
                c = ev_c[i_ev]
                modes[c] = ev_to[i_ev]
                if ev_to[i_ev] == 0:
                    sticks = True
                i_ev += 1
            for i in range(m):
                y[i] = ev_y[first, i]
            # QR before the jump keeps Q orthonormal, so a collapse under S is unambiguous
            if autonomous:
                flow_norm_new = _set_flow_column(mdl, t_next, y, before, q, work, flow_norm)
            k = _gram_schmidt(q, k, 0, sums, 1e-300)
            if autonomous:
                flow_norm = flow_norm_new
            post_event_state(mdl, y, modes, work, y_plus)
            code = saltation(mdl, t_next, y, before, y_plus, modes, work, sal)
            for i in range(m):
                y[i] = y_plus[i]
            if code >= 0:
                size = _apply_saltation(sal, q, k, tmp)
                if autonomous:
                    flow_norm_new = _set_flow_column(mdl, t_next, y, modes, q, work, flow_norm)
                tol = COLLAPSE_TOL * size if sticks else 1e-300
                k = _gram_schmidt(q, k, 0, sums, tol)
                if autonomous:
                    flow_norm = flow_norm_new
        else:
            for i in range(m):
                y[i] = s_y[i_s, i]
            if autonomous:
                flow_norm_new = _set_flow_column(mdl, t_next, y, modes, q, work, flow_norm)
            k = _gram_schmidt(q, k, 0, sums, 1e-300)
            if autonomous:
                flow_norm = flow_norm_new
            for i in range(m):
                sums_out[i_s, i] = sums[i]
            k_out[i_s] = k
            i_s += 1
        t = t_next
    return k


# ---------------------------------------------------------------------------------------
# Python driver


# numba's cache stamp covers the defining file only; _benettin compiles in these modules
refresh_if_sources_changed(
    _benettin, sys.modules[__name__], variational, dynamics, events, integrator, friction
)


def _period(model: StickSlipModel) -> float:
    """Forcing period 2 pi / eta; for autonomous models the natural period 2 pi."""
    return 2.0 * math.pi / model.eta if model.forced else 2.0 * math.pi


def lyapunov_spectrum(
    model: StickSlipModel,
    y0,
    *,
    periods: float,
    transient_periods: float,
    options: IntegratorOptions | None = None,
    n_blocks: int = 10,
    samples_per_period: int = 16,
    tangent_step: float = TANGENT_STEP,
    t0: float = 0.0,
) -> LyapunovSpectrum:
    """Full Lyapunov spectrum of ``model`` from y0 (saltation-matrix Benettin method).

    ``periods`` and ``transient_periods`` count forcing periods 2 pi/eta (model A) or, for
    autonomous models, natural periods 2 pi of the model time. The trajectory after the
    transient is split into ``n_blocks`` equal blocks; the block estimates of lambda1
    give its uncertainty (twice the standard error) and the classification. ``t0`` is the
    start time (the forcing phase is eta t0).
    """
    if not (periods > 0 and math.isfinite(periods)):
        raise InputError(f"periods = {periods!r}: give a positive number of periods")
    if not (transient_periods >= 0 and math.isfinite(transient_periods)):
        raise InputError(f"transient periods = {transient_periods!r}: must be >= 0")
    if n_blocks < 2:
        raise InputError(f"n_blocks = {n_blocks}: need at least 2 blocks for an uncertainty")
    if not tangent_step > 0:
        raise InputError(f"tangent step {tangent_step!r} must be > 0")
    announce_compilation(integrate, _benettin)
    period = _period(model)
    transient = transient_periods * period
    options = options or IntegratorOptions()
    y = np.asarray(y0, dtype=np.float64)
    t_start = float(t0)
    if transient > 0:
        warm = simulate(
            model, y, t_start + transient, t0=t_start, options=options, log_events=False
        )
        y, t_start = warm.final_y, warm.final_t
    duration = periods * period
    run = simulate(
        model, y, t_start + duration, t0=t_start, options=options,
        sample_rate=samples_per_period / period, log_events=True,
    )  # fmt: skip
    # the sample at t_start itself is the initial state: QR points are the later ones
    keep = run.t > t_start
    s_t, s_y = run.t[keep], run.y[keep]
    ev = run.events
    sums = np.zeros((s_t.size, model.n_state))
    k_out = np.zeros(s_t.size, dtype=np.int64)
    autonomous = not model.forced
    track = Track(
        ev.t, ev.contact, ev.mode_to, np.ascontiguousarray(ev.y), s_t, np.ascontiguousarray(s_y)
    )
    _benettin(
        kernel_model(model), t_start, np.ascontiguousarray(y, dtype=np.float64),
        run.initial_modes.astype(np.int64), track, float(tangent_step), autonomous, sums, k_out,
    )  # fmt: skip
    elapsed = s_t - t_start
    total = elapsed[-1]
    k_final = int(k_out[-1])
    finite = sums[-1, :k_final] / total
    exponents = list(finite) + [-math.inf] * (model.n_state - k_final)
    notes = []
    if k_final < model.n_state:
        notes.append(
            f"{model.n_state - k_final} exponent(s) minus infinity (null in JSON): a stick "
            "collapses the velocity direction onto the constraint (singular saltation matrix)"
        )
    first = 1 if autonomous else 0
    if autonomous:
        notes.append(
            "autonomous model: exponent 0 along the flow is trivial and excluded from lambda1"
        )
    if k_final <= first:
        lambda1 = -math.inf
        blocks = np.full(n_blocks, -math.inf)
        uncertainty = 0.0
        classification = "periodic"
        running = np.column_stack([elapsed, np.full(elapsed.size, -math.inf)])
        notes.append("every direction collapsed: the motion is attracted in finite time")
    else:
        # the column for lambda1 may have been renumbered by a collapse early on; the
        # running estimate and the blocks use the final numbering (exact after the last
        # collapse, which for the paper's models happens at the first stick)
        last_change = (
            int(np.flatnonzero(k_out != k_final)[-1]) + 1 if np.any(k_out != k_final) else 0
        )
        col = sums[:, first]
        edges = np.linspace(elapsed[last_change], total, n_blocks + 1)
        idx = np.searchsorted(elapsed, edges)
        idx = np.clip(idx, last_change, elapsed.size - 1)
        blocks = np.diff(col[idx]) / np.diff(elapsed[idx])
        if not np.all(np.isfinite(blocks)) or np.any(np.diff(idx) == 0):
            raise InputError(
                "run too short for the requested blocks: raise periods or lower n_blocks"
            )
        lambda1 = float(finite[first])
        uncertainty = uncertainty_of(blocks, total)
        classification = classify(lambda1, uncertainty)
        stride = max(1, elapsed.size // N_RUNNING)
        running = np.column_stack([elapsed[::stride], col[::stride] / elapsed[::stride]])
    return LyapunovSpectrum(
        exponents=tuple(float(e) for e in exponents),
        lambda1=lambda1,
        uncertainty=float(uncertainty),
        classification=classification,
        running=running,
        block_estimates=np.asarray(blocks),
        n_periods=round(periods),
        transient=float(transient),
        notes=tuple(notes),
        duration=float(total),
        final_t=float(run.final_t),
        final_y=run.final_y.copy(),
    )


__all__ = [
    "UNIT",
    "LyapunovSpectrum",
    "block_statistics",
    "classify",
    "lyapunov_spectrum",
    "uncertainty_of",
]
