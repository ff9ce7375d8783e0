"""Event-driven integration of stick-slip models (one compiled engine for every model).

The motion is piecewise smooth: each contact is in one of three modes (-1 slip with
v_r < 0, 0 stick, +1 slip with v_r > 0) and each mode combination has its own smooth
vector field (Popp & Stelter 1990, eqs. 1-4). Stuck contacts hold G_j p = w_belt through
Lagrange multipliers, the reaction frictions

    lambda_S = -(G_S M^-1 G_S^T)^-1 G_S M^-1 f_free,     M p' = f_free + G_S^T lambda_S,

where f_free is every force except the stuck contacts' friction (for models A and B this
is simply p_j' = 0 and lambda_j = -f_j).

Transitions are events located by root finding on the Dormand-Prince dense output
(never on step endpoints alone). A slip contact's event function s (G p - w_belt) is
linear in the state, hence a quartic in the step's dense-output parameter: its Bernstein
coefficients prove most steps event-free at once, and otherwise its monotone pieces decide
every crossing and every grazing touch (a minimum of |v_r| within tolerance of 0), so two
sign changes inside one step are not missed (cf. scipy issue 9228). A stuck contact's
reaction is sampled at interior points, with a golden-section search where the samples
show a dip towards the bound:

* slip -> v_r = 0 (crossed or touched): stick if the required reaction
  |lambda_j| <= mu0 F_N (eq. 4), otherwise a reversal of the slip direction without
  sticking (or, after a touch, slip on in the same direction);
* stick -> slip: |lambda_j| reaches mu0 F_N; at +bound friction was dragging the block
  forward and it now falls behind the belt (mode -1), at -bound mode +1.

Each event function is positive while its mode is valid, and only a crossing from > 0 to
<= 0 counts, so a function that is exactly 0 at the start of a phase (just switched)
cannot fire at once; likewise a touch counts only after the function has been above the
touch tolerance (atol + rtol |w_belt|) since the contact's last switch. When every degree
of freedom is held by stuck contacts (model A, the violin model, model B with both masses
stuck) the phase is solved in closed form, q(t) = q0 + p (t - t0), and the breakaway is
found by a safe step on the closed form (a Taylor bound with |lambda''| <= |lambda_c|
eta^2 skips no root).

Time is carried as absolute t; the forcing phase eta t is computed from t, never summed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numba import njit

from chaosmeas.errors import InputError, SimulationError
from chaosmeas.sim.models.friction import _mu_slip
from chaosmeas.sim.models.paper import StickSlipModel
from chaosmeas.sim.observe import (
    C_DETAIL,
    C_EVENTS,
    C_LOGGED,
    C_REJECTED,
    C_SAMPLES,
    C_SECTION_NEXT,
    C_SECTIONS,
    C_STEPS,
    C_WINDOW_EVENTS,
    N_COUNTERS,
    SECTION_EVENT,
    SECTION_NONE,
    SECTION_STROBOSCOPIC,
    EventLog,
    _dense_value,
    _next_record_time,
    _record_interval,
)

# kernel return codes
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

# float state slots
F_T = 0
F_H = 1
F_FACOLD = 2
F_WINDOW = 3
N_FLOATS = 4

# interior points of each step at which the event functions are sampled
N_EVENT_SAMPLES = 4
# stuck contacts are released only when the reaction exceeds the bound by this (relative)
BOUND_SLACK = 1e-12
# a start within this (relative) distance of belt speed is a start at belt speed
BELT_SPEED_MATCH = 1e-12

# Dormand-Prince 5(4) tableau (Dormand & Prince 1980; Hairer, Norsett & Wanner, II.5)
A21 = 1.0 / 5.0
A31, A32 = 3.0 / 40.0, 9.0 / 40.0
A41, A42, A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
A51, A52, A53, A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
A61, A62, A63 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0
A64, A65 = 49.0 / 176.0, -5103.0 / 18656.0
B1, B3, B4, B5, B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
C2, C3, C4, C5 = 0.2, 0.3, 0.8, 8.0 / 9.0
E1, E3, E4 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0
E5, E6, E7 = -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0
D1, D3 = -12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0
D4, D5 = -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0
D6, D7 = -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0
# the same tableau as arrays for the stage loop (row 6 = B: FSAL)
DP_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [A21, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [A31, A32, 0.0, 0.0, 0.0, 0.0, 0.0],
        [A41, A42, A43, 0.0, 0.0, 0.0, 0.0],
        [A51, A52, A53, A54, 0.0, 0.0, 0.0],
        [A61, A62, A63, A64, A65, 0.0, 0.0],
        [B1, 0.0, B3, B4, B5, B6, 0.0],
    ]
)
DP_C = np.array([0.0, C2, C3, C4, C5, 1.0, 1.0])


@dataclass(frozen=True)
class IntegratorOptions:
    """Tolerances and guards of :func:`simulate`.

    ``h_max`` is further limited to 1/8 of the forcing period for forced models.
    ``max_events_per_time`` caps transitions per unit of model time (chattering/Zeno
    guard); ``max_events`` optionally caps them in total.
    """

    rtol: float = 1e-10
    atol: float = 1e-12
    event_tol: float = 1e-12
    h_max: float = math.inf
    max_events_per_time: float = 1e4
    max_steps: int = 10**9
    max_events: int | None = None

    def __post_init__(self) -> None:
        for key in ("rtol", "atol", "event_tol", "h_max", "max_events_per_time"):
            value = getattr(self, key)
            if not (value > 0):
                raise InputError(f"integrator option {key} = {value!r}: must be > 0")
        if self.max_steps < 1:
            raise InputError("integrator option max_steps must be >= 1")


@dataclass(frozen=True)
class Trajectory:
    """Result of :func:`simulate`: samples, section points, event log and diagnostics.

    ``section_t``/``section_y`` hold stroboscopic points (forced models, ``section_phase``)
    or event-section points (states at stick -> slip of ``section_contact``).
    ``status`` is 0 when ``final_t`` reached ``t_end`` (1 if a section target was met).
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
    status: int
    message: str


# ---------------------------------------------------------------------------------------
# model -> kernel arrays


def kernel_model(model: StickSlipModel) -> tuple:
    """Arrays that describe ``model`` to the compiled engine (a plain tuple).

    Per subset S of contacts (bit mask) it precomputes A_S = (G_S M^-1 G_S^T)^-1, embedded
    in a k x k zero matrix, whether S holds every degree of freedom, and then the fixed
    velocity p_S with G_S p_S = w_belt.
    """
    n, k = model.n_dof, model.n_contacts
    minv = np.linalg.inv(model.mass)
    g = np.ascontiguousarray(model.contacts, dtype=np.float64)
    h = g @ minv
    w_belt = model.belt_velocity
    n_subsets = 1 << k
    sub_a = np.zeros((n_subsets, k, k))
    sub_full = np.zeros(n_subsets, dtype=np.int64)
    sub_p = np.zeros((n_subsets, n))
    for mask in range(1, n_subsets):
        rows = [j for j in range(k) if mask >> j & 1]
        gs = g[rows]
        a = np.linalg.inv(gs @ minv @ gs.T)
        sub_a[mask][np.ix_(rows, rows)] = a
        if len(rows) == n:
            sub_full[mask] = 1
            sub_p[mask] = np.linalg.solve(gs, np.full(n, w_belt))
    unit_col = np.full(k, -1, dtype=np.int64)
    for j in range(k):
        nonzero = np.flatnonzero(g[j])
        if nonzero.size == 1 and g[j, nonzero[0]] == 1.0:
            unit_col[j] = nonzero[0]
    forced = 1 if model.forced else 0
    forcing = model.forcing if model.forced else np.zeros(n)
    return (
        np.ascontiguousarray(minv),
        np.ascontiguousarray(model.stiffness, dtype=np.float64),
        np.ascontiguousarray(model.damping, dtype=np.float64),
        g,
        np.ascontiguousarray(h),
        np.asarray(model.normal_load, dtype=np.float64),
        np.asarray(model.friction_offset_force, dtype=np.float64),
        np.asarray(model.static_bound, dtype=np.float64),
        model.friction.params,
        np.int64(model.friction.code),
        float(model.v0),
        float(model.velocity_scale),
        np.asarray(forcing, dtype=np.float64),
        float(model.eta) if model.forced else 0.0,
        np.int64(forced),
        sub_a,
        sub_full,
        sub_p,
        unit_col,
    )


# ---------------------------------------------------------------------------------------
# compiled pieces


@njit(cache=True)
def _stuck_mask(modes):
    mask = 0
    for j in range(modes.size):
        if modes[j] == 0:
            mask |= 1 << j
    return mask


@njit(cache=True)
def _forces(mdl, t, y, modes, mask, f, z, lam):
    """f <- total generalised force, lam <- reaction friction of the stuck contacts."""
    kk, cc, g, hh, load, f_off = mdl[1], mdl[2], mdl[3], mdl[4], mdl[5], mdl[6]
    fp, fcode, v0, vs, famp, eta, forced, sub_a = mdl[8:16]
    n = kk.shape[0]
    k = g.shape[0]
    drive = math.cos(eta * t) if forced == 1 else 0.0
    for i in range(n):
        acc = famp[i] * drive
        for l in range(n):
            acc -= kk[i, l] * y[2 * l] + cc[i, l] * y[2 * l + 1]
        f[i] = acc
    for j in range(k):
        # the offset -F_off belongs to f_free for stuck contacts too: lam is then the
        # full reaction friction, the quantity bounded by mu0 F_N in eq. (4)
        fj = -f_off[j]
        s = modes[j]
        if s != 0:
            w = 0.0
            for l in range(n):
                w += g[j, l] * y[2 * l + 1]
            v_r = vs * w - v0
            fj -= s * load[j] * _mu_slip(fcode, fp, s * v_r)
        for l in range(n):
            f[l] += g[j, l] * fj
    for j in range(k):
        lam[j] = 0.0
    if mask == 0:
        return
    for j in range(k):
        acc = 0.0
        for l in range(n):
            acc += hh[j, l] * f[l]
        z[j] = acc
    for j in range(k):
        if mask >> j & 1:
            acc = 0.0
            for i in range(k):
                acc -= sub_a[mask, j, i] * z[i]
            lam[j] = acc
    for j in range(k):
        if lam[j] != 0.0:
            for l in range(n):
                f[l] += g[j, l] * lam[j]


@njit(cache=True)
def _rhs(mdl, t, y, modes, mask, f, z, lam, dy):
    minv = mdl[0]
    n = minv.shape[0]
    _forces(mdl, t, y, modes, mask, f, z, lam)
    for i in range(n):
        acc = 0.0
        for l in range(n):
            acc += minv[i, l] * f[l]
        dy[2 * i] = y[2 * i + 1]
        dy[2 * i + 1] = acc


@njit(cache=True)
def _phase_operator(mdl, modes, mask, lin, drive, const, slip_dir):
    """The vector field of one mode combination, assembled once per phase.

    Eliminating the reactions gives p' = M^-1 P f_free with the projection
    P = I - G^T A_S H (H = G M^-1), so with f_free = -K q - C p + u cos(eta t)
    - G^T F_off - sum_slipping G_j^T s_j F_N,j mu_j:

        p' = lin y + drive cos(eta t) + const + sum_j slip_dir[j] mu_j(s_j v_r,j).

    The stages of a step (in :func:`_integrate`) then cost a small matrix-vector product
    and one mu per slipping contact, instead of re-deriving the reactions at every stage.
    """
    minv, kk, cc, g, hh, load, f_off = mdl[0], mdl[1], mdl[2], mdl[3], mdl[4], mdl[5], mdl[6]
    famp, forced, sub_a, unit_col = mdl[12], mdl[14], mdl[15], mdl[18]
    n = kk.shape[0]
    k = g.shape[0]
    # mp = M^-1 P, column by column: P e_c = e_c - G^T A_S H e_c
    for c in range(n):
        for i in range(n):
            acc = minv[i, c]
            for j in range(k):
                for jj in range(k):
                    a = sub_a[mask, j, jj]
                    if a != 0.0:
                        for l in range(n):
                            acc -= minv[i, l] * g[j, l] * a * hh[jj, c]
            lin[i, 2 * n + c] = acc  # scratch columns 2n..3n-1 hold mp
    for j in range(k):
        # a stuck unit contact holds its dof exactly at belt speed (no round-off drift)
        if mask >> j & 1 and unit_col[j] >= 0:
            for c in range(n):
                lin[unit_col[j], 2 * n + c] = 0.0
    for i in range(n):
        d = 0.0
        e = 0.0
        for c in range(n):
            mp = lin[i, 2 * n + c]
            d += mp * famp[c]
            for j in range(k):
                e -= mp * g[j, c] * f_off[j]
        drive[i] = d if forced == 1 else 0.0
        const[i] = e
        for j in range(k):
            w = 0.0
            if modes[j] != 0:
                for c in range(n):
                    w -= lin[i, 2 * n + c] * g[j, c]
                w *= modes[j] * load[j]
            slip_dir[j, i] = w
    for i in range(n):
        for l in range(n):
            acc_q = 0.0
            acc_p = 0.0
            for c in range(n):
                mp = lin[i, 2 * n + c]
                acc_q -= mp * kk[c, l]
                acc_p -= mp * cc[c, l]
            lin[i, 2 * l] = acc_q
            lin[i, 2 * l + 1] = acc_p


@njit(cache=True)
def _reaction_operator(mdl, modes, mask, r_lin, r_drive, r_const, r_slip):
    """The stuck contacts' reactions lambda = -A_S H f_free of one mode combination as

        lambda = r_lin y + r_drive cos(eta t) + r_const + sum_j r_slip[:, j] mu_j,

    assembled once per phase (rows of contacts not stuck are 0), so that sampling the
    event functions bound - |lambda| inside a step costs a few products."""
    kk, cc, g, hh, load, f_off = mdl[1], mdl[2], mdl[3], mdl[4], mdl[5], mdl[6]
    famp, forced, sub_a = mdl[12], mdl[14], mdl[15]
    n = kk.shape[0]
    k = g.shape[0]
    for j in range(k):
        for l in range(2 * n):
            r_lin[j, l] = 0.0
        r_drive[j] = 0.0
        r_const[j] = 0.0
        for jj in range(k):
            r_slip[j, jj] = 0.0
        if not (mask >> j & 1):
            continue
        for i in range(k):
            a = sub_a[mask, j, i]
            if a == 0.0:
                continue
            for c in range(n):
                ah = a * hh[i, c]
                for l in range(n):
                    r_lin[j, 2 * l] += ah * kk[c, l]
                    r_lin[j, 2 * l + 1] += ah * cc[c, l]
                if forced == 1:
                    r_drive[j] -= ah * famp[c]
                for jj in range(k):
                    r_const[j] += ah * g[jj, c] * f_off[jj]
                    if modes[jj] != 0:
                        r_slip[j, jj] += ah * g[jj, c] * modes[jj] * load[jj]


@njit(cache=True)
def _event_functions(mdl, t, y, modes, mask, f, z, lam, out):
    """One function per contact, > 0 while its mode is valid (crossing to <= 0 = event)."""
    g = mdl[3]
    bound = mdl[7]
    v0 = mdl[10]
    vs = mdl[11]
    n = g.shape[1]
    if mask != 0:
        _forces(mdl, t, y, modes, mask, f, z, lam)
    w_belt = v0 / vs
    for j in range(modes.size):
        if modes[j] == 0:
            out[j] = bound[j] - abs(lam[j])
        else:
            w = 0.0
            for l in range(n):
                w += g[j, l] * y[2 * l + 1]
            out[j] = modes[j] * (w - w_belt)


@njit(cache=True)
def _snap(mdl, y, modes, r, u):
    """Put the velocities back onto the stick constraints G_S p = w_belt (least M-norm)."""
    minv, g, v0, vs, sub_a, unit_col = mdl[0], mdl[3], mdl[10], mdl[11], mdl[15], mdl[18]
    mask = _stuck_mask(modes)
    if mask == 0:
        return
    n = minv.shape[0]
    k = g.shape[0]
    w_belt = v0 / vs
    for j in range(k):
        r[j] = 0.0
        if mask >> j & 1:
            acc = w_belt
            for l in range(n):
                acc -= g[j, l] * y[2 * l + 1]
            r[j] = acc
    for j in range(k):
        acc = 0.0
        for i in range(k):
            acc += sub_a[mask, j, i] * r[i]
        u[j] = acc
    for i in range(n):
        acc = 0.0
        for l in range(n):
            for j in range(k):
                acc += minv[i, l] * g[j, l] * u[j]
        y[2 * i + 1] += acc
    # exact for the unit contact rows of the paper's models (round-off of A_S M^-1 aside)
    for j in range(k):
        if mask >> j & 1 and unit_col[j] >= 0:
            y[2 * unit_col[j] + 1] = w_belt


@njit(cache=True)
def _resolve(mdl, t, y, modes, f, z, lam):
    """Release stuck contacts whose reaction exceeds the static bound, worst first."""
    bound = mdl[7]
    k = modes.size
    for _ in range(k + 1):
        mask = _stuck_mask(modes)
        if mask == 0:
            return
        _forces(mdl, t, y, modes, mask, f, z, lam)
        worst = -1
        worst_excess = 0.0
        for j in range(k):
            if modes[j] == 0:
                excess = abs(lam[j]) - bound[j] * (1.0 + BOUND_SLACK)
                if excess > worst_excess:
                    worst_excess = excess
                    worst = j
        if worst < 0:
            return
        modes[worst] = -1 if lam[worst] > 0.0 else 1


@njit(cache=True)
def _safe_step(gap, slope, curvature):
    """Largest h with gap - slope h - curvature h^2/2 > 0 (no crossing before t + h)."""
    # a reaction exactly on the static bound and moving inwards (slope < 0) stays stuck:
    # only a gap that is closing may release at once
    if gap < 0.0 or (gap == 0.0 and slope >= 0.0):
        return 0.0
    if curvature == 0.0:
        return gap / slope if slope > 0.0 else np.inf
    disc = math.sqrt(slope * slope + 2.0 * curvature * gap)
    if slope >= 0.0:
        return 2.0 * gap / (slope + disc)
    return (disc - slope) / curvature


@njit(cache=True)
def _stuck_breakaway(mdl, t_a, y, mask, t_limit, event_tol, la, lb, lc):
    """Closed-form stick of every degree of freedom: first time after t_a at which some
    |lambda_j(t)| = mu0 F_N_j, with lambda(t) = la + lb (t - t_a) + lc cos(eta t).

    Returns (t_break, contact) or (t_limit, -1); contact -2 if the search did not finish.
    """
    kk, cc, g, hh, f_off, bound = mdl[1], mdl[2], mdl[3], mdl[4], mdl[6], mdl[7]
    famp, eta, forced, sub_a = mdl[12], mdl[13], mdl[14], mdl[15]
    n = kk.shape[0]
    k = g.shape[0]
    # z = H f for the three parts of f_free(t) = f_a + f_b (t - t_a) + famp cos(eta t):
    # f_a = -K q0 - C p - G^T F_off, f_b = -K p (p is fixed while every dof is stuck)
    for i in range(k):
        za = 0.0
        zb = 0.0
        zc = 0.0
        for l in range(n):
            f_a = 0.0
            f_b = 0.0
            for jj in range(k):
                f_a -= g[jj, l] * f_off[jj]
            for q in range(n):
                f_a -= kk[l, q] * y[2 * q] + cc[l, q] * y[2 * q + 1]
                f_b -= kk[l, q] * y[2 * q + 1]
            za += hh[i, l] * f_a
            zb += hh[i, l] * f_b
            zc += hh[i, l] * famp[l]
        la[i] = za
        lb[i] = zb
        lc[i] = zc if forced == 1 else 0.0
    # lambda = -A_S z (the upper halves of la/lb/lc are scratch)
    for j in range(k):
        sa = 0.0
        sb = 0.0
        sc = 0.0
        for i in range(k):
            a = sub_a[mask, j, i]
            sa -= a * la[i]
            sb -= a * lb[i]
            sc -= a * lc[i]
        la[k + j] = sa
        lb[k + j] = sb
        lc[k + j] = sc
    for j in range(k):
        la[j] = la[k + j]
        lb[j] = lb[k + j]
        lc[j] = lc[k + j]
    tau = 0.0
    span = t_limit - t_a
    for _ in range(100000):
        t = t_a + tau
        cos_t = math.cos(eta * t) if forced == 1 else 1.0
        sin_t = math.sin(eta * t) if forced == 1 else 0.0
        step = np.inf
        hit = -1
        for j in range(k):
            if not (mask >> j & 1):
                continue
            lam = la[j] + lb[j] * tau + lc[j] * cos_t
            dlam = lb[j] - lc[j] * eta * sin_t
            curvature = abs(lc[j]) * eta * eta
            up = _safe_step(bound[j] - lam, dlam, curvature)
            down = _safe_step(bound[j] + lam, -dlam, curvature)
            h = min(up, down)
            if h < step:
                step = h
                hit = j
        if tau + step >= span:
            return t_limit, -1
        if step <= event_tol:
            return t_a + tau + step, hit
        tau += step
    return t_a + tau, -2


@njit(cache=True)
def _quartic(q, theta):
    """Event function of a slip contact on the dense output, nested form of CONTD5."""
    t1 = 1.0 - theta
    return q[0] + theta * (q[1] + t1 * (q[2] + theta * (q[3] + t1 * q[4])))


@njit(cache=True)
def _quartic_slope(q, theta):
    """d/dtheta of :func:`_quartic` from the power form a0 + a1 theta + ... + a4 theta^4."""
    a1 = q[1] + q[2]
    a2 = q[3] + q[4] - q[2]
    a3 = -(q[3] + 2.0 * q[4])
    return a1 + theta * (2.0 * a2 + theta * (3.0 * a3 + 4.0 * q[4] * theta))


@njit(cache=True)
def _slope_root(q, a, b, event_tol_theta):
    """Root of the slope on [a, b], where it is monotone and changes sign (bisection)."""
    sa = _quartic_slope(q, a)
    for _ in range(200):
        if b - a <= event_tol_theta:
            break
        c = 0.5 * (a + b)
        sc = _quartic_slope(q, c)
        if (sc < 0.0) == (sa < 0.0):
            a, sa = c, sc
        else:
            b = c
    return 0.5 * (a + b)


@njit(cache=True)
def _quartic_root(q, a, b, event_tol_theta):
    """Illinois root of the quartic on [a, b] with q(a) > 0 >= q(b); the end after it."""
    ga, gb = _quartic(q, a), _quartic(q, b)
    side = 0
    for it in range(200):
        if b - a <= event_tol_theta:
            break
        if it % 8 == 7 or gb == ga:
            c = 0.5 * (a + b)
        else:
            c = (a * gb - b * ga) / (gb - ga)
            if not (a < c < b):
                c = 0.5 * (a + b)
        gc = _quartic(q, c)
        if gc > 0.0:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
    return b


@njit(cache=True)
def _bernstein_lowest(q):
    """Smallest Bernstein coefficient of the quartic ``q`` on [0, 1]: a lower bound of it
    there (convex hull property), exact at theta = 0 and 1."""
    a1 = q[1] + q[2]
    a2 = q[3] + q[4] - q[2]
    a3 = -(q[3] + 2.0 * q[4])
    b1 = q[0] + 0.25 * a1
    b2 = q[0] + 0.5 * a1 + a2 / 6.0
    b3 = q[0] + 0.75 * a1 + 0.5 * a2 + 0.25 * a3
    return min(q[0], b1, b2, b3, q[0] + q[1])


@njit(cache=True)
def _slip_event(q, armed, touch_tol, event_tol_theta):
    """First event of a slip contact within a step: (theta, came_from_above).

    For a slip contact the event function s (G p - w_belt) is linear in the state, so on
    the Dormand-Prince dense output it is exactly the quartic ``q`` in theta. Its
    Bernstein coefficients bound it from below (convex hull property): when all exceed
    ``touch_tol`` no event is possible and nothing else is evaluated. Otherwise the quartic
    is split at its critical points into monotone pieces, which decide rigorously

    * a crossing: a piece that goes from > 0 to <= 0 (root to event_tol), and
    * a grazing touch: an interior minimum in (0, touch_tol] reached from above
      ``touch_tol`` (since the contact's last switch: ``armed``). Sampling alone misses
      both when the dip lies between samples (issue 7, grazing).

    ``q`` is a tuple (no array: this runs at every step). theta = 2.0 means no event.
    """
    lowest = _bernstein_lowest(q)
    if lowest > touch_tol:
        return 2.0, True
    above = armed or q[0] > touch_tol
    if lowest > 0.0 and not above:
        # no crossing possible, no touch possible before the function has been above tol
        return 2.0, q[0] + q[1] > touch_tol
    a2 = q[3] + q[4] - q[2]
    a3 = -(q[3] + 2.0 * q[4])
    # critical points of the quartic: roots of its cubic slope, isolated between the
    # roots of the quadratic d2 = 2 a2 + 6 a3 theta + 12 a4 theta^2 (slope monotone there)
    a4 = q[4]
    n_break = 0
    break_1 = 1.0
    break_2 = 1.0
    qa, qb, qc = 12.0 * a4, 6.0 * a3, 2.0 * a2
    if qa != 0.0:
        disc = qb * qb - 4.0 * qa * qc
        if disc > 0.0:
            root = math.sqrt(disc)
            # numerically stable pair of roots
            tmp = -0.5 * (qb + math.copysign(root, qb))
            r1 = tmp / qa
            r2 = qc / tmp if tmp != 0.0 else r1
            for r in (min(r1, r2), max(r1, r2)):
                if 0.0 < r < 1.0 and not (n_break == 1 and r == break_1):
                    if n_break == 0:
                        break_1 = r
                    else:
                        break_2 = r
                    n_break += 1
    elif qb != 0.0:
        r1 = -qc / qb
        if 0.0 < r1 < 1.0:
            break_1 = r1
            n_break = 1
    # walk the monotone pieces of the slope, then of the quartic, in time order
    left = 0.0
    s_left = _quartic_slope(q, 0.0)
    g_left = q[0]
    for i in range(n_break + 1):
        right = break_1 if i == 0 else break_2
        if i == n_break:
            right = 1.0
        s_right = _quartic_slope(q, right)
        # inside [left, right] the slope is monotone: at most one critical point c
        if (s_left < 0.0 and s_right > 0.0) or (s_left > 0.0 and s_right < 0.0):
            c = _slope_root(q, left, right, 1e-3 * event_tol_theta)
        else:
            c = right
        for piece in range(2):
            lo_t = left if piece == 0 else c
            hi_t = c if piece == 0 else right
            if hi_t <= lo_t:
                continue
            g_hi = _quartic(q, hi_t)
            if g_left > 0.0 and g_hi <= 0.0:
                return _quartic_root(q, lo_t, hi_t, event_tol_theta), above
            is_minimum = piece == 0 and c < right and s_left < 0.0
            if is_minimum and above and 0.0 < g_hi <= touch_tol:
                return c, above
            if g_hi > touch_tol:
                above = True
            g_left = g_hi
        left, s_left = right, s_right
    return 2.0, above


@njit(cache=True)
def _log_changes(
    t,
    y_event,
    y,
    before,
    modes,
    section_kind,
    section_contact,
    ev_t,
    ev_c,
    ev_from,
    ev_to,
    ev_y,
    log_events,
    sections_t,
    sections_y,
    counters,
):
    for j in range(modes.size):
        if modes[j] == before[j]:
            continue
        counters[C_EVENTS] += 1
        counters[C_WINDOW_EVENTS] += 1
        if log_events:
            n = counters[C_LOGGED]
            ev_t[n] = t
            ev_c[n] = j
            ev_from[n] = before[j]
            ev_to[n] = modes[j]
            ev_y[n, :] = y_event
            counters[C_LOGGED] = n + 1
        if section_kind == SECTION_EVENT and j == section_contact and before[j] == 0:
            n = counters[C_SECTIONS]
            sections_t[n] = t
            sections_y[n, :] = y
            counters[C_SECTIONS] = n + 1


@njit(cache=True)
def _decide_initial_modes(mdl, t, y, modes):
    """Consistent modes at the start: contacts at belt speed stick if the static bound
    (eq. 4) holds their reaction, else slip the way the reaction pushes them."""
    g, v0, vs = mdl[3], mdl[10], mdl[11]
    n = g.shape[1]
    k = g.shape[0]
    f = np.empty(n)
    z = np.empty(k)
    lam = np.empty(k)
    r = np.empty(k)
    u = np.empty(k)
    w_belt = v0 / vs
    for j in range(k):
        w = 0.0
        for l in range(n):
            w += g[j, l] * y[2 * l + 1]
        d = w - w_belt
        if abs(d) <= BELT_SPEED_MATCH * max(1.0, abs(w_belt)):
            modes[j] = 0
        else:
            modes[j] = 1 if d > 0.0 else -1
    _snap(mdl, y, modes, r, u)
    _resolve(mdl, t, y, modes, f, z, lam)


@njit(cache=True, nogil=True)
def _integrate(
    mdl,
    y,
    modes,
    state,
    counters,
    t_end,
    opts,
    obs,
    samples_t,
    samples_y,
    sections_t,
    sections_y,
    ev_t,
    ev_c,
    ev_from,
    ev_to,
    ev_y,
    step_budget,
    section_target,
):
    """Advance (state[F_T], y, modes) towards t_end; resumable after any return."""
    rtol, atol, event_tol, h_max, max_rate, max_steps, max_events = opts
    t0, rate, section_kind, phi, eta_section, section_contact, log_flag = obs
    log_events = log_flag == 1
    g, sub_full, sub_p = mdl[3], mdl[16], mdl[17]
    n = g.shape[1]
    k = g.shape[0]
    m = 2 * n
    # stage derivatives k1..k7 (rows)
    ks = np.empty((7, m))
    y_stage = np.empty(m)
    y_new = np.empty(m)
    y_event = np.empty(m)
    scratch = np.empty(m)
    rc = np.zeros((5, m))
    f = np.empty(n)
    z = np.empty(k)
    lam = np.empty(k)
    r = np.empty(k)
    u = np.empty(k)
    g_samples = np.empty((N_EVENT_SAMPLES + 1, k))
    g_a = np.empty(k)
    q = np.empty(5)
    # a slip contact's grazing touch counts once its event function has been above
    # touch_tol since its last switch (no touch right after a switch at v_r = 0)
    armed = np.zeros(k, dtype=np.int64)
    armed_next = np.zeros(k, dtype=np.int64)
    lin = np.empty((n, 3 * n))
    drive = np.empty(n)
    const = np.empty(n)
    slip_dir = np.empty((k, n))
    phase_modes = np.full(k, 9, dtype=np.int64)
    r_lin = np.empty((k, m))
    r_drive = np.empty(k)
    r_const = np.empty(k)
    r_slip = np.empty((k, k))
    mu_slip = np.empty(k)
    bound = mdl[7]
    fp, fcode, v0, vs, eta = mdl[8], mdl[9], mdl[10], mdl[11], mdl[13]
    before = np.empty(k, dtype=np.int64)
    la = np.empty(2 * k)
    lb = np.empty(2 * k)
    lc = np.empty(2 * k)

    w_belt = mdl[10] / mdl[11]
    # a slip whose v_r comes within the integration tolerance of 0 touches belt speed
    touch_tol = atol + rtol * abs(w_belt)
    steps_this_call = 0
    need_k1 = True
    t_record = _next_record_time(t0, rate, section_kind, phi, eta_section, counters)
    while True:
        t = state[F_T]
        if t >= t_end:
            return DONE
        if section_target >= 0 and counters[C_SECTIONS] >= section_target:
            return SECTION_TARGET
        if steps_this_call >= step_budget:
            return YIELDED
        if counters[C_STEPS] >= max_steps:
            return ERR_MAX_STEPS
        if log_events and counters[C_LOGGED] + k + 1 > ev_t.size:
            return BUFFER_FULL
        if section_kind == SECTION_EVENT and counters[C_SECTIONS] + k + 1 > sections_t.size:
            return BUFFER_FULL
        if t - state[F_WINDOW] >= 1.0:
            state[F_WINDOW] = t
            counters[C_WINDOW_EVENTS] = 0
        if counters[C_WINDOW_EVENTS] > max_rate:
            counters[C_DETAIL] = 0
            return ERR_CHATTER
        if max_events >= 0 and counters[C_EVENTS] > max_events:
            return ERR_MAX_EVENTS

        mask = 0
        for j in range(k):
            if modes[j] == 0:
                mask |= 1 << j
        if sub_full[mask] == 1:
            # ---- analytic stick phase: q = q0 + p (t - t_a), p fixed
            for i in range(n):
                y[2 * i + 1] = sub_p[mask, i]
            t_b, hit = _stuck_breakaway(mdl, t, y, mask, t_end, event_tol, la, lb, lc)
            if hit == -2:
                return ERR_BREAKAWAY
            span = t_b - t
            for i in range(m):
                rc[0, i] = y[i]
                rc[2, i] = 0.0
                rc[3, i] = 0.0
                rc[4, i] = 0.0
            for i in range(n):
                rc[1, 2 * i] = y[2 * i + 1] * span
                rc[1, 2 * i + 1] = 0.0
            if _record_interval(
                rc,
                t,
                span,
                t_b,
                t0,
                rate,
                section_kind,
                phi,
                eta_section,
                samples_t,
                samples_y,
                sections_t,
                sections_y,
                counters,
                scratch,
            ):
                return BUFFER_FULL
            t_record = _next_record_time(t0, rate, section_kind, phi, eta_section, counters)
            for i in range(n):
                y[2 * i] += y[2 * i + 1] * span
            state[F_T] = t_b
            counters[C_STEPS] += 1
            steps_this_call += 1
            need_k1 = True
            if hit >= 0:
                for j in range(k):
                    before[j] = modes[j]
                _forces(mdl, t_b, y, modes, mask, f, z, lam)
                modes[hit] = -1 if lam[hit] > 0.0 else 1
                _resolve(mdl, t_b, y, modes, f, z, lam)
                for j in range(k):
                    if modes[j] != before[j]:
                        armed[j] = 0
                _log_changes(
                    t_b,
                    y,
                    y,
                    before,
                    modes,
                    section_kind,
                    section_contact,
                    ev_t,
                    ev_c,
                    ev_from,
                    ev_to,
                    ev_y,
                    log_events,
                    sections_t,
                    sections_y,
                    counters,
                )
            continue

        # ---- one Dormand-Prince 5(4) step in the current mode combination
        h = min(state[F_H], h_max)
        last = False
        if t + h >= t_end:
            h = t_end - t
            last = True
        resolution = 8.0 * 2.220446049250313e-16 * max(1.0, abs(t))
        if last and h <= resolution:
            # an event (a breakaway) located within round-off of t_end: the time left is
            # below the resolution of t, so finish with the state as it is (positions
            # moved on), instead of a step that would underflow
            for i in range(m):
                rc[0, i] = y[i]
                rc[1, i] = 0.0
                rc[2, i] = 0.0
                rc[3, i] = 0.0
                rc[4, i] = 0.0
            for i in range(n):
                rc[1, 2 * i] = y[2 * i + 1] * h
            if _record_interval(
                rc, t, h, t_end, t0, rate, section_kind, phi, eta_section, samples_t,
                samples_y, sections_t, sections_y, counters, scratch,
            ):  # fmt: skip
                return BUFFER_FULL
            t_record = _next_record_time(t0, rate, section_kind, phi, eta_section, counters)
            for i in range(n):
                y[2 * i] += y[2 * i + 1] * h
            state[F_T] = t_end
            continue
        if h <= resolution:
            return ERR_UNDERFLOW
        for j in range(k):
            if phase_modes[j] != modes[j]:
                _phase_operator(mdl, modes, mask, lin, drive, const, slip_dir)
                _reaction_operator(mdl, modes, mask, r_lin, r_drive, r_const, r_slip)
                for jj in range(k):
                    phase_modes[jj] = modes[jj]
                break
        # stages k1 (unless carried over, FSAL) to k7 = f(t + h, y_new). The vector field of
        # the phase is written out here rather than called: with n = 1 or 2 a call, which
        # passes arrays and counts their references, costs several times the arithmetic
        first_stage = 1
        if need_k1:
            first_stage = 0
            need_k1 = False
        cos_t = 0.0
        for st in range(first_stage, 7):
            c_st = DP_C[st]
            for i in range(m):
                acc = 0.0
                for prior in range(st):
                    acc += DP_A[st, prior] * ks[prior, i]
                y_stage[i] = y[i] + h * acc
            # one cosine per stage time (stages 6 and 7 share t + h)
            if eta != 0.0 and st != 6:
                cos_t = math.cos(eta * (t + c_st * h))
            for i in range(n):
                acc = const[i] + drive[i] * cos_t
                for l in range(m):
                    acc += lin[i, l] * y_stage[l]
                ks[st, 2 * i + 1] = acc
            for j in range(k):
                s_j = modes[j]
                if s_j == 0:
                    continue
                w = 0.0
                for l in range(n):
                    w += g[j, l] * y_stage[2 * l + 1]
                mu = _mu_slip(fcode, fp, s_j * (vs * w - v0))
                for i in range(n):
                    ks[st, 2 * i + 1] += slip_dir[j, i] * mu
            for i in range(n):
                ks[st, 2 * i] = y_stage[2 * i + 1]
        # the last stage was evaluated at y_new (the B row of DP5 is its A row)
        for i in range(m):
            y_new[i] = y_stage[i]
        err = 0.0
        for i in range(m):
            e = h * (
                E1 * ks[0, i]
                + E3 * ks[2, i]
                + E4 * ks[3, i]
                + E5 * ks[4, i]
                + E6 * ks[5, i]
                + E7 * ks[6, i]
            )
            scale = atol + rtol * max(abs(y[i]), abs(y_new[i]))
            err += (e / scale) ** 2
        err = math.sqrt(err / m)
        counters[C_STEPS] += 1
        steps_this_call += 1
        if not math.isfinite(err):
            if h < 1e-3 * state[F_H] + 1e-300:
                return ERR_NONFINITE
            state[F_H] = 0.1 * h
            counters[C_REJECTED] += 1
            continue
        # PI step-size control (Hairer & Wanner's DOPRI5: beta = 0.04)
        fac11 = err**0.17 if err > 0.0 else 0.0
        if err > 1.0:
            state[F_H] = h / min(5.0, fac11 / 0.9)
            counters[C_REJECTED] += 1
            continue
        fac = fac11 / state[F_FACOLD] ** 0.04
        fac = max(0.1, min(5.0, fac / 0.9))
        h_next = h / fac

        # dense output coefficients of the accepted step
        for i in range(m):
            dy = y_new[i] - y[i]
            bspl = h * ks[0, i] - dy
            rc[0, i] = y[i]
            rc[1, i] = dy
            rc[2, i] = bspl
            rc[3, i] = dy - h * ks[6, i] - bspl
            rc[4, i] = h * (
                D1 * ks[0, i]
                + D3 * ks[2, i]
                + D4 * ks[3, i]
                + D5 * ks[4, i]
                + D6 * ks[5, i]
                + D7 * ks[6, i]
            )

        # ---- events. Slip contacts: exact analysis of their quartic on the dense output
        theta_event = 2.0
        contact = -1
        for j in range(k):
            if modes[j] == 0:
                continue
            sj = modes[j]
            for i in range(5):
                acc = 0.0
                for l in range(n):
                    acc += g[j, l] * rc[i, 2 * l + 1]
                q[i] = sj * acc
            quartic = (q[0] - sj * w_belt, q[1], q[2], q[3], q[4])
            if _bernstein_lowest(quartic) > touch_tol:
                # most steps: the convex hull bound proves the step free of this event
                armed_next[j] = 1
                continue
            theta_j, above = _slip_event(quartic, armed[j] == 1, touch_tol, event_tol / h)
            armed_next[j] = 1 if above else 0
            if theta_j < theta_event:
                theta_event = theta_j
                contact = j
        # stuck contacts (some dof still slipping): sample the reactions inside the step
        if mask != 0:
            for s in range(N_EVENT_SAMPLES + 1):
                theta = s / N_EVENT_SAMPLES
                if s == 0:
                    for i in range(m):
                        scratch[i] = y[i]
                elif s == N_EVENT_SAMPLES:
                    for i in range(m):
                        scratch[i] = y_new[i]
                else:
                    t1 = 1.0 - theta
                    for i in range(m):
                        scratch[i] = rc[0, i] + theta * (
                            rc[1, i] + t1 * (rc[2, i] + theta * (rc[3, i] + t1 * rc[4, i]))
                        )
                cos_s = math.cos(eta * (t + theta * h)) if eta != 0.0 else 0.0
                for jj in range(k):
                    if modes[jj] != 0:
                        w = 0.0
                        for l in range(n):
                            w += g[jj, l] * scratch[2 * l + 1]
                        mu_slip[jj] = _mu_slip(fcode, fp, modes[jj] * (vs * w - v0))
                for j in range(k):
                    if modes[j] != 0:
                        continue
                    reaction = r_const[j] + r_drive[j] * cos_s
                    for l in range(m):
                        reaction += r_lin[j, l] * scratch[l]
                    for jj in range(k):
                        if modes[jj] != 0:
                            reaction += r_slip[j, jj] * mu_slip[jj]
                    g_samples[s, j] = bound[j] - abs(reaction)
            for j in range(k):
                if modes[j] != 0:
                    continue
                theta_j = _stuck_event(
                    mdl, rc, t, h, modes, mask, j, g_samples, event_tol, f, z, lam, scratch, g_a
                )
                if theta_j < theta_event:
                    theta_event = theta_j
                    contact = j

        if contact < 0:
            # most steps hold no sample and no section point: skip the call for them
            if t + h >= t_record:
                if _record_interval(
                    rc, t, h, t + h, t0, rate, section_kind, phi, eta_section, samples_t,
                    samples_y, sections_t, sections_y, counters, scratch,
                ):  # fmt: skip
                    return BUFFER_FULL
                t_record = _next_record_time(t0, rate, section_kind, phi, eta_section, counters)
            state[F_T] = t_end if last else t + h
            for i in range(m):
                y[i] = y_new[i]
                ks[0, i] = ks[6, i]
            for j in range(k):
                if modes[j] != 0:
                    armed[j] = armed_next[j]
            if mask != 0:
                # keep the linear stick invariants exact against round-off
                _snap(mdl, y, modes, r, u)
                need_k1 = True
            state[F_H] = h_next
            state[F_FACOLD] = max(err, 1e-4)
            continue

        t_event = t + theta_event * h
        _dense_value(rc, theta_event, y_event)
        if _record_interval(
            rc,
            t,
            h,
            t_event,
            t0,
            rate,
            section_kind,
            phi,
            eta_section,
            samples_t,
            samples_y,
            sections_t,
            sections_y,
            counters,
            scratch,
        ):
            return BUFFER_FULL
        t_record = _next_record_time(t0, rate, section_kind, phi, eta_section, counters)
        for i in range(m):
            y[i] = y_event[i]
        for j in range(k):
            before[j] = modes[j]
        if modes[contact] != 0:
            modes[contact] = 0
            _snap(mdl, y, modes, r, u)
            _resolve(mdl, t_event, y, modes, f, z, lam)
        else:
            _forces(mdl, t_event, y, modes, mask, f, z, lam)
            modes[contact] = -1 if lam[contact] > 0.0 else 1
            _resolve(mdl, t_event, y, modes, f, z, lam)
        _snap(mdl, y, modes, r, u)
        state[F_T] = t_event
        state[F_H] = h_next
        state[F_FACOLD] = max(err, 1e-4)
        need_k1 = True
        for j in range(k):
            if modes[j] != before[j]:
                armed[j] = 0
        _log_changes(
            t_event,
            y_event,
            y,
            before,
            modes,
            section_kind,
            section_contact,
            ev_t,
            ev_c,
            ev_from,
            ev_to,
            ev_y,
            log_events,
            sections_t,
            sections_y,
            counters,
        )


@njit(cache=True)
def _stuck_event(mdl, rc, t, h, modes, mask, j, g_samples, event_tol, f, z, lam, scratch, g_work):
    """First release of stuck contact j within a step from the sampled g = bound - |lam|.

    A crossing between samples is refined on the dense output. A sampled interior minimum
    that the parabola through its neighbours puts at or below zero may hide a brief
    excursion beyond the static bound between the samples (grazing); its minimum is then
    located by golden section and, if it crossed, refined. Returns 2.0 if no release.
    """
    n_samples = g_samples.shape[0] - 1
    for s in range(1, n_samples + 1):
        g_a, g_b = g_samples[s - 1, j], g_samples[s, j]
        # a reaction that starts exactly on the static bound is released when it moves
        # outwards (else it would stay stuck beyond the bound)
        start_on_bound = s == 1 and g_a == 0.0
        if (g_a > 0.0 or start_on_bound) and g_b <= 0.0:
            return _refine(
                mdl, rc, t, h, modes, mask, j, (s - 1) / n_samples, s / n_samples, g_a, g_b,
                event_tol, f, z, lam, scratch, g_work,
            )  # fmt: skip
        if s == n_samples or g_a <= 0.0:
            continue
        g_c = g_samples[s + 1, j]
        if not (g_b < g_a and g_b <= g_c):
            continue
        # vertex of the parabola through the three samples (spacing 1)
        curvature = g_a - 2.0 * g_b + g_c
        vertex = g_b - (g_c - g_a) ** 2 / (8.0 * curvature) if curvature > 0.0 else g_b
        if vertex > 0.5 * g_b:
            continue
        lo, hi = (s - 1) / n_samples, (s + 1) / n_samples
        golden = 0.6180339887498949
        x1 = hi - golden * (hi - lo)
        x2 = lo + golden * (hi - lo)
        f1 = _contact_event_value(mdl, rc, t, h, modes, mask, j, x1, f, z, lam, scratch, g_work)
        f2 = _contact_event_value(mdl, rc, t, h, modes, mask, j, x2, f, z, lam, scratch, g_work)
        for _ in range(200):
            if f1 <= 0.0 or (hi - lo) * h <= event_tol:
                break
            if f1 < f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - golden * (hi - lo)
                f1 = _contact_event_value(
                    mdl, rc, t, h, modes, mask, j, x1, f, z, lam, scratch, g_work
                )
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + golden * (hi - lo)
                f2 = _contact_event_value(
                    mdl, rc, t, h, modes, mask, j, x2, f, z, lam, scratch, g_work
                )
        if f1 <= 0.0:
            left = (s - 1) / n_samples
            return _refine(
                mdl, rc, t, h, modes, mask, j, left, x1, g_a, f1, event_tol, f, z, lam,
                scratch, g_work,
            )  # fmt: skip
    return 2.0


@njit(cache=True)
def _contact_event_value(mdl, rc, t, h, modes, mask, j, theta, f, z, lam, scratch, g_work):
    _dense_value(rc, theta, scratch)
    _event_functions(mdl, t + theta * h, scratch, modes, mask, f, z, lam, g_work)
    return g_work[j]


@njit(cache=True)
def _refine(
    mdl,
    rc,
    t,
    h,
    modes,
    mask,
    j,
    theta_a,
    theta_b,
    g_a_val,
    g_b_val,
    event_tol,
    f,
    z,
    lam,
    scratch,
    g_work,
):
    """Illinois (modified regula falsi) root of event function j on the dense output;
    returns the bracket end after the crossing, to event_tol in absolute time."""
    a, b = theta_a, theta_b
    ga, gb = g_a_val, g_b_val
    side = 0
    for it in range(200):
        if (b - a) * h <= event_tol:
            break
        if it % 8 == 7 or gb == ga:
            c = 0.5 * (a + b)
        else:
            c = (a * gb - b * ga) / (gb - ga)
            if not (a < c < b):
                c = 0.5 * (a + b)
        _dense_value(rc, c, scratch)
        _event_functions(mdl, t + c * h, scratch, modes, mask, f, z, lam, g_work)
        gc = g_work[j]
        if gc > 0.0:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
        else:
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
    return b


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
    y = np.array(y0, dtype=np.float64).ravel()
    if y.size != model.n_state or not np.all(np.isfinite(y)):
        raise InputError(
            f"initial state must be {model.n_state} finite numbers {model.state_names}, got {y0!r}"
        )
    t0 = float(t0)
    t_end = float(t_end)
    if not (t_end >= t0):
        raise InputError(f"t_end = {t_end} must not be before t0 = {t0}")
    if sample_rate is not None and not (sample_rate > 0 and math.isfinite(sample_rate)):
        raise InputError(f"sample rate {sample_rate!r} must be a positive number")
    if transient < 0:
        raise InputError(f"transient {transient!r} must be >= 0")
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

    mdl = kernel_model(model)
    h_max = options.h_max
    if model.forced:
        h_max = min(h_max, 2.0 * math.pi / model.eta / 8.0)
    opts = (
        float(options.rtol),
        float(options.atol),
        float(options.event_tol),
        float(h_max),
        float(options.max_events_per_time),
        np.int64(options.max_steps),
        np.int64(-1 if options.max_events is None else options.max_events),
    )
    rate = float(sample_rate) if sample_rate is not None else 0.0
    eta_section = float(model.eta) if model.forced else 1.0
    obs = (
        t0,
        rate,
        np.int64(section_kind),
        phi,
        eta_section,
        np.int64(contact),
        np.int64(1 if log_events else 0),
    )
    n_state = model.n_state
    n_samples = math.floor((t_end - t0) * rate * (1 + 1e-12)) + 2 if rate > 0 else 1
    samples_t = np.zeros(n_samples)
    samples_y = np.zeros((n_samples, n_state))
    if section_kind == SECTION_STROBOSCOPIC and math.isfinite(t_end):
        n_sec = max(int((t_end - t0) * model.eta / (2 * math.pi)) - int(transient) + 2, 1)
    else:
        n_sec = 256
    sections_t = np.zeros(n_sec)
    sections_y = np.zeros((n_sec, n_state))
    n_ev = 1024 if log_events else 0
    ev_t = np.zeros(n_ev)
    ev_c = np.zeros(n_ev, dtype=np.int64)
    ev_from = np.zeros(n_ev, dtype=np.int64)
    ev_to = np.zeros(n_ev, dtype=np.int64)
    ev_y = np.zeros((n_ev, n_state))
    state = np.array([t0, 1e-3, 1e-4, t0])
    counters = np.zeros(N_COUNTERS, dtype=np.int64)
    counters[C_SECTION_NEXT] = m_start
    modes = np.zeros(k, dtype=np.int64)
    budget = 200_000 if progress is not None else 2**62
    target = -1 if section_target is None else int(section_target)
    _decide_initial_modes(mdl, t0, y, modes)
    initial_modes = modes.copy()
    while True:
        status = _integrate(
            mdl, y, modes, state, counters, t_end, opts, obs, samples_t, samples_y,
            sections_t, sections_y, ev_t, ev_c, ev_from, ev_to, ev_y, budget, target,
        )  # fmt: skip
        if status in (DONE, SECTION_TARGET):
            break
        if status == YIELDED:
            progress(float(state[F_T]))
            continue
        if status == BUFFER_FULL:
            if counters[C_SAMPLES] >= samples_t.size - 1:
                samples_t, samples_y = _grow(samples_t), _grow(samples_y)
            if counters[C_SECTIONS] + k + 1 >= sections_t.size:
                sections_t, sections_y = _grow(sections_t), _grow(sections_y)
            if log_events and counters[C_LOGGED] + k + 1 >= ev_t.size:
                ev_t, ev_c, ev_from = _grow(ev_t), _grow(ev_c), _grow(ev_from)
                ev_to, ev_y = _grow(ev_to), _grow(ev_y)
            continue
        raise SimulationError(
            _MESSAGES[status].format(t=state[F_T], rate=options.max_events_per_time)
        )
    if progress is not None:
        progress(float(state[F_T]))
    n_s = counters[C_SAMPLES]
    n_sec_found = counters[C_SECTIONS]
    first = int(transient) if section_kind == SECTION_EVENT else 0
    n_log = counters[C_LOGGED]
    events = EventLog(
        t=ev_t[:n_log].copy(),
        contact=ev_c[:n_log].copy(),
        mode_from=ev_from[:n_log].copy(),
        mode_to=ev_to[:n_log].copy(),
        y=ev_y[:n_log].copy(),
    )
    kind = {SECTION_NONE: "none", SECTION_STROBOSCOPIC: "stroboscopic", SECTION_EVENT: "event"}
    return Trajectory(
        t=samples_t[:n_s].copy(),
        y=samples_y[:n_s].copy(),
        state_names=model.state_names,
        section_t=sections_t[first:n_sec_found].copy(),
        section_y=sections_y[first:n_sec_found].copy(),
        section_kind=kind[section_kind],
        section_contact=None if contact < 0 else contact,
        events=events,
        initial_modes=initial_modes,
        final_t=float(state[F_T]),
        final_y=y.copy(),
        final_modes=modes.copy(),
        n_steps=int(counters[C_STEPS]),
        n_rejected=int(counters[C_REJECTED]),
        n_events=int(counters[C_EVENTS]),
        status=0 if status == DONE else 1,
        message="reached t_end" if status == DONE else "section target reached",
    )


def contact_reactions(model: StickSlipModel, t: float, y, modes) -> np.ndarray:
    """Reaction frictions lambda_j of the stuck contacts (mode 0) at (t, y); 0 elsewhere.

    With ``model.friction_offset`` these are the full friction forces F_R(v_r = 0) of
    eq. (3), to be compared with the static bound mu0 F_N of eq. (4).
    """
    mdl = kernel_model(model)
    modes = np.asarray(modes, dtype=np.int64)
    y = np.asarray(y, dtype=np.float64)
    f = np.empty(model.n_dof)
    z = np.empty(model.n_contacts)
    lam = np.empty(model.n_contacts)
    _forces(mdl, float(t), y, modes, _stuck_mask(modes), f, z, lam)
    return lam


def contact_slip_velocity(model: StickSlipModel, y) -> np.ndarray:
    """v_r = velocity_scale * G p - v0 per contact (m/s) for states y (..., n_state)."""
    y = np.asarray(y, dtype=np.float64)
    p = y[..., 1::2]
    return model.velocity_scale * (p @ model.contacts.T) - model.v0
