"""Event-driven engine against the closed forms and claims of Popp & Stelter (1990)."""

import time

import numpy as np
import pytest
from scipy.optimize import brentq

from chaosmeas.errors import SimulationError
from chaosmeas.sim.engine import (
    IntegratorOptions,
    contact_reactions,
    contact_slip_velocity,
    simulate,
)
from chaosmeas.sim.models.friction import PAPER_LAW_II, LawI, friction_derivative
from chaosmeas.sim.models.paper import model_a, model_b, violin_model
from chaosmeas.sim.period import detect_period


def _law_i_period(delta, w):
    return 2 * delta / w + 2 * np.pi - 2 * np.arctan2(delta, w)


def test_law_i_limit_cycle_is_stick_line_plus_exact_circle():
    """Violin model, law I (eqs. 5-8, figure 4), shifted coordinates x1 = x - x_s,
    x2 = dx1/dtau, tau = omega0 t, w = v0/omega0.

    Stick (x2 = w) holds while the reaction c x = c (x1 + x_s) stays within mu0 F_N, i.e.
    |x1 + x_s| <= x0: it ends at x1 = x0 - x_s = Delta. The slip arc (v_r < 0, eq. 6) is
    a circle about the origin through (Delta, w), radius R = sqrt(Delta^2 + w^2); it meets
    the stick line again at (-Delta, w), where the reaction -Delta + x_s = 2 x_s - x0 lies
    within +-x0, so the block sticks. Angle of (Delta, w) from the x2 axis: phi0 =
    atan(Delta/w); the clockwise slip arc below the chord spans 2 pi - 2 phi0, the stick
    travels 2 Delta at speed w. Period (tau units):
        T = 2 Delta / w + 2 pi - 2 atan(Delta / w).
    Starting at x1 = 0, x2 = w the first breakaway is at tau = Delta/w, the first stick at
    Delta/w + 2 pi - 2 phi0, then every T.
    """
    mu0, mu, load, v0, omega0 = 0.4, 0.23, 10.0, 1.3, 2.0
    w = v0 / omega0
    delta = (mu0 - mu) * load
    model = violin_model(v0, load, omega0, LawI(mu0, mu))
    run = simulate(model, [0.0, w], 60.0, sample_rate=200.0)
    period = _law_i_period(delta, w)
    onsets = run.events.stick_onsets(0)
    first = delta / w + 2 * np.pi - 2 * np.arctan2(delta, w)
    expected = first + period * np.arange(onsets.size)
    np.testing.assert_allclose(onsets, expected, rtol=0, atol=1e-9)
    np.testing.assert_allclose(np.diff(onsets) / period, 1.0, rtol=0, atol=1e-8)
    assert run.y[:, 1].max() <= w
    slip = run.y[:, 1] < w - 1e-12
    assert slip.sum() > 1000
    radius = np.hypot(run.y[slip, 0], run.y[slip, 1])
    np.testing.assert_allclose(radius, np.hypot(delta, w), rtol=0, atol=1e-9)
    stick = ~slip
    assert np.all(np.abs(run.y[stick, 0]) <= delta + 1e-9)


@pytest.mark.parametrize(
    ("load", "limit"),
    [(0.01, "harmonic"), (1000.0, "relaxation")],
)
def test_limit_cases_of_figure_5(load, limit):
    """Delta << v0/omega0: nearly harmonic, T ~ 2 pi/omega0; Delta >> v0/omega0:
    relaxation, T ~ 2 Delta/v0 (seconds; the engine's time is tau = omega0 t)."""
    mu0, mu, v0, omega0 = 0.4, 0.23, 0.5, 3.0
    delta = (mu0 - mu) * load
    model = violin_model(v0, load, omega0, LawI(mu0, mu))
    t_end = 4 * (2 * np.pi + 2 * delta * omega0 / v0)
    run = simulate(model, [0.0, v0 / omega0], t_end)
    period_seconds = np.diff(run.events.stick_onsets(0)).mean() / omega0
    if limit == "harmonic":
        assert delta < 0.02 * v0 / omega0
        assert period_seconds == pytest.approx(2 * np.pi / omega0, rel=0.02)
    else:
        assert delta > 50 * v0 / omega0
        assert period_seconds == pytest.approx(2 * delta / v0, rel=0.05)


def test_law_ii_sliding_equilibrium_grows_into_the_stick_slip_cycle():
    """Law II: linearised about the sliding equilibrium, x1'' - 2 sigma x1' + x1 = 0 with
    2 sigma = (F_N/c) omega0 mu'(-v0) > 0, so successive maxima grow by
    exp(2 pi sigma / sqrt(1 - sigma^2)); the motion then sticks and settles on a cycle."""
    load, v0, omega0 = 10.0, 1.0, 1.0
    model = violin_model(v0, load, omega0, PAPER_LAW_II)
    sigma = 0.5 * load * omega0 * friction_derivative(PAPER_LAW_II, -v0)
    assert sigma > 0
    early = simulate(model, [1e-6, 0.0], 14.0, sample_rate=2000.0)
    x1 = early.y[:, 0]
    peaks = np.flatnonzero((x1[1:-1] > x1[:-2]) & (x1[1:-1] >= x1[2:])) + 1
    assert peaks.size >= 2
    growth = x1[peaks[1]] / x1[peaks[0]]
    assert growth == pytest.approx(np.exp(2 * np.pi * sigma / np.sqrt(1 - sigma**2)), rel=1e-3)
    assert len(early.events) == 0

    late = simulate(model, [1e-6, 0.0], 400.0)
    onsets = late.events.stick_onsets(0)
    assert onsets.size > 10
    periods = np.diff(onsets)
    assert abs(periods[-1] - periods[-2]) < 1e-8 * periods[-1]
    assert abs(periods[-1] - periods[-2]) < abs(periods[1] - periods[0]) or (
        abs(periods[1] - periods[0]) < 1e-8
    )


def test_model_a_defaults_respect_belt_speed_and_switching_conditions():
    """Model A (eq. 9), paper defaults: the phase plot is bounded by x2 = v0/omega0 and
    every located transition satisfies its switching condition."""
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    run = simulate(model, [0.0, 1.0], 600.0, sample_rate=20.0)
    w = model.belt_velocity
    assert run.y[:, 1].max() <= w + 1e-9
    ev = run.events
    assert len(ev) > 100
    bound = model.static_bound[0]
    to_stick = ev.mode_to == 0
    v_r = contact_slip_velocity(model, ev.y[to_stick])[:, 0]
    assert np.max(np.abs(v_r)) <= 1e-10
    breakaway = ev.mode_from == 0
    reactions = np.array(
        [contact_reactions(model, t, y, [0])[0] for t, y in zip(ev.t[breakaway], ev.y[breakaway])]
    )
    np.testing.assert_allclose(np.abs(reactions), bound, rtol=0, atol=1e-10)
    # at +bound friction drags the block forward: it falls behind the belt (mode -1)
    np.testing.assert_array_equal(np.sign(reactions), -ev.mode_to[breakaway])


def test_start_at_belt_speed_is_decided_by_the_static_bound():
    """x2(0) = v0/omega0 exactly (the paper's default): the block sticks when the reaction
    x1 + x_s - u0 cos(0) lies within mu0 F_N/c, and breaks away when it reaches the bound,
    at the root of tau + x_s - u0 cos(eta tau) = mu0 F_N/c (closed-form stick)."""
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    run = simulate(model, [0.0, 1.0], 3.0)
    assert run.initial_modes.tolist() == [0]
    x_s = model.friction_offset_force[0]
    exact = brentq(lambda t: t + x_s - 0.5 * np.cos(2.1 * t) - 4.0, 0.0, 3.0, xtol=1e-15)
    assert run.events.t[0] == pytest.approx(exact, abs=2e-12)
    # too far out for the static bound: slips at once, falling behind the belt
    pushed = simulate(model, [3.0, 1.0], 0.5, sample_rate=100.0)
    assert pushed.initial_modes.tolist() == [-1]
    assert np.all(pushed.y[1:, 1] < 1.0)


def test_model_a_sweep_samples_show_section_points_at_exact_phases():
    """1e4 forcing periods: the stroboscopic times are (phi + 2 pi k)/eta exactly (time is
    carried absolutely, never accumulated), and states stay below belt speed."""
    eta, phi = 2.1625, 0.25 * np.pi
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=eta)
    n_periods = 10_000
    t_end = (phi + 2 * np.pi * (n_periods - 1)) / eta
    run = simulate(model, [0.0, 1.0], t_end, section_phase=phi, log_events=False)
    k = np.arange(run.section_t.size)
    assert run.section_t.size == n_periods
    np.testing.assert_array_equal(run.section_t, (phi + 2 * np.pi * k) / eta)
    assert run.section_y[:, 1].max() <= 1.0 + 1e-9
    assert detect_period(run.section_y[-400:]) is None


@pytest.mark.parametrize("case", ["A_p2", "B_p1"])
def test_tenfold_tolerance_moves_periodic_section_points_less_than_ten_tolerances(case):
    if case == "A_p2":
        model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=1.5)
        y0, kwargs = [0.0, 1.0], {"section_phase": 0.0, "transient": 200}
        t_end = 2 * np.pi * 210 / 1.5
    else:
        model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.15, 1.0, PAPER_LAW_II)
        y0, kwargs = [0.0, 1.0, 0.0, 1.0], {"transient": 100, "section_target": 106}
        t_end = 1e5
    points = {}
    for rtol in (1e-9, 1e-10):
        options = IntegratorOptions(rtol=rtol, atol=rtol * 1e-2)
        run = simulate(model, y0, t_end, options=options, log_events=False, **kwargs)
        points[rtol] = run.section_y[:6]
    assert detect_period(points[1e-10]) in ((2,) if case == "A_p2" else (1,))
    scale = max(1.0, np.abs(points[1e-10]).max())
    assert np.abs(points[1e-9] - points[1e-10]).max() < 10 * 1e-10 * scale


def test_chattering_guard_stops_the_run_quickly():
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    options = IntegratorOptions(max_events_per_time=0.5)
    start = time.perf_counter()
    with pytest.raises(SimulationError, match="chattering"):
        simulate(model, [0.0, 1.0], 1e9, options=options, log_events=False)
    assert time.perf_counter() - start < 5.0


def test_model_b_two_masses_stick_and_slip_with_four_mode_combinations():
    """Model B (eq. 11), D = 0.1: both masses stick at times, never above belt speed, and
    a partially stuck phase keeps the stuck mass exactly at belt speed."""
    model = model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II)
    run = simulate(model, [0.0, 1.0, 0.0, 1.0], 300.0, sample_rate=20.0)
    assert run.y[:, 1].max() <= 1.0 + 1e-9 and run.y[:, 3].max() <= 1.0 + 1e-9
    ev = run.events
    for contact in (0, 1):
        assert np.any((ev.contact == contact) & (ev.mode_to == 0))
    stuck_2 = run.y[:, 3] == 1.0
    assert np.any(stuck_2 & (run.y[:, 1] < 1.0))
