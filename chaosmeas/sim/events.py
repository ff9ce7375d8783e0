"""Locating the stick and slip transitions of a step on the integrator's dense output.

Each contact has an event function that is positive while its mode is valid:

* slip -> v_r = 0 (crossed or touched): s (G p - w_belt) for a slipping contact. It is
  linear in the state, hence a quartic in the step's dense-output parameter theta: its
  Bernstein coefficients prove most steps event-free at once, and otherwise its monotone
  pieces decide every crossing and every grazing touch (a minimum of |v_r| within
  tolerance of 0), so two sign changes inside one step are not missed (cf. scipy issue
  9228), nor a touch whose minimum lies within round-off of a step boundary;
* stick -> slip: mu0 F_N - |lambda_j| for a stuck contact (eq. 4). The reaction is a
  function of the dense-output state and of t (forcing); a rigorous bound on its second
  derivative over the step (Bernstein bounds of the polynomial parts, the friction law's
  derivative bounds, the forcing's) gives safe steps that prove pieces release-free and
  brackets in which the first crossing is certain and simple, so an excursion beyond
  the bound between any samples is not missed (:func:`stuck_release`).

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

from chaosmeas.sim.compiled import COMPILED_ONLY
from chaosmeas.sim.dynamics import forces
from chaosmeas.sim.models.friction import dmu_slip, mu_slip, mu_slip_bounds


class Scratch(NamedTuple):
    """Scratch arrays for the event functions (n dof, k contacts, m = 2n states, ``rows``
    dense-output rows)."""

    f: np.ndarray  # (n,) generalised forces
    z: np.ndarray  # (k,)
    lam: np.ndarray  # (k,) reactions
    r: np.ndarray  # (k,) snap
    u: np.ndarray  # (k,) snap
    y: np.ndarray  # (m,) a state on the dense output
    g: np.ndarray  # (k,) event functions
    poly: np.ndarray  # (k, rows) power forms on the step (see first_stuck_release)
    coef: np.ndarray  # (rows,)
    mu_curvature: np.ndarray  # (k,) bounds of |d^2 mu / d theta^2| of slipping contacts
    before: np.ndarray  # (k,) int64 modes before a transition
    la: np.ndarray  # (2k,) closed-form reaction parts (see stuck_breakaway)
    lb: np.ndarray  # (2k,)
    lc: np.ndarray  # (2k,)


@njit(cache=True, error_model="numpy")
def new_scratch(n, k, rows):
    """A :class:`Scratch` for n dof, k contacts and ``rows`` dense-output rows."""
    return Scratch(
        np.empty(n),
        np.empty(k),
        np.empty(k),
        np.empty(k),
        np.empty(k),
        np.empty(2 * n),
        np.empty(k),
        np.zeros((k, rows)),
        np.empty(rows),
        np.empty(k),
        np.empty(k, dtype=np.int64),
        np.empty(2 * k),
        np.empty(2 * k),
        np.empty(2 * k),
    )


@njit(**COMPILED_ONLY)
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


@njit(**COMPILED_ONLY)
def illinois_trial(a, b, ga, gb, iteration):
    """Next trial point of the Illinois method (modified regula falsi) on the bracket
    [a, b] with ga > 0 >= gb; a bisection every 8th iteration guarantees progress."""
    if iteration % 8 == 7 or gb == ga:
        return 0.5 * (a + b)
    c = (a * gb - b * ga) / (gb - ga)
    if not (a < c < b):
        c = 0.5 * (a + b)
    return c


@njit(**COMPILED_ONLY)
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


@njit(**COMPILED_ONLY)
def _quartic_root(q, a, b, ga, gb, tol):
    """Crossing of the quartic q in [a, b] (q(a) = ga > 0 >= gb = q(b)) to ``tol``."""
    side = np.int64(0)  # not a literal 0: one compiled illinois_update (stuck_mask)
    for it in range(200):
        if b - a <= tol:
            break
        c = illinois_trial(a, b, ga, gb, it)
        a, b, ga, gb, side = illinois_update(a, b, ga, gb, side, c, quartic(q, c))
    return b


# ---- stuck contacts, every degree of freedom held: closed form


@njit(**COMPILED_ONLY)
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


@njit(**COMPILED_ONLY)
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


@njit(**COMPILED_ONLY)
def quartic_slope(q, theta):
    """d/dtheta of :func:`quartic` from the power form a0 + a1 theta + ... + a4 theta^4."""
    a1 = q[1] + q[2]
    a2 = q[3] + q[4] - q[2]
    a3 = -(q[3] + 2.0 * q[4])
    return a1 + theta * (2.0 * a2 + theta * (3.0 * a3 + 4.0 * q[4] * theta))


@njit(**COMPILED_ONLY)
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
    if above and 0.0 < q[0] <= touch_tol and quartic_slope(q, 0.0) >= 0.0:
        # a touch whose minimum lies within round-off of the step's start: the step before
        # saw the function still falling at its end (its slope there rounded below 0),
        # this one sees it rising from its start; neither has the minimum inside
        return 0.0, above
    a2 = q[3] + q[4] - q[2]
    a3 = -(q[3] + 2.0 * q[4])
    # critical points of the quartic: roots of its cubic slope, isolated between the
    # roots of the quadratic d2 = 2 a2 + 6 a3 theta + 12 a4 theta^2 (slope monotone there)
    a4 = q[4]
    n_break = 0
    break_1 = 1.0
    break_2 = 1.0
    qa, qb, qc = 12.0 * a4, 6.0 * a3, 2.0 * a2
    # scaled by a power of two (exact, the roots unchanged) to the order of 1: the squares
    # of the discriminant underflowed below ~1e-154 (q = (0, 0, 0, 0, 1.3e-274), the
    # critical points of theta^2 (1 - theta)^2 q4 lost, so its touch at theta = 1 too)
    size = max(abs(qa), abs(qb), abs(qc))
    if size > 0.0:
        unit = math.ldexp(1.0, -math.frexp(size)[1])
        qa, qb, qc = qa * unit, qb * unit, qc * unit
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
    contact = np.int64(-1)  # not a literal -1: see dynamics.stuck_mask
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


# ---- stuck contacts while some dof still slips: a bound on the dense output
#
# The reaction of a stuck contact j along a step (dense-output parameter theta) is
#
#     lambda_j(theta) = P_j(theta) + r_drive,j cos(eta (t + theta h))
#                       + sum_i r_slip[j, i] mu_i(x_i(theta)),
#
# with P_j = r_lin[j] y(theta) + r_const[j] and the slip speeds x_i = s_i (G_i p - w_belt)
# of the slipping contacts polynomials in theta (the dense output is a polynomial). The
# bound K_j >= |lambda_j''| on the step follows from Bernstein bounds of P_j'', x_i' and
# x_i'' and the friction law's derivative bounds over the range of x_i; with it the
# Taylor bound |lambda(theta + u)| <= |lambda| + lambda' u + K u^2 / 2 proves a piece of the
# step release-free (a safe step) or the next crossing certain and simple (a bracket).

# cap on the safe steps of one contact within one step (a reaction hovering at the bound)
MAX_RELEASE_STEPS = 1000


@njit(cache=True, error_model="numpy", inline="always")
def nested_to_power(q, out):
    """out <- the coefficients a_0..a_d (d = q.size - 1) of the power form of the nested
    dense-output polynomial q_0 + theta (q_1 + (1 - theta) (q_2 + theta (q_3 + ...))), the
    form of the continuous extensions CONTD5 (Hairer, Norsett & Wanner, II.6) and CONTD8."""
    rows = q.size
    for d in range(rows):
        out[d] = 0.0
    out[0] = q[rows - 1]
    for i in range(rows - 2, -1, -1):
        degree = rows - 2 - i  # of the polynomial built so far
        if i % 2 == 0:  # q_i + theta Y
            for d in range(degree + 1, 0, -1):
                out[d] = out[d - 1]
            out[0] = 0.0
        else:  # q_i + (1 - theta) Y
            for d in range(degree + 1, 0, -1):
                out[d] = out[d] - out[d - 1]
        out[0] += q[i]


@njit(cache=True, error_model="numpy", inline="always")
def power_value_slope(a, row, theta):
    """(p(theta), p'(theta)) of the power form p = sum_d a[row, d] theta^d (Horner)."""
    value = 0.0
    slope = 0.0
    for d in range(a.shape[1] - 1, -1, -1):
        slope = slope * theta + value
        value = value * theta + a[row, d]
    return value, slope


@njit(**COMPILED_ONLY)
def bernstein_range(c, degree, span):
    """(smallest, largest) Bernstein coefficient of sum_d c[d] theta^d (d <= degree) on
    [0, span]: bounds of the polynomial there (convex hull property)."""
    lo = np.inf
    hi = -np.inf
    for i in range(degree + 1):
        # b_i = sum_{d <= i} C(i, d) / C(degree, d) c_d span^d
        b = 0.0
        ratio = 1.0
        power = 1.0
        for d in range(i + 1):
            b += ratio * c[d] * power
            ratio *= (i - d) / (degree - d) if d < i else 1.0
            power *= span
        lo = min(lo, b)
        hi = max(hi, b)
    return lo, hi


@njit(**COMPILED_ONLY)
def derivative_bound(a, row, order, span, tmp):
    """Bound of |p^(order)| on [0, span] for p = sum_d a[row, d] theta^d (its Bernstein
    coefficients; tmp is scratch of a.shape[1] entries)."""
    degree = a.shape[1] - 1 - order
    if degree < 0:
        return 0.0
    for d in range(degree + 1):
        factor = 1.0
        for f in range(d + 1, d + order + 1):
            factor *= f
        tmp[d] = factor * a[row, d + order]
    lo, hi = bernstein_range(tmp, degree, span)
    return max(-lo, hi)


@njit(cache=True, error_model="numpy", inline="always")
def reaction_on_dense(poly, j, modes, drive_j, r_slip, fcode, fp, eta, t, h, theta):
    """(lambda_j, d lambda_j / d theta) of stuck contact j at theta of the step, from the
    power forms in ``poly`` (row j: P_j; rows of slipping contacts: their slip speeds)."""
    lam, rate = power_value_slope(poly, j, theta)
    if drive_j != 0.0:
        angle = eta * (t + theta * h)
        lam += drive_j * math.cos(angle)
        rate -= drive_j * eta * h * math.sin(angle)
    for i in range(modes.size):
        if modes[i] != 0 and r_slip[j, i] != 0.0:
            x, dx = power_value_slope(poly, i, theta)
            lam += r_slip[j, i] * mu_slip(fcode, fp, x)
            rate += r_slip[j, i] * dmu_slip(fcode, fp, x) * dx
    return lam, rate


@njit(**COMPILED_ONLY)
def stuck_release(
    poly, j, modes, drive_j, r_slip, fcode, fp, eta, t, h, bound, curvature, theta_limit, tol
):  # fmt: skip
    """First theta in [0, theta_limit] of the step at which stuck contact j is released,
    |lambda_j| reaching the static bound mu0 F_N (eq. 4); 2.0 if none.

    ``curvature`` bounds |lambda_j''| on the step (see :func:`first_stuck_release`), so
    from any theta the reaction lies between the Taylor bounds |lambda| + lambda' u
    -+ K u^2/2 (lambda' taken outwards, towards the nearer bound). The walk:

    * while the upper bound stays below the static bound the piece is release-free: a
      safe step (:func:`safe_step`), which also steps over a reaction that comes close to
      the bound and turns back (a grazing peak between any samples);
    * once the lower bound reaches the static bound at theta + u, a crossing before
      theta + u is certain and |lambda| rises monotonically up to it (its rate stays
      >= sqrt(lambda'^2 - 2 K gap) > 0): one root, located by the Illinois method to
      ``tol`` (theta units).

    A reaction on or beyond the bound (within the release slack) moving outwards is
    released at once; moving inwards it stays stuck. Steps shorter than ``tol`` are not
    resolved: an excursion beyond the bound that lasts less than the event tolerance can
    be stepped over. After MAX_RELEASE_STEPS safe steps (a reaction hovering at the bound
    within round-off) the contact is released where the walk stands.
    """
    theta = 0.0
    for _ in range(MAX_RELEASE_STEPS):
        lam, rate = reaction_on_dense(poly, j, modes, drive_j, r_slip, fcode, fp, eta, t, h, theta)
        gap = bound - abs(lam)
        outward = rate if lam >= 0.0 else -rate
        if gap <= 0.0:
            if outward > 0.0:
                return theta
            # on the bound and moving inwards: held; step past the stretch the linear
            # motion needs to bring it back inside
            step = tol if outward == 0.0 else max(tol, 2.0 * gap / outward)
        else:
            disc = outward * outward - 2.0 * curvature * gap
            if outward > 0.0 and disc > 0.0:
                end = min(theta + 2.0 * gap / (outward + math.sqrt(disc)), theta_limit)
                lam_end, _ = reaction_on_dense(
                    poly, j, modes, drive_j, r_slip, fcode, fp, eta, t, h, end
                )
                g_end = bound - abs(lam_end)
                if g_end <= 0.0:
                    a, b, ga, gb, side = theta, end, gap, g_end, np.int64(0)
                    for it in range(200):
                        if b - a <= tol:
                            break
                        c = illinois_trial(a, b, ga, gb, it)
                        lam_c, _ = reaction_on_dense(
                            poly, j, modes, drive_j, r_slip, fcode, fp, eta, t, h, c
                        )
                        a, b, ga, gb, side = illinois_update(
                            a, b, ga, gb, side, c, bound - abs(lam_c)
                        )
                    return b
                if end >= theta_limit:
                    return 2.0  # monotone up to the limit and still inside the bound
                # round-off at the certain crossing: go on from there
                theta = end
                continue
            step = min(safe_step(bound - lam, rate, curvature),
                       safe_step(bound + lam, -rate, curvature))  # fmt: skip
            step = max(step, tol)
        theta += step
        if theta >= theta_limit:
            return 2.0
    return theta


@njit(cache=True, error_model="numpy")
def first_stuck_release(mdl, phase, modes, rc, t, h, theta_limit, event_tol, work):
    """Earliest release of the stuck contacts within [0, theta_limit] of the step with
    dense-output rows rc: (theta, contact), (2.0, -1) if none.

    The reactions come from the phase's reaction operator (lambda = r_lin y + r_drive
    cos(eta t) + r_const + sum r_slip mu, :func:`chaosmeas.sim.dynamics.reaction_operator`)
    on the dense output; the bound K_j >= |lambda_j''| on [0, theta_limit] is

        max|P_j''| + |r_drive,j| (eta h)^2 + sum_i |r_slip[j, i]| (M2_i max|x_i'|^2
        + M1_i max|x_i''|),

    the maxima from Bernstein coefficients and M1, M2 >= |mu'|, |mu''| over the range of
    the slip speed x_i on the step (:func:`chaosmeas.sim.models.friction.mu_slip_bounds`).
    Limiting the search to theta_limit (the slip contacts' first event) keeps the
    friction law's bounds to speeds the slip really passes.
    """
    g, fp, fcode, v0, vs, eta = (
        mdl.contacts,
        mdl.friction_params,
        mdl.friction_code,
        mdl.v0,
        mdl.velocity_scale,
        mdl.eta,
    )
    bound = mdl.static_bound
    r_lin, r_drive, r_const, r_slip = phase.r_lin, phase.r_drive, phase.r_const, phase.r_slip
    poly, coef, mu_curvature = work.poly, work.coef, work.mu_curvature
    rows = rc.shape[0]
    m = rc.shape[1]
    n = g.shape[1]
    k = modes.size
    degree = rows - 1
    for i in range(k):
        s_i = modes[i]
        if s_i == 0:
            continue
        # slip speed x_i = s_i (vs G_i p - v0) on the dense output, and the bound of
        # |d^2 mu_i / d theta^2| = |mu'' x'^2 + mu' x''| on the step
        for r in range(rows):
            acc = 0.0
            for l in range(n):
                acc += g[i, l] * rc[r, 2 * l + 1]
            coef[r] = s_i * vs * acc
        coef[0] -= s_i * v0
        nested_to_power(coef, poly[i])
        lo, hi = bernstein_range(poly[i], degree, theta_limit)
        # x_i >= 0 up to theta_limit, the slip contacts' first event (located exactly);
        # the hull's lower end may lie below, towards the pole of law II's continuation
        lo = max(lo, 0.0)
        speed_rate = derivative_bound(poly, i, np.int64(1), theta_limit, coef)
        speed_curvature = derivative_bound(poly, i, np.int64(2), theta_limit, coef)
        m1, m2 = mu_slip_bounds(fcode, fp, lo, hi)
        mu_curvature[i] = m2 * speed_rate * speed_rate + m1 * speed_curvature
    theta_event = 2.0
    contact = np.int64(-1)  # not a literal -1: see dynamics.stuck_mask
    tol = event_tol / h
    drive_scale = (eta * h) ** 2
    for j in range(k):
        if modes[j] != 0:
            continue
        for r in range(rows):
            acc = 0.0
            for l in range(m):
                acc += r_lin[j, l] * rc[r, l]
            coef[r] = acc
        coef[0] += r_const[j]
        nested_to_power(coef, poly[j])
        curvature = derivative_bound(poly, j, np.int64(2), theta_limit, coef)
        curvature += abs(r_drive[j]) * drive_scale
        for i in range(k):
            if modes[i] != 0 and r_slip[j, i] != 0.0:
                curvature += abs(r_slip[j, i]) * mu_curvature[i]
        limit = min(theta_limit, theta_event)
        theta_j = stuck_release(
            poly, j, modes, r_drive[j], r_slip, fcode, fp, eta, t, h, bound[j], curvature,
            limit, tol,
        )  # fmt: skip
        if theta_j < theta_event:
            theta_event = theta_j
            contact = j
    return theta_event, contact
