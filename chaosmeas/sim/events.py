"""Locating the stick and slip transitions of a step on the integrator's dense output.

Each contact has an event function that is positive while its mode is valid:

* slip -> v_r = 0 (crossed or touched): s (G p - w_belt) for a slipping contact. It is
  linear in the state, hence a quartic in the step's dense-output parameter theta: its
  Bernstein coefficients prove most steps event-free at once, and otherwise its monotone
  pieces decide every crossing and every grazing touch (a minimum of |v_r| within
  tolerance of 0), so two sign changes inside one step are not missed (cf. scipy issue
  9228);
* stick -> slip: mu0 F_N - |lambda_j| for a stuck contact (eq. 4), sampled at interior
  points of the step, with a golden-section search where the samples show a dip towards
  the bound.

Only a crossing from > 0 to <= 0 counts, so a function that is exactly 0 at the start of
a phase (just switched) cannot fire at once. When every degree of freedom is held by
stuck contacts the phase is solved in closed form and the breakaway is found by a safe
step on the closed form (:func:`stuck_breakaway`). Every root is refined by the Illinois
method (modified regula falsi), written once: :func:`illinois_trial` and
:func:`illinois_update`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from chaosmeas.sim.dynamics import forces, reaction_bound_gaps
from chaosmeas.sim.integrator import dense_value

# interior points of each step at which the stuck contacts' event functions are sampled
N_EVENT_SAMPLES = 4


class Scratch(NamedTuple):
    """Scratch arrays for the event functions (n dof, k contacts, m = 2n states)."""

    f: np.ndarray  # (n,) generalised forces
    z: np.ndarray  # (k,)
    lam: np.ndarray  # (k,) reactions
    r: np.ndarray  # (k,) snap
    u: np.ndarray  # (k,) snap
    y: np.ndarray  # (m,) a state on the dense output
    g: np.ndarray  # (k,) event functions
    mu: np.ndarray  # (k,) friction coefficients
    samples: np.ndarray  # (N_EVENT_SAMPLES + 1, k) sampled event functions
    before: np.ndarray  # (k,) int64 modes before a transition
    la: np.ndarray  # (2k,) closed-form reaction parts (see stuck_breakaway)
    lb: np.ndarray  # (2k,)
    lc: np.ndarray  # (2k,)


@njit(cache=True, error_model="numpy")
def new_scratch(n, k):
    """A :class:`Scratch` for n dof and k contacts."""
    return Scratch(
        np.empty(n),
        np.empty(k),
        np.empty(k),
        np.empty(k),
        np.empty(k),
        np.empty(2 * n),
        np.empty(k),
        np.empty(k),
        np.empty((N_EVENT_SAMPLES + 1, k)),
        np.empty(k, dtype=np.int64),
        np.empty(2 * k),
        np.empty(2 * k),
        np.empty(2 * k),
    )


@njit(cache=True, error_model="numpy")
def event_functions(mdl, t, y, modes, mask, f, z, lam, out):
    """One function per contact, > 0 while its mode is valid (crossing to <= 0 = event)."""
    g = mdl.contacts
    bound = mdl.static_bound
    n = g.shape[1]
    if mask != 0:
        forces(mdl, t, y, modes, mask, f, z, lam)
    w_belt = mdl.v0 / mdl.velocity_scale
    for j in range(modes.size):
        if modes[j] == 0:
            out[j] = bound[j] - abs(lam[j])
        else:
            w = 0.0
            for l in range(n):
                w += g[j, l] * y[2 * l + 1]
            out[j] = modes[j] * (w - w_belt)


@njit(cache=True, error_model="numpy")
def illinois_trial(a, b, ga, gb, iteration):
    """Next trial point of the Illinois method (modified regula falsi) on the bracket
    [a, b] with ga > 0 >= gb; a bisection every 8th iteration guarantees progress."""
    if iteration % 8 == 7 or gb == ga:
        return 0.5 * (a + b)
    c = (a * gb - b * ga) / (gb - ga)
    if not (a < c < b):
        c = 0.5 * (a + b)
    return c


@njit(cache=True, error_model="numpy")
def illinois_update(a, b, ga, gb, side, c, gc):
    """The bracket after the trial (c, gc): the end on the same side is replaced and, when
    the same end stays twice, the other end's value is halved (Illinois). Returns
    (a, b, ga, gb, side). The root is the bracket end after the crossing, b."""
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
    return a, b, ga, gb, side


@njit(cache=True, error_model="numpy")
def _quartic_root(q, a, b, ga, gb, tol):
    """Crossing of the quartic q in [a, b] (q(a) = ga > 0 >= gb = q(b)) to ``tol``."""
    side = 0
    for it in range(200):
        if b - a <= tol:
            break
        c = illinois_trial(a, b, ga, gb, it)
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, quartic(q, c))
    return b


# ---- stuck contacts, every degree of freedom held: closed form


@njit(cache=True, error_model="numpy")
def safe_step(gap, slope, curvature):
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


@njit(cache=True, error_model="numpy")
def stuck_breakaway(mdl, t_a, y, mask, t_limit, event_tol, la, lb, lc):
    """Closed-form stick of every degree of freedom: first time after t_a at which some
    |lambda_j(t)| = mu0 F_N_j, with lambda(t) = la + lb (t - t_a) + lc cos(eta t).

    Safe steps on a Taylor bound with |lambda''| <= |lambda_c| eta^2 skip no root.
    Returns (t_break, contact) or (t_limit, -1); contact -2 if the search did not finish.
    """
    kk, cc, g, hh = mdl.stiffness, mdl.damping, mdl.contacts, mdl.contacts_minv
    f_off, bound, famp, eta, sub_a = (
        mdl.friction_offset,
        mdl.static_bound,
        mdl.forcing,
        mdl.eta,
        mdl.sub_a,
    )
    forced = mdl.forced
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
            up = safe_step(bound[j] - lam, dlam, curvature)
            down = safe_step(bound[j] + lam, -dlam, curvature)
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


# ---- slip contacts: the quartic on the dense output


@njit(cache=True, error_model="numpy")
def quartic(q, theta):
    """Event function of a slip contact on the dense output, nested form of CONTD5."""
    t1 = 1.0 - theta
    return q[0] + theta * (q[1] + t1 * (q[2] + theta * (q[3] + t1 * q[4])))


@njit(cache=True, error_model="numpy")
def quartic_slope(q, theta):
    """d/dtheta of :func:`quartic` from the power form a0 + a1 theta + ... + a4 theta^4."""
    a1 = q[1] + q[2]
    a2 = q[3] + q[4] - q[2]
    a3 = -(q[3] + 2.0 * q[4])
    return a1 + theta * (2.0 * a2 + theta * (3.0 * a3 + 4.0 * q[4] * theta))


@njit(cache=True, error_model="numpy")
def _slope_root(q, a, b, event_tol_theta):
    """Root of the slope on [a, b], where it is monotone and changes sign (bisection)."""
    sa = quartic_slope(q, a)
    for _ in range(200):
        if b - a <= event_tol_theta:
            break
        c = 0.5 * (a + b)
        sc = quartic_slope(q, c)
        if (sc < 0.0) == (sa < 0.0):
            a, sa = c, sc
        else:
            b = c
    return 0.5 * (a + b)


@njit(cache=True, error_model="numpy", inline="always")
def bernstein_lowest(q):
    """Smallest Bernstein coefficient of the quartic ``q`` on [0, 1]: a lower bound of it
    there (convex hull property), exact at theta = 0 and 1."""
    a1 = q[1] + q[2]
    a2 = q[3] + q[4] - q[2]
    a3 = -(q[3] + 2.0 * q[4])
    b1 = q[0] + 0.25 * a1
    b2 = q[0] + 0.5 * a1 + a2 / 6.0
    b3 = q[0] + 0.75 * a1 + 0.5 * a2 + 0.25 * a3
    return min(q[0], b1, b2, b3, q[0] + q[1])


@njit(cache=True, error_model="numpy")
def slip_event(q, armed, touch_tol, event_tol_theta):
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
    lowest = bernstein_lowest(q)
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
    s_left = quartic_slope(q, 0.0)
    g_left = q[0]
    for i in range(n_break + 1):
        right = break_1 if i == 0 else break_2
        if i == n_break:
            right = 1.0
        s_right = quartic_slope(q, right)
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
            g_hi = quartic(q, hi_t)
            if g_left > 0.0 and g_hi <= 0.0:
                root = _quartic_root(q, lo_t, hi_t, g_left, g_hi, event_tol_theta)
                return root, above
            is_minimum = piece == 0 and c < right and s_left < 0.0
            if is_minimum and above and 0.0 < g_hi <= touch_tol:
                return c, above
            if g_hi > touch_tol:
                above = True
            g_left = g_hi
        left, s_left = right, s_right
    return 2.0, above


@njit(cache=True, error_model="numpy", inline="always")
def first_slip_event(g, w_belt, rc, modes, armed, armed_next, touch_tol, event_tol_theta):
    """Earliest event of the slipping contacts (rows g of G, belt speed w_belt) within a
    step with dense-output rows rc: (theta, contact), (2.0, -1) if none. armed_next[j] <-
    whether contact j's event function has been above touch_tol by the end of the step."""
    n = g.shape[1]
    theta_event = 2.0
    contact = -1
    for j in range(modes.size):
        sj = modes[j]
        if sj == 0:
            continue
        # the event function s (G p - w_belt) on the dense output: project its rows
        q0 = 0.0
        q1 = 0.0
        q2 = 0.0
        q3 = 0.0
        q4 = 0.0
        for l in range(n):
            c = 2 * l + 1
            q0 += g[j, l] * rc[0, c]
            q1 += g[j, l] * rc[1, c]
            q2 += g[j, l] * rc[2, c]
            q3 += g[j, l] * rc[3, c]
            q4 += g[j, l] * rc[4, c]
        q = (sj * q0 - sj * w_belt, sj * q1, sj * q2, sj * q3, sj * q4)
        if bernstein_lowest(q) > touch_tol:
            # most steps: the convex hull bound proves the step free of this event
            armed_next[j] = 1
            continue
        theta_j, above = slip_event(q, armed[j] == 1, touch_tol, event_tol_theta)
        armed_next[j] = 1 if above else 0
        if theta_j < theta_event:
            theta_event = theta_j
            contact = j
    return theta_event, contact


# ---- stuck contacts while some dof still slips: sampled, then refined


@njit(cache=True, error_model="numpy")
def _event_on_dense(ctx, theta):
    """Event function ``j`` at theta of the step (ctx = mdl, rc, t, h, modes, mask, j,
    scratch)."""
    mdl, rc, t, h, modes, mask, j, work = ctx
    dense_value(rc, theta, work.y)
    event_functions(mdl, t + theta * h, work.y, modes, mask, work.f, work.z, work.lam, work.g)
    return work.g[j]


@njit(cache=True, error_model="numpy")
def _dense_root(ctx, a, b, ga, gb, tol):
    """Crossing of the event function of ctx (see :func:`_event_on_dense`) in [a, b]."""
    side = 0
    for it in range(200):
        if b - a <= tol:
            break
        c = illinois_trial(a, b, ga, gb, it)
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, _event_on_dense(ctx, c))
    return b


@njit(cache=True, error_model="numpy")
def sample_reactions(mdl, phase, modes, rc, t, h, y, y_new, work):
    """work.samples[s] <- bound - |lambda| of the stuck contacts at theta = s / N_EVENT_SAMPLES
    of the step (the end points are y and y_new exactly)."""
    m = y.size
    eta = mdl.eta
    scratch = work.y
    for s in range(N_EVENT_SAMPLES + 1):
        theta = s / N_EVENT_SAMPLES
        if s == 0:
            for i in range(m):
                scratch[i] = y[i]
        elif s == N_EVENT_SAMPLES:
            for i in range(m):
                scratch[i] = y_new[i]
        else:
            dense_value(rc, theta, scratch)
        cos_s = math.cos(eta * (t + theta * h)) if eta != 0.0 else 0.0
        reaction_bound_gaps(mdl, phase, modes, cos_s, scratch, work.mu, work.samples, s)


@njit(cache=True, error_model="numpy")
def stuck_release(mdl, rc, t, h, modes, mask, j, event_tol, work):
    """First release of stuck contact j within a step from the sampled g = bound - |lam|
    in work.samples (see :func:`sample_reactions`).

    A crossing between samples is refined on the dense output. A sampled interior minimum
    that the parabola through its neighbours puts at or below zero may hide a brief
    excursion beyond the static bound between the samples (grazing); its minimum is then
    located by golden section and, if it crossed, refined. Returns 2.0 if no release.
    """
    g_samples = work.samples
    n_samples = g_samples.shape[0] - 1
    ctx = (mdl, rc, t, h, modes, mask, j, work)
    tol = event_tol / h
    for s in range(1, n_samples + 1):
        g_a, g_b = g_samples[s - 1, j], g_samples[s, j]
        # a reaction that starts exactly on the static bound is released when it moves
        # outwards (else it would stay stuck beyond the bound)
        start_on_bound = s == 1 and g_a == 0.0
        if (g_a > 0.0 or start_on_bound) and g_b <= 0.0:
            return _dense_root(ctx, (s - 1) / n_samples, s / n_samples, g_a, g_b, tol)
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
        f1 = _event_on_dense(ctx, x1)
        f2 = _event_on_dense(ctx, x2)
        for _ in range(200):
            if f1 <= 0.0 or (hi - lo) * h <= event_tol:
                break
            if f1 < f2:
                hi, x2, f2 = x2, x1, f1
                x1 = hi - golden * (hi - lo)
                f1 = _event_on_dense(ctx, x1)
            else:
                lo, x1, f1 = x1, x2, f2
                x2 = lo + golden * (hi - lo)
                f2 = _event_on_dense(ctx, x2)
        if f1 <= 0.0:
            return _dense_root(ctx, (s - 1) / n_samples, x1, g_a, f1, tol)
    return 2.0


@njit(cache=True, error_model="numpy")
def first_stuck_release(mdl, rc, t, h, modes, mask, event_tol, work):
    """Earliest release of the stuck contacts within the step: (theta, contact)."""
    theta_event = 2.0
    contact = -1
    for j in range(modes.size):
        if modes[j] != 0:
            continue
        theta_j = stuck_release(mdl, rc, t, h, modes, mask, j, event_tol, work)
        if theta_j < theta_event:
            theta_event = theta_j
            contact = j
    return theta_event, contact
