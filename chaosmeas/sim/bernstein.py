"""Slip events on a dense output of any degree, through its Bernstein form (DOP853).

A slipping contact's event function s (G p - w_belt) is linear in the state, so on a step's
dense output in the nested form of :func:`chaosmeas.sim.integrator.dense_value` it is a
polynomial P(theta) of the same degree: 4 for DP5(4) (handled in closed form by
:func:`chaosmeas.sim.events.slip_event`), 7 for DOP853's interpolant. This module decides
the events of any degree, with the semantics of the quartic's:

* the Bernstein coefficients of P on [0, 1] bound it from below (convex hull property,
  Farouki & Rajan 1987); they are built straight from the nested rows, since multiplying a
  degree-d Bernstein polynomial by theta or (1 - theta) and adding a constant stays in
  Bernstein form of degree d + 1. When every coefficient exceeds the touch tolerance the
  step is free of the event (most steps: nothing else is evaluated);
* otherwise the critical points of P in (0, 1) are found by the derivative cascade (the
  roots of P^(k) are isolated between those of P^(k+1), on whose intervals P^(k) is
  monotone: bisection), so P is split into monotone pieces, which decide rigorously a
  crossing from > 0 to <= 0 (refined by the Illinois method of
  :mod:`chaosmeas.sim.events`) and a grazing touch (an interior minimum in (0, touch_tol]
  reached from above touch_tol since the contact's last switch).

The engine takes this path for DOP853 and DP5(4)'s quartic for DP5(4)
(:func:`chaosmeas.sim.engine.integrate`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from chaosmeas.sim.compiled import COMPILED_ONLY
from chaosmeas.sim.events import illinois_trial, illinois_update


@njit(cache=True, error_model="numpy")
def poly_scratch(rows):
    """Scratch of :func:`first_slip_event_poly` for a dense output of ``rows`` rows:
    derivative table (rows x rows), nested and Bernstein coefficients, roots per level."""
    return np.zeros((2 * rows + 2, rows))


@njit(cache=True, error_model="numpy", inline="always")
def nested_to_bernstein(work, q_row, out_row, rows):
    """work[out_row, :rows] <- the Bernstein coefficients on [0, 1] of the nested form in
    work[q_row] (q0 + theta (q1 + (1 - theta) (q2 + theta (...)))), degree rows - 1.
    Rows of one 2-d array, not row views: this runs at every step."""
    work[out_row, 0] = work[q_row, rows - 1]
    d = 0
    for r in range(rows - 2, -1, -1):
        # multiply the degree-d polynomial by theta (r even) or 1 - theta (r odd)
        inv = 1.0 / (d + 1)
        if r % 2 == 0:
            work[out_row, d + 1] = work[out_row, d]
            for i in range(d, 0, -1):
                work[out_row, i] = i * inv * work[out_row, i - 1]
            work[out_row, 0] = 0.0
        else:
            work[out_row, d + 1] = 0.0
            for i in range(d + 1):
                work[out_row, i] = (d + 1 - i) * inv * work[out_row, i]
        d += 1
        for i in range(d + 1):
            work[out_row, i] += work[q_row, r]
    # the end coefficients are the values at 0 and 1: take them exactly
    work[out_row, 0] = work[q_row, 0]
    work[out_row, rows - 1] = work[q_row, 0] + work[q_row, 1]


@njit(**COMPILED_ONLY)
def nested(q, rows, theta):
    """The nested form q0 + theta (q1 + (1 - theta) (q2 + ...)) at theta (as
    :func:`chaosmeas.sim.integrator.dense_value`, for one row of coefficients)."""
    t1 = 1.0 - theta
    acc = q[rows - 1]
    for r in range(rows - 2, -1, -1):
        acc = q[r] + (theta if r % 2 == 0 else t1) * acc
    return acc


@njit(cache=True, error_model="numpy")
def nested_to_monomial(q, rows, out):
    """out[:rows] <- the power-form coefficients a_j of the nested form ``q`` (Horner from
    the innermost row with polynomial products by theta or 1 - theta)."""
    out[0] = q[rows - 1]
    for i in range(1, rows):
        out[i] = 0.0
    d = 0
    for r in range(rows - 2, -1, -1):
        if r % 2 == 0:
            for i in range(d + 1, 0, -1):
                out[i] = out[i - 1]
            out[0] = 0.0
        else:
            out[d + 1] = 0.0
            for i in range(d + 1, 0, -1):
                out[i] -= out[i - 1]
        d += 1
        out[0] += q[r]


@njit(**COMPILED_ONLY)
def horner(a, degree, theta):
    """sum_j a[j] theta^j for j = 0..degree."""
    acc = a[degree]
    for j in range(degree - 1, -1, -1):
        acc = acc * theta + a[j]
    return acc


@njit(**COMPILED_ONLY)
def _monotone_root(a, degree, lo, hi, f_lo, tol):
    """Root of the polynomial a (monotone on [lo, hi], of opposite signs at the ends) by
    bisection to ``tol`` (or until the bracket stops shrinking)."""
    for _ in range(200):
        if hi - lo <= tol:
            break
        mid = 0.5 * (lo + hi)
        if not (lo < mid < hi):
            break
        f_mid = horner(a, degree, mid)
        if (f_mid < 0.0) == (f_lo < 0.0) and f_mid != 0.0:
            lo, f_lo = mid, f_mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@njit(**COMPILED_ONLY)
def critical_points(work, n, tol):
    """Critical points of the degree-n polynomial in work[0, :n + 1] (power form) in
    (0, 1), ascending, by the derivative cascade: returns their count; they are in
    work[n + 3 + 1, :count] (the roots of P^(k) in row n + 3 + k). Rows 1..n-1 receive the
    derivatives' coefficients, row n a flag per critical point: 1.0 where P' changes from
    < 0 to > 0 (a minimum), else 0.0.

    The kind of a critical point is read from the signs of P' that isolate it, not from
    values of P: next to a touch within round-off of a step's start the dip below P(0) is
    far below P's round-off (3e-31 against an ulp of 1.3e-26 at P = 6.5e-11, the case of
    tests/test_hard_cases_sim.py), so P at the minimum equals P(0) to the last bit."""
    rows = n + 1
    for k in range(1, n):
        for j in range(n - k + 1):
            work[k, j] = work[k - 1, j + 1] * (j + 1)
    root_row = rows + 2
    # P^(n-1) is linear: its root, if inside
    count = 0
    for level in range(n - 1, 0, -1):
        deg = n - level
        row = root_row + level
        if deg == 1:
            b0, b1 = work[level, 0], work[level, 1]
            count = 0
            if b1 != 0.0:
                r = -b0 / b1
                if 0.0 < r < 1.0:
                    work[row, 0] = r
                    work[n, 0] = 1.0 if b1 > 0.0 else 0.0
                    count = 1
            continue
        prev = root_row + level + 1
        n_prev = count
        count = 0
        lo = 0.0
        f_lo = horner(work[level], deg, lo)
        for i in range(n_prev + 1):
            hi = work[prev, i] if i < n_prev else 1.0
            f_hi = horner(work[level], deg, hi)
            if (f_lo < 0.0 and f_hi > 0.0) or (f_lo > 0.0 and f_hi < 0.0):
                work[row, count] = _monotone_root(work[level], deg, lo, hi, f_lo, tol)
                work[n, count] = 1.0 if f_lo < 0.0 else 0.0
                count += 1
            elif f_hi == 0.0 and 0.0 < hi < 1.0 and f_lo != 0.0:
                # an exact zero at a root of the next derivative: a change from < 0 to
                # > 0 (at level 1, a minimum of P) if negative before it and positive on
                # the next interval
                work[row, count] = hi
                after = work[prev, i + 1] if i + 1 < n_prev else 1.0
                rising = horner(work[level], deg, after) > 0.0
                work[n, count] = 1.0 if f_lo < 0.0 and rising else 0.0
                count += 1
            lo, f_lo = hi, f_hi
    if n == 1:
        return 0
    return count


@njit(**COMPILED_ONLY)
def _poly_root(q, rows, lo, hi, g_lo, g_hi, tol):
    """Crossing of the nested form q in [lo, hi] (q(lo) = g_lo > 0 >= g_hi = q(hi))."""
    side = np.int64(0)  # not a literal 0: one compiled illinois_update (stuck_mask)
    for it in range(200):
        if hi - lo <= tol:
            break
        c = illinois_trial(lo, hi, g_lo, g_hi, it)
        lo, hi, g_lo, g_hi, side = illinois_update(lo, hi, g_lo, g_hi, side, c, nested(q, rows, c))
    return hi


@njit(**COMPILED_ONLY)
def poly_slip_event(work, rows, lowest, armed, touch_tol, event_tol_theta):
    """First event of a slip contact within a step: (theta, came_from_above), theta = 2.0
    for none; the event function's nested rows are in work[rows] and its smallest
    Bernstein coefficient is ``lowest`` (the semantics of
    :func:`chaosmeas.sim.events.slip_event`, for any degree rows - 1)."""
    n = rows - 1
    q = work[rows]
    a = work[0]
    nested_to_monomial(q, rows, a)
    # the values are taken from the nested form (exact at the ends, as the quartic's):
    # the power form serves the critical points only
    p0 = q[0]
    p1 = q[0] + q[1]
    above = armed or p0 > touch_tol
    if lowest > 0.0 and not above:
        return 2.0, p1 > touch_tol
    if above and 0.0 < p0 <= touch_tol and a[1] >= 0.0:
        # a touch whose minimum lies within round-off of the step's start (as in
        # events.slip_event): the step before ended still falling, this one starts rising
        return 0.0, above
    count = critical_points(work, n, 1e-3 * event_tol_theta)
    crit = work[rows + 3]
    lo = 0.0
    g_lo = p0
    for i in range(count + 1):
        hi = crit[i] if i < count else 1.0
        if hi <= lo:
            continue
        g_hi = nested(q, rows, hi) if i < count else p1
        if g_lo > 0.0 and g_hi <= 0.0:
            return _poly_root(q, rows, lo, hi, g_lo, g_hi, event_tol_theta), above
        # a minimum by the slope's signs (critical_points), not by g_hi < g_lo: see there
        is_minimum = i < count and work[n, i] == 1.0
        if is_minimum and above and 0.0 < g_hi <= touch_tol:
            return hi, above
        if g_hi > touch_tol:
            above = True
        lo, g_lo = hi, g_hi
    return 2.0, above


@njit(cache=True, error_model="numpy", inline="always")
def clear_of_touch(work, rows, touch_tol):
    """True if the nested form q in work[rows] stays above ``touch_tol`` on [0, 1], by a
    bound cheaper than the Bernstein coefficients (it decides most steps):

        q(theta) = q0 + theta q1 + theta (1 - theta) Q(theta),
        Q(theta) = q2 + theta (q3 + (1 - theta) (q4 + ...)),

    where q0 + theta q1 >= min(q0, q0 + q1) (the values at the ends), theta (1 - theta)
    <= 1/4 and, every factor theta and 1 - theta being in [0, 1], |Q| <= sum_r>=2 |q_r|.
    A margin of 16 units of round-off of the sums keeps the test one-sided."""
    tail = 0.0
    for r in range(2, rows):
        tail += abs(work[rows, r])
    q0 = work[rows, 0]
    q1 = work[rows, 1]
    lowest = min(q0, q0 + q1) - 0.25 * tail
    margin = 16.0 * 2.220446049250313e-16 * (abs(q0) + abs(q1) + tail)
    return lowest - margin > touch_tol


@njit(cache=True, error_model="numpy", inline="always")
def first_slip_event_poly(
    g, w_belt, rc, modes, armed, armed_next, touch_tol, event_tol_theta, work
):
    """Earliest event of the slipping contacts (rows g of G, belt speed w_belt) within a
    step with dense-output rows rc of any number: (theta, contact), (2.0, -1) if none;
    armed_next as in :func:`chaosmeas.sim.events.first_slip_event`. ``work``:
    :func:`poly_scratch`."""
    n_dof = g.shape[1]
    rows = rc.shape[0]
    theta_event = 2.0
    contact = np.int64(-1)  # not a literal -1: see dynamics.stuck_mask
    for j in range(modes.size):
        sj = modes[j]
        if sj == 0:
            continue
        for r in range(rows):
            acc = 0.0
            for l in range(n_dof):
                acc += g[j, l] * rc[r, 2 * l + 1]
            work[rows, r] = sj * acc
        work[rows, 0] -= sj * w_belt
        if clear_of_touch(work, rows, touch_tol):
            armed_next[j] = 1
            continue
        nested_to_bernstein(work, rows, rows + 1, rows)
        lowest = work[rows + 1, 0]
        for i in range(1, rows):
            lowest = min(lowest, work[rows + 1, i])
        if lowest > touch_tol:
            # most steps: the convex hull bound proves the step free of this event
            armed_next[j] = 1
            continue
        theta_j, above = poly_slip_event(
            work, rows, lowest, armed[j] == 1, touch_tol, event_tol_theta
        )
        armed_next[j] = 1 if above else 0
        if theta_j < theta_event:
            theta_event = theta_j
            contact = j
    return theta_event, contact
