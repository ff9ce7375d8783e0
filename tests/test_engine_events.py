"""Event location on the dense output (chaosmeas.sim.engine): the slip contacts' quartic
and the stuck contacts' reactions.

A slip contact's event function s (G p - w_belt) is linear in the state, so on the
Dormand-Prince dense output it is a quartic in theta; the engine decides crossings and
grazing touches from it exactly. A stuck contact's reaction is bounded along the step
(its second derivative) and its first crossing of the static bound located on that
bound. These tests compare both decisions with brute force.
"""

import dataclasses

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from oracles import stick_reactions

from chaosmeas.sim.dynamics import (
    contact_reactions,
    contact_slip_velocity,
    kernel_model,
    new_phase,
    phase_operator,
    reaction_operator,
    rhs,
    stuck_mask,
    update_phase,
)
from chaosmeas.sim.events import first_stuck_release, new_scratch, quartic, slip_event
from chaosmeas.sim.models.continuous import beam_c
from chaosmeas.sim.models.friction import PAPER_LAW_II
from chaosmeas.sim.models.paper import model_b

TOL_THETA = 1e-12


def _power_to_nested(a):
    """Dense-output coefficients q (nested CONTD5 form) of a0 + a1 t + ... + a4 t^4."""
    q4 = a[4]
    q3 = -a[3] - 2.0 * q4
    q2 = q3 + q4 - a[2]
    q1 = a[1] - q2
    return (a[0], q1, q2, q3, q4)


def _first_crossing(q, n=200_001):
    """First theta on a fine grid where the quartic goes from > 0 to <= 0 (2.0 if none)."""
    theta = np.linspace(0.0, 1.0, n)
    q0, q1, q2, q3, q4 = q
    # the nested form of _quartic, evaluated on the whole grid at once
    values = q0 + theta * (q1 + (1 - theta) * (q2 + theta * (q3 + (1 - theta) * q4)))
    hits = np.flatnonzero((values[:-1] > 0.0) & (values[1:] <= 0.0))
    return (theta[hits[0] + 1] if hits.size else 2.0), values


# no subnormal coefficients: the grid oracle's products of them underflow to 0 (q = (0, 0,
# 0, 0, 2.2e-309), a non-negative quartic theta^2 (1 - theta)^2 q4, read as crossing to 0
# before theta = 1 on the grid; hypothesis drew it once in .ci/run)
coefficient = st.floats(-10.0, 10.0, allow_nan=False, allow_subnormal=False)


@settings(max_examples=150, deadline=None)
@given(st.tuples(coefficient, coefficient, coefficient, coefficient, coefficient))
@example((6.081934143354838e-147, -7.9068347142932e-07, 0.0, 0.0, 1.0))  # dip < grid spacing
@example((0.0, 0.0, 0.0, 0.0, 1.2922466019705196e-274))  # squares below the smallest double
def test_first_crossing_agrees_with_brute_force(q):
    """The exact analysis finds the first sign change from > 0 to <= 0 that a grid of
    2e5 points finds (to the grid spacing), and none where the grid has none, also when
    two crossings fall inside one step."""
    theta, _above = slip_event(q, True, 0.0, TOL_THETA)
    reference, values = _first_crossing(q)
    spacing = 1.0 / 200_000
    if reference <= 1.0 and theta >= reference - 2 * spacing:
        assert theta == pytest.approx(reference, abs=2 * spacing)
    elif theta <= 1.0:
        # an earlier crossing than the grid's (or one where it has none) must be real: a
        # dip narrower than the grid spacing, e.g. q0 = 6e-147, q1 = -7.9e-7 crosses at
        # theta ~ 1e-140 and is positive again long before the first grid point
        # the grid can miss a dip narrower than its spacing; the analysis must not invent
        # one: there the function is within round-off of zero or below it
        assert quartic(q, theta) <= 1e-9 * max(1.0, np.abs(values).max())


@pytest.mark.parametrize("theta0", [0.013, 0.5, 0.987])
def test_grazing_touch_is_found_at_the_minimum(theta0):
    """g = c (theta - theta0)^2 + delta never crosses 0; a touch (0 < delta <= tol)
    is an event at the minimum, delta > tol is none (the sampled values at theta = k/4
    would all be positive in either case)."""
    c, tol = 0.4, 1e-10
    a2 = np.array([c * theta0**2, -2 * c * theta0, c, 0.0, 0.0])
    for delta, expect_event in ((0.5 * tol, True), (tol, True), (3 * tol, False)):
        a = a2.copy()
        a[0] += delta
        q = _power_to_nested(a)
        theta, _ = slip_event(q, True, tol, TOL_THETA)
        if expect_event:
            assert theta == pytest.approx(theta0, abs=1e-9)
        else:
            assert theta == 2.0


def test_touch_right_after_a_switch_does_not_fire():
    """A function that starts at 0 (the contact just switched at v_r = 0) and has not been
    above the touch tolerance since cannot touch again: no zero-length event loop."""
    tol = 1e-10
    # g = 1e-3 theta^2 - 1e-3 theta * 1e-9: dips to about -2.5e-22 right after 0
    q = _power_to_nested(np.array([0.0, -1e-12, 1e-3, 0.0, 0.0]))
    theta, above = slip_event(q, False, tol, TOL_THETA)
    assert theta == 2.0
    assert above  # the function rose above the tolerance later in the step
    # once armed, a later touch in another step counts
    q_touch = _power_to_nested(np.array([0.4 * 0.25 + 0.5 * tol, -0.4, 0.4, 0.0, 0.0]))
    assert slip_event(q_touch, True, tol, TOL_THETA)[0] == pytest.approx(0.5, abs=1e-9)


@pytest.mark.parametrize("slope", [0.0, 1e-15, -(2.0**-50), -1e-12])
def test_touch_at_the_start_of_a_step_is_found(slope):
    """A touch whose minimum falls within round-off of a step boundary: this step starts
    at 0 < g <= tol with the slope rounded to >= 0 (the step before ended with it rounded
    below 0), so neither step has the minimum inside. An armed contact touches at theta
    = 0 (main found no event: it looked for minima inside the step only); a slope below
    0 puts the minimum inside this step, found there, also when it is only 5e-31 deep
    (slope -2^-50), far below the ulp of g (6e-27); an unarmed contact (just switched)
    does not touch. The degree-7 counterpart is in tests/test_dop853.py."""
    tol = 1e-10
    q = _power_to_nested(np.array([0.5 * tol, slope, 0.4, 0.0, 0.0]))
    theta, _ = slip_event(q, True, tol, TOL_THETA)
    if slope >= 0.0:
        assert theta == 0.0
    else:
        assert 0.0 < theta <= 1e-11  # the minimum at 1.25e-12
    assert slip_event(q, False, tol, TOL_THETA)[0] == 2.0


@pytest.mark.parametrize("modes", [[-1, -1], [0, -1], [-1, 0], [0, 1], [1, 0], [0, 0]])
def test_phase_operators_reproduce_the_eliminated_reactions(modes):
    """The per-phase operators (assembled once per mode change) give the same
    accelerations p' = M^-1 (f_free + G^T lambda) and stuck reactions lambda as the
    reference evaluation that solves for lambda at every call (Lagrange multipliers)."""
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    mdl = kernel_model(model)
    n, k = model.n_dof, model.n_contacts
    modes = np.array(modes)
    mask = stuck_mask(modes)
    lin, drive, const, slip_dir = np.empty((n, 3 * n)), np.empty(n), np.empty(n), np.empty((k, n))
    phase_operator(mdl, modes, mask, lin, drive, const, slip_dir)
    r_lin, r_drive, r_const, r_slip = (
        np.empty((k, 2 * n)),
        np.empty(k),
        np.empty(k),
        np.empty((k, k)),
    )
    reaction_operator(mdl, modes, mask, r_lin, r_drive, r_const, r_slip)
    rng = np.random.default_rng(7)
    v_r = contact_slip_velocity
    for _ in range(10):
        y = rng.normal(size=2 * n)
        speed = modes * v_r(model, y)
        mu = np.where(modes != 0, _mu_branch(speed), 0.0)
        dy = np.empty(2 * n)
        rhs(mdl, 0.0, y, modes, mask, np.empty(n), np.empty(k), np.empty(k), dy)
        np.testing.assert_allclose(lin[:, : 2 * n] @ y + const + slip_dir.T @ mu, dy[1::2],
                                   rtol=0, atol=1e-12)  # fmt: skip
        reactions = contact_reactions(model, 0.0, y, modes)
        np.testing.assert_allclose(r_lin @ y + r_const + r_slip @ mu, reactions,
                                   rtol=0, atol=1e-12)  # fmt: skip
    assert np.all(drive == 0.0) and np.all(r_drive == 0.0)  # model B is autonomous


def _mu_branch(speed):
    law = PAPER_LAW_II
    return (law.mu0 - law.mu1) / (1.0 + law.lam * speed) + law.mu1 + law.alpha * speed**2


# ---- stuck contacts: the first release on the dense output ---------------------------------

RELEASE_TOL = 1e-13  # event tolerance (model time) of the release tests


def _dense_states(rc, theta):
    """States on the dense output at the thetas, shape (N, m): the nested form of any
    number of rows (CONTD5's 5, DOP853's 8), q0 + theta (q1 + (1 - theta) (q2 + ...))."""
    theta = np.asarray(theta, dtype=np.float64)[:, None]
    acc = np.broadcast_to(rc[-1], (theta.shape[0], rc.shape[1]))
    for r in range(rc.shape[0] - 2, -1, -1):
        acc = rc[r] + (theta if r % 2 == 0 else 1.0 - theta) * acc
    return acc


def _first_release(model, modes, j, rc, t, h, theta_limit=1.0):
    """theta of the engine's first release (2.0 if none) and the contact it names."""
    mdl = kernel_model(model)
    modes = np.asarray(modes, dtype=np.int64)
    phase = new_phase(model.n_dof, model.n_contacts)
    update_phase(mdl, phase, modes, stuck_mask(modes), True)
    work = new_scratch(model.n_dof, model.n_contacts, rc.shape[0])
    return first_stuck_release(mdl, phase, modes, rc, t, h, theta_limit, RELEASE_TOL, work)


def _gap_on_grid(model, modes, j, rc, t, h, theta):
    """Oracle event function mu0 F_N - |lambda_j| of the stuck contact along the step."""
    lam = stick_reactions(model, t + theta * h, _dense_states(rc, theta), modes)[:, j]
    return model.static_bound[j] - np.abs(lam)


def _forced_model_b():
    """Model B with both masses driven, u cos(eta t): the reaction has a forcing term."""
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    return dataclasses.replace(model, forcing=np.array([3.0, -2.0]), eta=2.3)


RELEASE_CASES = {
    # name: (model, modes, stuck contact); slipping contacts keep |v_r| >= 0.3 on the step
    "B, mass 2 stuck": (model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II),
                        (-1, 0), 1),
    "B, mass 1 stuck": (model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II),
                        (0, 1), 0),
    "B forced": (_forced_model_b(), (-1, 0), 1),
    "beam C": (beam_c(35.0, 0.014), (0,), 0),
}  # fmt: skip


def _release_problem(case, seed, excess, wiggle, h, rows=5):
    """Dense-output rows (``rows`` of them: 5 for DP5(4), 8 for DOP853) whose stuck
    reaction peaks at (1 + excess) times the static bound (on a grid) somewhere in the
    step, for a case of RELEASE_CASES."""
    model, modes, j = RELEASE_CASES[case]
    rng = np.random.default_rng(seed)
    m = model.n_state
    rc = np.zeros((rows, m))
    scale = np.abs(model.static_bound[j]) / max(np.abs(model.stiffness).max(), 1.0)
    rc[0] = rng.normal(size=m) * scale
    higher = np.array([[1.0]] + [[wiggle]] * (rows - 2))
    rc[1:] = rng.normal(size=(rows - 1, m)) * scale * higher
    w = model.belt_velocity
    for i, s in enumerate(modes):
        col = 2 * int(np.flatnonzero(model.contacts[i])[0]) + 1
        if s == 0:
            rc[0, col], rc[1:, col] = w, 0.0  # held at belt speed
        elif model.contacts[i, col // 2] == 1.0:
            # a unit contact row (model B): slip speed |v_r| in [0.3, 0.7] on the step
            rc[0, col] = w + s * 0.5
            rc[1:, col] = rng.uniform(-0.05, 0.05, size=rows - 1)
    # shift a position the reaction depends on, so that its peak meets the target
    theta = np.linspace(0.0, 1.0, 4001)
    lam = stick_reactions(model, 0.0 + theta * h, _dense_states(rc, theta), modes)[:, j]
    per_unit = []
    for c in range(0, m, 2):
        shifted = rc.copy()
        shifted[0, c] += 1.0
        moved = stick_reactions(model, theta[:1] * h, _dense_states(shifted, theta[:1]), modes)
        per_unit.append(moved[0, j] - lam[0])
    c = int(np.argmax(np.abs(per_unit)))
    side = 1.0 if rng.random() < 0.5 else -1.0
    peak = lam.max() if side > 0 else lam.min()
    rc[0, 2 * c] += (side * model.static_bound[j] * (1.0 + excess) - peak) / per_unit[c]
    return model, modes, j, rc


GRID = 50_001  # brute-force grid of the release tests


@settings(max_examples=90, deadline=None)
@given(
    st.sampled_from(sorted(RELEASE_CASES)),
    st.integers(0, 2**32 - 1),
    st.floats(-0.02, 0.02),
    st.floats(0.0, 3.0),
    st.floats(0.01, 0.3),
    st.floats(0.0, 100.0),
    st.sampled_from([5, 8]),
)
@example("B, mass 1 stuck", 0, 0.0, 0.0, 0.25, 0.0, 5)  # touches the bound at theta = 1
@example("B, mass 1 stuck", 0, 0.0, 0.0, 0.25, 0.0, 8)
def test_first_release_agrees_with_brute_force(case, seed, excess, wiggle, h, t, rows):
    """The first theta at which a stuck contact's |lambda| reaches mu0 F_N on the step
    (the engine's bound and Illinois root) is the first crossing that a grid of 5e4 points
    finds on the oracle reaction (to the grid spacing), on DP5(4)'s dense output (5 rows)
    and DOP853's (8). Nothing the grid sees beyond round-off (1e-9 mu0 F_N) is missed,
    and a release the grid does not see is real (an excursion narrower than its
    spacing)."""
    model, modes, j, rc = _release_problem(case, seed, excess, wiggle, h, rows)
    bound = model.static_bound[j]
    theta_grid = np.linspace(0.0, 1.0, GRID)
    spacing = 1.0 / (GRID - 1)
    gap = _gap_on_grid(model, modes, j, rc, t, h, theta_grid)
    assume(gap[0] > 1e-6 * bound)
    crossings = np.flatnonzero((gap[:-1] > 0.0) & (gap[1:] <= 0.0))
    first = theta_grid[crossings[0] + 1] if crossings.size else 2.0
    deep = np.flatnonzero(gap <= -1e-9 * bound)
    theta, contact = _first_release(model, modes, j, rc, t, h)
    if deep.size:
        assert contact == j and theta <= theta_grid[deep[0]] + spacing
    if theta > 1.0:
        assert contact == -1
        return
    assert contact == j
    # a release is real: on or beyond the bound there
    assert _gap_on_grid(model, modes, j, rc, t, h, np.array([theta]))[0] <= 1e-9 * bound
    if theta > first + 2 * spacing:
        # only a touch within round-off of the bound was passed over
        assert gap[theta_grid < theta - spacing].min() >= -1e-9 * bound
    elif first <= 1.0 and theta >= first - 2 * spacing:
        assert theta == pytest.approx(first, abs=2 * spacing)


def _dip_rows(model, modes, j, g_of_theta):
    """Dense-output rows along which contact j's reaction is mu0 F_N - g(theta) for the
    quartic g (power coefficients): for beam C the reaction is linear in the state, so g
    is put on the modal position the reaction depends on most (the rest at rest)."""
    m = model.n_state
    rc = np.zeros((5, m))
    base = stick_reactions(model, 0.0, rc[0], modes)[0, j]
    per_unit = []
    for c in range(0, m, 2):
        y = rc[0].copy()
        y[c] += 1.0
        per_unit.append(stick_reactions(model, 0.0, y, modes)[0, j] - base)
    c = int(np.argmax(np.abs(per_unit)))
    # target reaction (power form) -> nested CONTD5 rows of the one coordinate
    power = np.asarray(g_of_theta, dtype=np.float64)
    target = -power.copy()
    target[0] += model.static_bound[j] - base
    rc[:, 2 * c] = _power_to_nested(target / per_unit[c])
    return rc


@pytest.mark.parametrize("depth", [1e-3, 1e-7, -1e-7])
def test_release_in_a_dip_that_the_samples_step_over(depth):
    """Beam C stuck at its contact; along the step g = mu0 F_N - |lambda| is the cubic
    mu0 F_N ((theta - 0.05)^2 (theta + 1) - depth): lowest at theta = 0.05, depth below
    the bound there, and positive at every sample theta = k/4, the one at 1/4 above the
    one at 0 (so no parabola through three samples looks into [0, 1/4]; the sampled check
    of main missed it). A dip beyond the bound (depth > 0) is released at its first root,
    located to the event tolerance; a dip that stays inside (depth < 0) is no release."""
    model, modes, j = RELEASE_CASES["beam C"]
    bound = model.static_bound[j]
    poly = np.polynomial.Polynomial([0.05**2, -0.1, 1.0]) * np.polynomial.Polynomial([1.0, 1.0])
    g_power = bound * poly.coef
    g_power[0] -= bound * depth
    g_power = np.concatenate([g_power, [0.0]])
    rc = _dip_rows(model, modes, j, g_power)
    samples = _gap_on_grid(model, modes, j, rc, 0.0, 0.1, np.linspace(0.0, 1.0, 5))
    assert np.all(samples > 0.0) and samples[1] > samples[0]
    theta, contact = _first_release(model, modes, j, rc, 0.0, 0.1)
    if depth < 0:
        assert (theta, contact) == (2.0, -1)
        return
    # first root of a (theta - 0.05)^2 (theta + 1) = depth, left of 0.05
    roots = np.polynomial.Polynomial(g_power / bound).roots()
    real = np.sort(roots[np.abs(roots.imag) < 1e-9].real)
    expected = real[(real > 0.0) & (real < 0.05)][0]
    assert contact == j
    assert theta == pytest.approx(expected, abs=1e-11)
