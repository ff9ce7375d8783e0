"""Hard numerical cases of the event-driven simulator (issue 7), each against the physics.

References are closed forms of the stick phases (the reaction friction is linear in time
when every degree of freedom moves with the belt) and an independent scipy DOP853
integration of single slip phases at rtol 1e-13. Friction inside a slip phase of
direction s is evaluated on that branch's analytic continuation, as the engine does, so
that both solvers see the same smooth vector field up to the event.
"""

import dataclasses
import math
import time

import numpy as np
import pytest
from oracles import phase_rhs, stick_reactions
from scipy.integrate import solve_ivp
from scipy.optimize import brentq, minimize_scalar

from chaosmeas.errors import InputError, SimulationError
from chaosmeas.sim import breakaway_map as bm
from chaosmeas.sim.engine import (
    IntegratorOptions,
    contact_reactions,
    contact_slip_velocity,
    simulate,
)
from chaosmeas.sim.integrator import METHODS
from chaosmeas.sim.models.friction import FIG3D_LAW_II, PAPER_LAW_II, LawI, LawII
from chaosmeas.sim.models.paper import model_a, model_b, violin_model
from chaosmeas.sim.scene import loads_scene

# the order of each method's steps: h ~ rtol^(1/order) away from the events
ORDER = {"DP54": 5, "DOP853": 8}


@pytest.fixture(params=sorted(METHODS))
def simulate_case(request):
    """:func:`simulate` with the case's Runge-Kutta method (``simulate_case.method``):
    every hard case runs with both methods of the engine, whichever is the default."""
    method = request.param

    def run(model, y0, t_end, options=None, **kwargs):
        options = dataclasses.replace(options or IntegratorOptions(), method=method)
        return simulate(model, y0, t_end, options=options, **kwargs)

    run.method = method
    return run


def _mu_branch(law, speed):
    """mu on a slip branch as a function of s * v_r (law I or II of figure 3)."""
    if isinstance(law, LawI):
        return law.mu
    return (law.mu0 - law.mu1) / (1.0 + law.lam * speed) + law.mu1 + law.alpha * speed**2


def _reference_slip(model, t0, y0, mode, t_max=200.0):
    """End of one slip phase of a single-mass model (violin / model A) by scipy DOP853:
    the first time after t0 at which v_r returns to 0, and the state there."""
    load = float(model.normal_load[0])
    f_off = float(model.friction_offset_force[0])
    zeta2 = float(model.damping[0, 0])
    u0 = float(model.forcing[0]) if model.forced else 0.0
    eta = float(model.eta) if model.forced else 0.0
    w = model.belt_velocity

    def rhs(t, y):
        v_r = model.velocity_scale * y[1] - model.v0
        friction = -mode * _mu_branch(model.friction, mode * v_r) * load
        return [y[1], -y[0] - zeta2 * y[1] + friction - f_off + u0 * math.cos(eta * t)]

    def back_at_belt_speed(t, y):
        return mode * (y[1] - w)

    back_at_belt_speed.terminal = True
    back_at_belt_speed.direction = -1
    sol = solve_ivp(
        rhs, (t0, t0 + t_max), y0, method="DOP853", rtol=1e-13, atol=1e-15,
        events=back_at_belt_speed, first_step=1e-6,
    )  # fmt: skip
    assert sol.t_events[0].size == 1, "reference slip did not end"
    return sol.t_events[0][0], sol.y_events[0][0]


def _check_slip_phases_against_reference(model, run, mode, t_tol, y_tol):
    """Every slip phase of direction ``mode`` that starts at a breakaway ends (v_r = 0)
    within ``t_tol`` of the reference time and ``y_tol`` of the reference state."""
    ev = run.events
    checked = 0
    for i in range(len(ev) - 1):
        if not (ev.mode_from[i] == 0 and ev.mode_to[i] == mode):
            continue
        t_ref, y_ref = _reference_slip(model, ev.t[i], ev.y[i].copy(), mode)
        np.testing.assert_allclose(ev.y[i + 1], y_ref, rtol=0, atol=y_tol)
        assert abs(ev.t[i + 1] - t_ref) <= t_tol
        checked += 1
    return checked


# ---- steep law of figure 3d ---------------------------------------------------------------
def test_steep_law_transitions_are_located_to_tolerance_with_bounded_steps(simulate_case):
    """Violin model, law II with lambda = 99.4 s/m, alpha = 0.7 (fig. 3d): mu drops by 0.3
    within |v_r| ~ 0.01 m/s of the stick. Slip ends agree with the reference, stick ends
    with the closed form x1 = mu0 F_N/c - F_off; the number of steps grows like
    rtol^(-1/5) with DP5(4) and rtol^(-1/8) with DOP853 (no collapse at the steep kink)
    and the event sequence does not depend on the tolerance."""
    model = violin_model(0.1, 10.0, 1.0, FIG3D_LAW_II)
    run = simulate_case(model, [0.0, 0.01], 300.0)
    # the time error of a slip phase (~11 time units) is a phase error along the orbit
    # that falls with rtol (measured 4.7e-9 at the default 1e-10, 7e-11 at 1e-12); the
    # state at the transition is accurate to ~rtol
    assert _check_slip_phases_against_reference(model, run, -1, 1e-8, 1e-10) >= 5
    tight = simulate_case(model, [0.0, 0.01], 100.0, options=IntegratorOptions(1e-12, 1e-14))
    assert _check_slip_phases_against_reference(model, tight, -1, 2e-10, 1e-12) >= 2
    ev = run.events
    breakaway = ev.mode_from == 0
    x1_break = model.static_bound[0] - model.friction_offset_force[0]
    np.testing.assert_allclose(ev.y[breakaway, 0], x1_break, rtol=0, atol=1e-12)
    # a stick from (x1_s, w) lasts (x1_break - x1_s) / w in closed form
    sticks = np.flatnonzero(ev.mode_to[:-1] == 0)
    expected = ev.t[sticks] + (x1_break - ev.y[sticks, 0]) / model.belt_velocity
    np.testing.assert_allclose(ev.t[sticks + 1], expected, rtol=0, atol=1e-9)

    counts = {}
    for rtol in (1e-7, 1e-11):
        r = simulate_case(model, [0.0, 0.01], 300.0, options=IntegratorOptions(rtol, rtol * 1e-2))
        counts[rtol] = (r.n_steps, r.n_rejected, len(r.events))
        assert r.n_rejected < 0.2 * r.n_steps
    assert counts[1e-7][2] == counts[1e-11][2] == len(ev)
    # measured 5.2 (DP5(4)) and 3.2 (DOP853) for 10^(4/5) = 6.3 and 10^(4/8) = 3.2
    expected = 10 ** (4 / ORDER[simulate_case.method])
    ratio = counts[1e-11][0] / counts[1e-7][0]
    assert expected / 2 < ratio < min(10 ** (4 / 4), 2 * expected)


# ---- starts exactly on a switching surface -------------------------------------------------
def _law_i_violin():
    return violin_model(1.3, 10.0, 1.0, LawI(0.4, 0.23))


def test_stuck_start_on_the_lower_static_bound_stays_stuck_until_the_upper_one(simulate_case):
    """x2 = w and reaction x1 + x_s = -mu0 F_N/c exactly: the reaction grows (x1' = w), so
    the block stays stuck and breaks away at +bound after exactly 2 mu0 F_N/c / w."""
    model = _law_i_violin()
    bound, x_s, w = model.static_bound[0], model.friction_offset_force[0], model.belt_velocity
    run = simulate_case(model, [-bound - x_s, w], 8.0)
    assert run.initial_modes.tolist() == [0]
    assert run.events.t[0] == pytest.approx(2 * bound / w, abs=1e-12)
    assert run.events.mode_to[0] == -1


def test_stuck_start_on_the_upper_static_bound_breaks_away_at_once_behind_the_belt(simulate_case):
    model = _law_i_violin()
    bound, x_s, w = model.static_bound[0], model.friction_offset_force[0], model.belt_velocity
    run = simulate_case(model, [bound - x_s, w], 3.0, sample_rate=100.0)
    assert run.events.t[0] == 0.0 and run.events.mode_to[0] == -1
    assert np.all(run.y[1:, 1] < w)


@pytest.mark.parametrize("beyond", [0.0, 5e-13])
@pytest.mark.parametrize("side", [+1, -1])
def test_partly_stuck_contact_on_its_static_bound_obeys_eq4(side, beyond, simulate_case):
    """Model B, mass 1 slipping, mass 2 at belt speed with reaction +-mu0 F_N2 exactly or
    5e-13 beyond it (inside the release slack, so the start keeps it stuck): the reaction
    never exceeds the bound while mass 2 is recorded as stuck (at +bound the reaction
    moves outwards and mass 2 must be released at once; main released it only from
    exactly on the bound, and from 5e-13 beyond held it until the reaction stood 9e-4
    beyond the bound, t = 0.26)."""
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    bound = model.static_bound[1]
    y = np.array([0.0, 0.5, 0.0, 1.0])
    lam0 = contact_reactions(model, 0.0, y, [-1, 0])[1]
    shifted = y + np.array([0.0, 0.0, 1.0, 0.0])
    per_x3 = contact_reactions(model, 0.0, shifted, [-1, 0])[1] - lam0
    y[2] = (side * bound * (1.0 + beyond) - lam0) / per_x3
    lam_start = abs(contact_reactions(model, 0.0, y, [-1, 0])[1])
    assert lam_start == pytest.approx(bound * (1.0 + beyond), rel=1e-15)
    run = simulate_case(model, y, 2.0, sample_rate=200.0)
    stuck = run.y[:, 3] == model.belt_velocity
    mode_1 = np.where(run.y[:, 1] == model.belt_velocity, 0, -1)
    for t, state, m1 in zip(run.t[stuck], run.y[stuck], mode_1[stuck]):
        assert abs(contact_reactions(model, t, state, [m1, 0])[1]) <= bound * (1 + 1e-9)
    if side == +1:
        assert run.events.contact[0] == 1 and run.events.t[0] < 1e-9
        assert run.events.mode_to[0] == -1


# ---- grazing --------------------------------------------------------------------------------
def test_stick_phase_of_vanishing_length_gives_the_harmonic_circle(simulate_case):
    """Law I with mu = mu0 (Delta = 0): the slip circle of radius w touches the stick line
    at x1 = 0, where the reaction equals the bound, so every stick has length zero and the
    motion is the circle x1 = w sin tau, x2 = w cos tau (figure 5, Delta -> 0 exactly)."""
    model = violin_model(1.3, 10.0, 1.0, LawI(0.4, 0.4))
    w = model.belt_velocity
    run = simulate_case(model, [0.0, w], 20 * 2 * np.pi, sample_rate=50.0)
    assert run.y[:, 1].max() <= w
    np.testing.assert_allclose(np.hypot(run.y[:, 0], run.y[:, 1]), w, rtol=0, atol=1e-8)
    np.testing.assert_allclose(run.y[:, 0], w * np.sin(run.t), rtol=0, atol=1e-7)
    assert len(run.events) <= 1 + 2 * 20


def test_slip_that_just_misses_belt_speed_stays_on_its_circle(simulate_case):
    """Law I, slip circle of radius w (1 - 1e-6) about the sliding equilibrium: v_r stays
    below 0, nothing switches and the circle (energy) is kept."""
    model = _law_i_violin()
    w = model.belt_velocity
    radius = w * (1 - 1e-6)
    run = simulate_case(model, [radius, 0.0], 30.0, sample_rate=100.0)
    assert len(run.events) == 0
    np.testing.assert_allclose(np.hypot(run.y[:, 0], run.y[:, 1]), radius, rtol=0, atol=1e-9)


@pytest.mark.parametrize("overshoot", [0.0, 1e-9])
def test_slip_that_touches_belt_speed_sticks(overshoot, simulate_case):
    """Circle of radius w (1 + overshoot): the block reaches v_r = 0 at x1 ~ 0 where the
    reaction x_s = mu F_N/c lies inside the static bound, so by eq. (4) it sticks there,
    at tau = 3 pi / 2, and breaks away at x1 = Delta."""
    model = _law_i_violin()
    w = model.belt_velocity
    run = simulate_case(model, [w * (1 + overshoot), 0.0], 12.0)
    assert len(run.events) >= 2
    assert run.events.mode_to[0] == 0
    assert run.events.t[0] == pytest.approx(1.5 * np.pi, abs=1e-3)


def _start_on_circle(model, radius, phase):
    """Law I violin state on the slip circle of ``radius`` at ``phase``: x1 = r cos(phase),
    x2 = -r sin(phase) (the slip motion x1'' = -x1 rotates it, v_r = 0 at phase 3 pi/2)."""
    return np.array([radius * math.cos(phase), -radius * math.sin(phase)])


def test_touch_within_round_off_of_a_step_boundary_sticks(simulate_case):
    """Steps fixed at h = 2^-10 (h_max below the first step, error far below rtol), so the
    step ends are exactly t_i = i h. The start phase on a slip circle that touches belt
    speed (radius w (1 - 5e-11): |v_r| dips to 6.5e-11 < the touch tolerance 1.3e-10) is
    bisected until the numerical touch falls within round-off of t_N = 4825 h: at the
    bracket's ends the slope of v_r at t_N is -3e-16 and +2e-17. Every start of the final
    bracket and its neighbours within 6 ulps must stick at t_N; main's engine stuck on
    the one side and missed the touch altogether on the other (the step before saw v_r
    still rising at its end, the next one falling from its start: no minimum inside
    either), slipping on past belt speed. A start half a step away (touch mid-step) is
    the control. With DOP853 the bracket's lower side (and 6 ulps below it) slipped on
    too: there the step from t_N starts at |v_r| = 6.5e-11 still falling (d|v_r|/dtheta
    = -8.7e-19), so the minimum lies inside it (theta = 7e-13), but only 3e-31 deep,
    below the ulp of |v_r| (1.3e-26): |v_r| there equals its value at t_N, and the
    minimum was told by values (bernstein.critical_points now tells it by the slope's
    signs, as events.slip_event does)."""
    model = _law_i_violin()
    w = model.belt_velocity
    h = 2.0**-10
    options = IntegratorOptions(h_max=h)
    t_n = 4825 * h
    radius = w * (1 - 5e-11)

    def past_the_touch(phase):
        """Whether the touch of the start at ``phase`` lies before t_n."""
        run = simulate_case(model, _start_on_circle(model, radius, phase), t_n, options=options)
        return len(run.events) > 0 or run.final_y[0] > 0.0

    a, b = 1.5 * math.pi - t_n - 1e-9, 1.5 * math.pi - t_n + 1e-9
    assert not past_the_touch(a) and past_the_touch(b)
    while np.nextafter(a, b) < b:
        c = 0.5 * (a + b)
        a, b = (a, c) if past_the_touch(c) else (c, b)
    for phase in [a + k * np.spacing(a) for k in range(-6, 7)]:
        run = simulate_case(
            model, _start_on_circle(model, radius, phase), t_n + 1.0, options=options
        )
        assert len(run.events) >= 1 and run.events.mode_to[0] == 0
        assert abs(run.events.t[0] - t_n) <= 1e-9
    control = simulate_case(model, _start_on_circle(model, radius, a + h / 2), t_n + 1.0,
                       options=options)  # fmt: skip
    assert control.events.mode_to[0] == 0 and abs(control.events.t[0] - (t_n - h / 2)) <= 1e-9


# ---- partly stuck: the reaction grazing the static bound -----------------------------------
def _grazing_model_b(excess):
    """Model B (figure 11 side, D = 0.1) from mass 1 at rest and mass 2 stuck on the belt,
    with F_N2/c2 chosen so that mass 2's reaction peaks at (1 + excess) mu0 F_N2 while mass
    1 slips (at t = 1.878). While mass 2 is stuck its reaction is A(t) + mu(v0) F_N2, A
    independent of F_N2 (the friction offset of the shifted coordinates, eq. 11), so
    F_N2 = max A / ((1 + excess) mu0 - mu(v0)). Returns the model, the start, the
    reference phase (scipy DOP853, rtol 1e-13, oracle vector field) and the peak time."""
    y0 = np.array([0.0, 0.0, 0.0, 1.0])
    modes = [-1, 0]
    unloaded = model_b(1.0, 20.0, 0.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)

    def mass1_at_belt_speed(t, y):
        return y[1] - unloaded.belt_velocity

    mass1_at_belt_speed.terminal = True
    sol = solve_ivp(
        lambda t, y: phase_rhs(unloaded, t, y, modes), (0.0, 10.0), y0, method="DOP853",
        rtol=1e-13, atol=1e-15, dense_output=True, events=mass1_at_belt_speed,
    )  # fmt: skip

    def reaction(t, model=unloaded):
        return stick_reactions(model, np.array([t]), sol.sol(t)[None, :], modes)[0, 1]

    grid = np.linspace(0.0, sol.t[-1], 2001)
    i = int(np.argmax([reaction(t) for t in grid]))
    best = minimize_scalar(lambda t: -reaction(t), bracket=(grid[i - 1], grid[i], grid[i + 1]),
                           tol=1e-12)  # fmt: skip
    mu_v0 = PAPER_LAW_II.mu1 + (PAPER_LAW_II.mu0 - PAPER_LAW_II.mu1) / (1.0 + PAPER_LAW_II.lam)
    mu_v0 += PAPER_LAW_II.alpha
    load = -best.fun / ((1.0 + excess) * PAPER_LAW_II.mu0 - mu_v0)
    model = model_b(1.0, 20.0, load, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    return model, y0, sol, best.x, lambda t: reaction(t, model)


@pytest.mark.parametrize("excess", [1e-6, 1e-8, -1e-8])
def test_partly_stuck_reaction_grazing_the_bound_is_released_at_its_first_root(
    excess, simulate_case
):
    """Mass 2 stuck, mass 1 slipping: its reaction rises to a peak (1 + excess) mu0 F_N2
    and falls back. Beyond the bound (excess > 0) mass 2 breaks away (behind the belt,
    mode -1) where the reference reaction first reaches the bound, with |lambda| on the
    bound there; main's sampled check missed the excess 1e-8 (about 2.5e-4 time units
    beyond the bound, inside one step) and kept mass 2 stuck until mass 1 stuck at t =
    2.051. Inside the bound (excess < 0) mass 2 holds and the first event is mass 1
    reaching belt speed where the reference phase ends."""
    model, y0, reference, t_peak, reaction = _grazing_model_b(excess)
    bound = model.static_bound[1]
    run = simulate_case(model, y0, 3.0)
    ev = run.events
    if excess < 0:
        assert ev.contact[0] == 0 and ev.mode_from[0] == -1
        assert ev.t[0] == pytest.approx(reference.t_events[0][0], abs=1e-8)
        return
    t_cross = brentq(lambda t: reaction(t) - bound, 0.0, t_peak, xtol=1e-14)
    assert (ev.contact[0], ev.mode_from[0], ev.mode_to[0]) == (1, 0, -1)
    assert ev.t[0] < t_peak and ev.t[0] == pytest.approx(t_cross, abs=2e-6)
    lam = stick_reactions(model, ev.t[:1], ev.y[:1], [-1, 0])[0, 1]
    assert abs(lam) == pytest.approx(bound, rel=1e-9)


# ---- resonance ------------------------------------------------------------------------------
def test_resonance_eta_one_is_finite_bounded_and_continuous_in_eta(simulate_case):
    """Model A at eta = 1 exactly: the linear slip response would grow like u0 t / 2, but
    every cycle sticks, so the motion stays bounded (no secular growth) and is the limit
    of eta -> 1 (no special case at resonance)."""
    runs = {}
    n_periods = 400
    for eta in (1.0, 1.0 - 1e-12, 1.0 + 1e-12):
        model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=eta)
        runs[eta] = simulate_case(model, [0.0, 1.0], 2 * np.pi * n_periods, sample_rate=2.0)
    run = runs[1.0]
    assert np.all(np.isfinite(run.y)) and run.y[:, 1].max() <= 1.0
    half = run.y.shape[0] // 2
    early, late = np.abs(run.y[:half, 0]).max(), np.abs(run.y[half:, 0]).max()
    assert late < 1.01 * early  # the linear resonance would have doubled it
    assert early < 0.25 * 0.5 * run.t[-1]
    assert run.n_events > n_periods / 2
    first = slice(0, 200)  # 100 time units, before the motion forgets 1e-12
    for eta in (1.0 - 1e-12, 1.0 + 1e-12):
        np.testing.assert_allclose(runs[eta].y[first], run.y[first], rtol=0, atol=1e-8)


def test_eq19_at_resonance_is_refused_and_never_nan():
    """eq. (19) neglects the forced slip response V u0, V = 1/(1 - eta^2) (eq. 14):
    at eta = 1 exactly the neglected part is infinite (not NaN, no ZeroDivisionError)
    and the map is refused; just off resonance the ratio is finite, large and refused."""
    params = bm.Eq19Parameters(X0=1.7, U0=0.5, eta=1.0)
    assert bm.eq19_validity(params) == math.inf
    with pytest.raises(InputError, match="resonance"):
        bm.check_eq19(params)
    model = model_a(1.0, 10.0, 1.0, LawI(0.4, 0.23), u0=0.5, eta=1.0)
    with pytest.raises(InputError, match="resonance"):
        bm.eq19_exponent(model, n_iterations=10)
    near = bm.Eq19Parameters(X0=1.7, U0=0.5, eta=1.0 + 1e-15)
    ratio = bm.eq19_validity(near)
    assert math.isfinite(ratio) and ratio > 1e12
    with pytest.raises(InputError, match="move eta away from 1"):
        bm.check_eq19(near)
    # the map itself has no V in it: its iterates stay finite at eta = 1
    taus, xs, logs = bm.eq19_iterates(params, 0.0, 200)
    assert np.all(np.isfinite(taus)) and np.all(np.isfinite(xs)) and np.all(np.isfinite(logs))
    assert np.all(np.diff(taus) > 0)


# ---- overtaking the belt --------------------------------------------------------------------
def test_excitation_pushes_the_block_past_the_belt_and_back(simulate_case):
    """Model A, u0 = 10, eta = 0.5: the reaction reaches -mu0 F_N/c, the block overtakes
    the belt (mode +1, v_r > 0) and later sticks again from above. Every mode +1 slip
    ends where the reference says, mode +1 samples are at or above belt speed, and every
    breakaway happens on the bound with the direction of eq. (4)."""
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=10.0, eta=0.5)
    run = simulate_case(model, [0.0, 1.0], 100.0, sample_rate=20.0)
    ev = run.events
    assert np.any((ev.mode_from == 0) & (ev.mode_to == 1))
    assert np.any((ev.mode_from == 1) & (ev.mode_to == 0))
    assert run.y[:, 1].max() > 2 * model.belt_velocity
    assert _check_slip_phases_against_reference(model, run, +1, 1e-8, 1e-9) >= 3
    breakaway = ev.mode_from == 0
    lam = np.array(
        [contact_reactions(model, t, y, [0])[0] for t, y in zip(ev.t[breakaway], ev.y[breakaway])]
    )
    np.testing.assert_allclose(np.abs(lam), model.static_bound[0], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(np.sign(lam), -ev.mode_to[breakaway])
    to_stick = ev.mode_to == 0
    assert np.abs(contact_slip_velocity(model, ev.y[to_stick])).max() <= 1e-10


# ---- model B --------------------------------------------------------------------------------
def _mode_history(run):
    """Modes before each logged event (reconstructed from the initial modes)."""
    modes = run.initial_modes.copy()
    before = []
    for c, m_to in zip(run.events.contact, run.events.mode_to):
        before.append(modes.copy())
        modes[c] = m_to
    return np.array(before)


def _check_model_b_switching(model, run):
    """Stick onsets at v_r = 0 with |reaction| <= bound; breakaways at |reaction| = bound;
    reversals (-1 <-> +1 without sticking) only where sticking would need more than the
    bound. Returns the number of reversals of one mass while the other was stuck."""
    ev = run.events
    before = _mode_history(run)
    bound = model.static_bound
    reversals_beside_stick = 0
    for i in range(len(ev)):
        j, other = ev.contact[i], 1 - ev.contact[i]
        v_r = contact_slip_velocity(model, ev.y[i])
        modes = before[i].copy()
        if ev.mode_from[i] == 0:
            lam = contact_reactions(model, ev.t[i], ev.y[i], modes)[j]
            assert abs(lam) == pytest.approx(bound[j], abs=1e-9)
            continue
        assert abs(v_r[j]) <= 1e-10
        modes[j] = 0
        lam = contact_reactions(model, ev.t[i], ev.y[i], modes)[j]
        if ev.mode_to[i] == 0:
            assert abs(lam) <= bound[j] * (1 + 1e-9)
        else:
            assert abs(lam) >= bound[j] * (1 - 1e-9)
            if before[i][other] == 0:
                assert abs(v_r[other]) <= 1e-12
                reversals_beside_stick += 1
    return reversals_beside_stick


@pytest.mark.parametrize("D", [0.0, 3.0])
def test_model_b_at_vanishing_and_overcritical_damping_obeys_the_switching_laws(D, simulate_case):
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, D, 1.0, PAPER_LAW_II)
    run = simulate_case(model, [0.0, 1.0, 0.0, 1.0], 200.0, sample_rate=10.0)
    assert np.all(np.isfinite(run.y))
    assert run.y[:, 1].max() <= 1.0 + 1e-12 and run.y[:, 3].max() <= 1.0 + 1e-12
    _check_model_b_switching(model, run)
    if D == 0.0:
        # D -> 0 is continuous: D = 1e-12 follows D = 0 over the first stick-slip cycles
        nearby = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 1e-12, 1.0, PAPER_LAW_II)
        other = simulate_case(nearby, [0.0, 1.0, 0.0, 1.0], 20.0, sample_rate=10.0)
        np.testing.assert_allclose(other.y, run.y[: other.y.shape[0]], rtol=0, atol=1e-8)
    else:
        # beyond critical damping mass 1 never sticks again after its first breakaway
        assert not np.any((run.events.contact == 0) & (run.events.mode_to == 0))


def test_model_b_both_masses_stuck_break_away_at_the_closed_form_time(simulate_case):
    """Both masses at belt speed: q = q0 + w t, so each reaction is linear in t and the
    first breakaway is the first root of |lambda_j(t)| = mu0 F_Nj."""
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    w = model.belt_velocity
    y0 = np.array([-1.0, w, 0.5, w])
    lam0 = contact_reactions(model, 0.0, y0, [0, 0])
    lam1 = contact_reactions(model, 0.0, y0 + np.array([w, 0.0, w, 0.0]), [0, 0])
    rate = lam1 - lam0
    bound = model.static_bound
    assert np.all(np.abs(lam0) < bound)
    roots = [(np.sign(r) * b - l) / r if r != 0 else np.inf for l, r, b in zip(lam0, rate, bound)]
    run = simulate_case(model, y0, 50.0)
    assert run.initial_modes.tolist() == [0, 0]
    first = int(np.argmin(roots))
    assert run.events.contact[0] == first
    assert run.events.t[0] == pytest.approx(min(roots), abs=1e-12)


def test_model_b_one_mass_reverses_while_the_other_sticks(simulate_case):
    """Mass 2 lightly loaded (F_N2/c2 = 2): it passes through belt speed without sticking
    (sticking would need more than mu0 F_N2) while mass 1 is stuck."""
    model = model_b(1.0, 40.0, 2.0, 2.0, 1.0, 1.0, 0.1, 1.0, PAPER_LAW_II)
    run = simulate_case(model, [0.0, 1.0, 0.0, 1.0], 200.0)
    assert _check_model_b_switching(model, run) >= 5
    # and both masses are stuck at once at times (full stick, solved in closed form)
    before = _mode_history(run)
    assert np.any(np.all(before == 0, axis=1))


# ---- long runs ------------------------------------------------------------------------------
def test_1e5_forcing_periods_do_not_drift_the_phase(simulate_case):
    """Model A, law I, F_N/c = 100, u0 = 2, eta = 10: a locked orbit that breaks away once
    every 54 forcing periods at a fixed forcing phase. After 1e5 periods the breakaway
    phase is the one of the first cycles, the cycle is still exactly 54 periods, and a
    fresh run from a late section state reproduces the continued run (time is absolute).
    1e6 periods: benchmarks/bench_long_run.py."""
    eta = 10.0
    model = model_a(1.0, 100.0, 1.0, LawI(0.4, 0.23), u0=2.0, eta=eta)
    period = 2 * np.pi / eta
    n = 100_000
    run = simulate_case(model, [0.0, 1.0], n * period, section_phase=0.0)
    k = np.arange(run.section_t.size)
    np.testing.assert_array_equal(run.section_t, 2 * np.pi * k / eta)
    breaks = run.events.t[run.events.mode_from == 0]
    phases = np.mod(eta * breaks, 2 * np.pi)
    settled = breaks > 10_000 * period  # the orbit locks within ~5000 periods
    assert abs(phases[-1] - phases[settled][0]) < 1e-9
    np.testing.assert_allclose(np.diff(breaks[settled]) / period, 54.0, rtol=0, atol=1e-9)
    late = run.section_t.size - 200
    fresh = simulate_case(
        model, run.section_y[late], run.section_t[-1], t0=run.section_t[late], section_phase=0.0
    )
    # two step sequences: they agree to the accumulated tolerance (measured 9e-9 on |y| ~ 12)
    scale = np.abs(run.section_y).max()
    np.testing.assert_allclose(fresh.section_y, run.section_y[late:], rtol=0, atol=1e-9 * scale)


# ---- chattering -----------------------------------------------------------------------------
DITHER_SCENE = """
# model A on a shaker: the excitation (eta = 1e5, u0 = 10 > mu0 F_N/c) tears the block off
# the belt and re-sticks it in every forcing period: ~3e4 transitions per unit of time
model = "A"
[friction]
law = "II"
mu0 = 0.4
mu1 = 0.1
lambda = 1.42
alpha = 0.01
[parameters]
v0 = 1.0
FN_over_c = 10.0
omega0 = 1.0
[excitation]
u0 = 10.0
eta = 1e5
[initial]
x1 = 0.0
x2 = 1.0
"""


def test_chattering_scene_ends_with_a_clear_error_quickly(simulate_case):
    scene = loads_scene(DITHER_SCENE)
    start = time.perf_counter()
    with pytest.raises(SimulationError, match=r"chattering.*max_events_per_time"):
        simulate_case(
            scene.build_model(), scene.y0, 1e6, options=scene.integrator_options(),
            log_events=False,
        )  # fmt: skip
    assert time.perf_counter() - start < 20.0


def test_law_ii_with_vanishing_lambda_is_coulomb_like(simulate_case):
    """Law II with lambda = 0 and alpha = 0 is the flat law mu = mu0 at every slip speed,
    so x_s = mu0 F_N/c: as for law I with mu = mu0, the motion is the harmonic circle of
    radius w through the stick point, with sticks of zero length."""
    model = violin_model(1.3, 10.0, 1.0, LawII(0.4, 0.1, 0.0, 0.0))
    w = model.belt_velocity
    run = simulate_case(model, [0.0, w], 10 * 2 * np.pi, sample_rate=20.0)
    np.testing.assert_allclose(np.hypot(run.y[:, 0], run.y[:, 1]), w, rtol=0, atol=1e-8)


def _model_b_with_gamma(gamma):
    """The bundled model B (figure 11 side, D = 0.1) with mass ratio gamma = m1/m2."""
    return model_b(1.0, 20.0, 20.0, 2.0, gamma, 1.0, 0.1, 1.0, PAPER_LAW_II)


def test_stiff_model_b_stops_early_naming_the_parameter(simulate_case):
    """gamma = m1/m2 = 1e-6: while mass 1 slips, its mode is ~1e6 times faster than the
    motion (time scale 2 pi / omega_min = 7.7), and the explicit steps collapse to ~1e-6.
    The run must stop with an InputError that names gamma, long before the 10^6 steps
    (about 10 time units) a silent run would take; it stops near t = 1.6."""
    model = _model_b_with_gamma(1e-6)
    options = IntegratorOptions(max_steps=10**6)
    with pytest.raises(InputError, match=r"stiff scene.*parameter gamma = 1e-06") as caught:
        simulate_case(model, [0.0, 1.0, 0.0, 1.0], 200.0, options=options, log_events=False)
    assert "closer to 1" in str(caught.value) and "stiff_ratio" in str(caught.value)
    # the guard compares with the motion's time scale: off, the same run goes on until
    # max_steps ends it
    with pytest.raises(SimulationError, match="max_steps"):
        simulate_case(
            model, [0.0, 1.0, 0.0, 1.0], 200.0, log_events=False,
            options=IntegratorOptions(max_steps=10**6, stiff_ratio=math.inf),
        )  # fmt: skip


def test_moderate_mass_ratio_is_not_called_stiff(simulate_case):
    """gamma = 1e-3 costs ~800 steps per unit time but no step run falls below
    7.7 / 1e5: it runs to the end."""
    run = simulate_case(_model_b_with_gamma(1e-3), [0.0, 1.0, 0.0, 1.0], 50.0, log_events=False)
    assert run.final_t == 50.0 and run.n_events > 0
