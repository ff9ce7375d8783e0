"""Event location on the dense output (chaosmeas.sim.engine): the slip contacts' quartic.

A slip contact's event function s (G p - w_belt) is linear in the state, so on the
Dormand-Prince dense output it is a quartic in theta; the engine decides crossings and
grazing touches from it exactly. These tests compare that decision with brute force.
"""

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from chaosmeas.sim.dynamics import (
    contact_reactions,
    contact_slip_velocity,
    kernel_model,
    phase_operator,
    reaction_operator,
    rhs,
    stuck_mask,
)
from chaosmeas.sim.events import event_functions, new_scratch, quartic, slip_event, stuck_release
from chaosmeas.sim.models.friction import PAPER_LAW_II, LawI
from chaosmeas.sim.models.paper import model_b, violin_model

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


coefficient = st.floats(-10.0, 10.0, allow_nan=False)


@settings(max_examples=150, deadline=None)
@given(st.tuples(coefficient, coefficient, coefficient, coefficient, coefficient))
@example((6.081934143354838e-147, -7.9068347142932e-07, 0.0, 0.0, 1.0))  # dip < grid spacing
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


@pytest.mark.parametrize("excess", [1e-9, -1e-9])
def test_stuck_reaction_that_exceeds_the_bound_between_samples_is_released(excess):
    """Stuck block (violin model) whose reaction, along a step's dense output, rises to a
    peak of bound (1 + excess) between the samples at theta = 1/4 and 1/2 and falls back:
    every sample is inside the bound, yet by eq. (4) an excursion beyond it releases the
    block at the first crossing (excess > 0); a peak just inside stays stuck."""
    model = violin_model(1.3, 10.0, 1.0, LawI(0.4, 0.23))
    mdl = kernel_model(model)
    w, bound = model.belt_velocity, model.static_bound[0]
    modes = np.array([0])

    def reaction(x1):
        return contact_reactions(model, 0.0, [x1, w], modes)[0]

    slope = reaction(1.0) - reaction(0.0)  # the reaction is affine in x1
    x1_bound = (bound - reaction(0.0)) / slope
    x1_peak = x1_bound + excess * bound / slope
    # dense output x1(theta) = r0 + r2 (0.75 theta - theta^2): peak at theta = 0.375
    r2 = 1e-3 * np.sign(slope)
    rc = np.zeros((5, 2))
    rc[0] = [x1_peak - 0.140625 * r2, w]
    # CONTD5 rows with r3 = r4 = 0: y = r0 + theta r1 + theta (1 - theta) r2
    rc[1, 0] = -0.25 * r2
    rc[2, 0] = r2
    h, n_samples = 0.1, 4
    work = new_scratch(1, 1)
    f, z, lam = np.empty(1), np.empty(1), np.empty(1)
    samples = work.samples
    assert samples.shape == (n_samples + 1, 1)
    for s in range(n_samples + 1):
        theta = s / n_samples
        t1 = 1 - theta
        y = rc[0] + theta * (rc[1] + t1 * rc[2])
        event_functions(mdl, theta * h, y, modes, 1, f, z, lam, samples[s])
    assert np.all(samples > 0.0)  # the samples alone see no release
    theta = stuck_release(mdl, rc, 0.0, h, modes, 1, 0, 1e-13, work)
    if excess < 0:
        assert theta == 2.0
    else:
        # first root of r2 (0.75 theta - theta^2) = x1_bound - r0
        c = (x1_bound - rc[0, 0]) / r2
        expected = (0.75 - np.sqrt(0.75**2 - 4 * c)) / 2
        assert theta == pytest.approx(expected, abs=1e-9)
