"""DOP853 in the engine (chaosmeas.sim.dop853, chaosmeas.sim.bernstein): order, agreement
with DP5(4) and with scipy's DOP853, slip events on the degree-7 interpolant, the method
key of the scene and the CLI."""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from chaosmeas.cli import main
from chaosmeas.errors import InputError, SceneError
from chaosmeas.sim.bernstein import (
    clear_of_touch,
    first_slip_event_poly,
    nested_to_bernstein,
    nested_to_monomial,
    poly_scratch,
)
from chaosmeas.sim.dop853 import SHIFT_MAX, next_step_size, shifted_cos
from chaosmeas.sim.dynamics import forces, kernel_model, stuck_mask
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.events import first_slip_event
from chaosmeas.sim.integrator import METHODS, dense_value
from chaosmeas.sim.models.friction import PAPER_LAW_II
from chaosmeas.sim.models.paper import model_a
from chaosmeas.sim.scene import bundled_scenes, load_scene, loads_scene

TIGHT = dict(rtol=1e-12, atol=1e-14, event_tol=1e-13)


def _nested(q, theta):
    """The nested dense-output form of any number of rows, in numpy."""
    acc = np.full_like(theta, q[-1])
    for r in range(len(q) - 2, -1, -1):
        acc = q[r] + (theta if r % 2 == 0 else 1.0 - theta) * acc
    return acc


coefficient = st.floats(-10.0, 10.0, allow_nan=False)
nested8 = st.lists(coefficient, min_size=8, max_size=8)


@settings(max_examples=60, deadline=None)
@given(nested8)
def test_bernstein_and_power_forms_equal_the_nested_form(q):
    work = poly_scratch(8)
    work[8, :] = q
    nested_to_bernstein(work, 8, 9, 8)
    bern = work[9].copy()
    power = np.zeros(8)
    nested_to_monomial(np.array(q), 8, power)
    theta = np.linspace(0.0, 1.0, 101)
    values = _nested(q, theta)
    scale = 1.0 + np.abs(q).sum()
    assert np.allclose(np.polyval(power[::-1], theta), values, atol=1e-12 * scale)
    binom = [math.comb(7, i) for i in range(8)]
    bernstein = sum(bern[i] * binom[i] * theta**i * (1 - theta) ** (7 - i) for i in range(8))
    assert np.allclose(bernstein, values, atol=1e-12 * scale)
    # the convex hull bound
    assert bern.min() <= values.min() + 1e-12 * scale


@settings(max_examples=150, deadline=None)
@given(nested8)
def test_degree_seven_first_crossing_agrees_with_brute_force(q):
    """The event on a degree-7 event function is the first grid sign change > 0 -> <= 0
    (to the grid spacing), none where the grid has none (also two crossings in a step)."""
    # one slipping contact (mode +1, G = 1, belt speed 0): the event function is q itself
    rc = np.zeros((8, 2))
    rc[:, 1] = q
    g = np.ones((1, 1))
    armed_next = np.zeros(1, dtype=np.int64)
    theta, contact = first_slip_event_poly(
        g, 0.0, rc, np.array([1]), np.array([1]), armed_next, 0.0, 1e-13, poly_scratch(8)
    )
    grid = np.linspace(0.0, 1.0, 200_001)
    values = _nested(q, grid)
    hits = np.flatnonzero((values[:-1] > 0.0) & (values[1:] <= 0.0))
    if hits.size == 0:
        # no grid crossing: at most a dip between grid points, or none
        assert contact == -1 or _nested(q, np.array([theta]))[0] <= 1e-9 * np.abs(q).sum()
        return
    assert contact == 0
    assert theta <= grid[hits[0] + 1] + 1e-9
    assert _nested(q, np.array([theta]))[0] <= 1e-9 * max(1.0, np.abs(values).max())


@settings(max_examples=300, deadline=None)
@given(nested8, st.floats(0.0, 1.0))
def test_the_clear_of_touch_bound_never_clears_a_step_that_comes_near(q, touch_tol):
    """clear_of_touch (the cheap test before the Bernstein coefficients) is one-sided: a
    step it clears stays above touch_tol everywhere (dense grid), and it clears the
    steps far from the event (a constant 1 plus small higher rows)."""
    work = poly_scratch(8)
    work[8, :] = q
    if clear_of_touch(work, 8, touch_tol):
        assert _nested(q, np.linspace(0.0, 1.0, 20_001)).min() > touch_tol
    work[8, :] = [1.0, -0.2, *(0.01 * np.array(q[2:]) / 10.0)]
    assert clear_of_touch(work, 8, 0.5)


def test_shifted_cos_is_the_cosine_of_the_stage_time():
    rng = np.random.default_rng(3)
    for a, x in zip(rng.uniform(0.0, 10.0, 2000), rng.uniform(-SHIFT_MAX, SHIFT_MAX, 2000)):
        assert abs(shifted_cos(math.cos(a), math.sin(a), a, x) - math.cos(a + x)) < 2e-15
    # beyond the series' range: the library cosine
    assert shifted_cos(math.cos(1.0), math.sin(1.0), 1.0, 2.5) == math.cos(3.5)


def test_predictive_control_follows_shrinking_steps():
    """Without a history DOP853's control is Hairer's (beta = 0); after a step that
    shrank with a growing error the predictive limit shrinks the next one further, and it
    never lets a step grow beyond the standard control."""
    assert next_step_size(0.5, 0.1, False) == pytest.approx(0.1 * 0.9 / 0.5**0.125)
    standard = next_step_size(0.5, 0.1, False, 0.5, 0.0)
    assert next_step_size(0.5, 0.1, False, 0.3, 0.12) < standard
    # a falling error after growing steps: the standard control decides
    assert next_step_size(0.01, 0.1, False, 0.5, 0.08) == next_step_size(0.01, 0.1, False)
    assert next_step_size(0.5, 0.1, True, 0.5, 0.12) <= 0.1


def test_dop853_rejects_few_steps_before_the_sticks_of_model_a():
    """Approaching a stick the steps of model A shrink by ~0.85 each; Hairer's control
    alone rejected 4.9 of 17.4 attempts per forcing period there (rtol 1e-10), the
    predictive limit 1.4 of 14.1; the events are those of a tight DP5(4) run."""
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1625)
    t_end = 200 * 2 * math.pi / 2.1625
    run = simulate(model, [0.0, 1.0], t_end, options=IntegratorOptions(method="DOP853"))
    assert run.n_rejected < 0.15 * run.n_steps
    tight = simulate(model, [0.0, 1.0], t_end, options=IntegratorOptions(**TIGHT))
    assert np.array_equal(run.events.mode_to, tight.events.mode_to)
    assert np.allclose(run.events.t, tight.events.t, atol=1e-6)


def test_a_grazing_touch_of_degree_seven_is_found_at_its_minimum():
    # (theta - 0.3)^2 (1 + theta^5) + 1e-9, above tol 1e-8 at the start: a touch at 0.3
    theta = np.linspace(0, 1, 8)
    target = (theta - 0.3) ** 2 * (1 + theta**5) + 1e-9
    # the nested form interpolating a degree-7 polynomial: solve for the rows
    vandermonde = np.array([_nested(np.eye(8)[r], theta) for r in range(8)]).T
    q = np.linalg.solve(vandermonde, target)
    rc = np.zeros((8, 2))
    rc[:, 1] = q
    armed_next = np.zeros(1, dtype=np.int64)
    t_event, contact = first_slip_event_poly(
        np.ones((1, 1)), 0.0, rc, np.array([1]), np.array([0]), armed_next, 1e-8, 1e-13,
        poly_scratch(8),
    )  # fmt: skip
    assert contact == 0
    assert t_event == pytest.approx(0.3, abs=1e-6)


def _slip_event_of_rows(q, armed, touch_tol, event_tol_theta=1e-13):
    """(theta, contact) of one slipping contact (mode +1, G = 1, belt speed 0) whose
    event function has the nested rows q: 5 rows go to DP5(4)'s quartic
    (events.first_slip_event), 8 to the degree-7 path (bernstein.first_slip_event_poly)."""
    rc = np.zeros((len(q), 2))
    rc[:, 1] = q
    args = (np.ones((1, 1)), 0.0, rc, np.array([1]), np.array([1 if armed else 0]),
            np.zeros(1, dtype=np.int64), touch_tol, event_tol_theta)  # fmt: skip
    if len(q) == 5:
        return first_slip_event(*args)
    return first_slip_event_poly(*args, poly_scratch(len(q)))


# the DOP853 step from t_N of the hard case "touch within round-off of a step boundary"
# (tests/test_hard_cases_sim.py, start 0 ulps below the bracket): |v_r| = 6.5e-11 at
# theta = 0, still falling (dg/dtheta = -8.7e-19), minimum 3e-31 deep at theta = 7e-13
HARD_CASE_ROWS = [
    6.500022742272904e-11, 6.198882562813424e-07, -6.198882562822097e-07,
    9.835535164093301e-14, -4.9256933540374036e-14, -3.371868756429919e-17,
    -4.3080095697353715e-18, 7.914675859144182e-17,
]  # fmt: skip


@pytest.mark.parametrize("slope", [0.0, 1e-15, -(2.0**-50), -1e-12, "hard case"])
def test_touch_at_the_start_of_a_degree_seven_step_is_found(slope):
    """g = tol / 2 + slope theta + 0.4 theta^2 + theta^2 (1 - theta) (...) (nested rows,
    a1 = q1 + q2 = slope up to the rounding of 0.4 + slope): a touch within round-off
    of the step's start. Slope >= 0 touches at theta = 0; a slope below 0 puts the
    minimum inside the step, found there also when it is far below the round-off of g
    (slope -2^-50: 5e-31 deep against an ulp of 6e-27, and the engine's rows of the hard
    case: 3e-31 against 1.3e-26), where the value at the minimum equals g(0) to the last
    bit; DOP853 missed both while it told minima by values. Unarmed (just switched): no
    touch."""
    tol = 1e-10
    if slope == "hard case":
        q, tol = HARD_CASE_ROWS, 1.31e-10
    else:
        q = [0.5 * tol, 0.4 + slope, -0.4, 0.05, 0.05, 0.05, 0.05, 0.05]
    theta, contact = _slip_event_of_rows(q, True, tol)
    assert contact == 0
    if q[1] + q[2] >= 0.0:  # the slope at theta = 0 as the engine computes it
        assert theta == 0.0
    else:
        assert 0.0 < theta <= 1e-11
    assert _slip_event_of_rows(q, False, tol) == (2.0, -1)


# no subnormals: a negligible leading coefficient would put the slope's roots at infinity
normal_coefficient = st.floats(-10.0, 10.0, allow_nan=False, allow_subnormal=False)


@settings(max_examples=100, deadline=None)
@given(
    st.sampled_from([5, 8]),
    st.lists(normal_coefficient, min_size=8, max_size=8),
    st.floats(-1.0, 3.0),
    st.integers(0, 7),
)
def test_touches_agree_with_brute_force(rows, coefficients, depth, pick):
    """Grazing touches against a grid of 2e5 points, both methods' event functions
    (quartic and degree 7): the polynomial is shifted so that one of its interior minima
    lies at depth x touch_tol (depth in [-1, 3]: crossings, touches and near misses).
    Every event the engine reports is real (g <= touch_tol there, up to round-off), and
    none is missed: a grid crossing or a grid local minimum in (0, touch_tol] comes no
    earlier than the engine's event (to the grid spacing). Armed throughout."""
    tol = 1e-6
    q = np.array(coefficients[:rows])
    scale = 1.0 + np.abs(q).sum()
    power = np.zeros(rows)
    nested_to_monomial(q, rows, power)
    poly = np.polynomial.Polynomial(power)
    slope = poly.deriv().trim(1e-9 * scale)  # no roots at infinity from negligible leads
    minima = [r.real for r in slope.roots() if abs(r.imag) < 1e-12 and 1e-3 < r.real < 1 - 1e-3]
    minima = [r for r in minima if poly.deriv(2)(r) > 0.0]
    assume(minima)
    theta_min = minima[pick % len(minima)]
    q[0] += depth * tol - _nested(q, np.array([theta_min]))[0]
    theta, contact = _slip_event_of_rows(q, True, tol)
    grid = np.linspace(0.0, 1.0, 200_001)
    spacing = grid[1]
    values = _nested(q, grid)
    interior = values[1:-1]
    touched = (interior <= values[:-2]) & (interior <= values[2:]) & (interior > 0.0)
    touched &= interior <= tol
    crossed = (values[:-1] > 0.0) & (values[1:] <= 0.0)
    events = np.concatenate([grid[1:-1][touched], grid[1:][crossed]])
    if contact == 0:
        assert _nested(q, np.array([theta]))[0] <= tol + 1e-12 * scale
    if events.size:
        assert contact == 0 and theta <= events.min() + 2 * spacing


def test_dense_value_evaluates_both_nested_forms():
    rng = np.random.default_rng(1)
    for rows in (5, 8):
        rc = rng.normal(size=(rows, 3))
        out = np.empty(3)
        dense_value(rc, 0.37, out)
        assert np.allclose(out, [_nested(rc[:, i], np.array([0.37]))[0] for i in range(3)])


def _fast_belt_model_a():
    """Model A (law II, forced) under a belt so fast that the mass never reaches it from
    rest: one smooth slip phase (the order shows)."""
    return model_a(5.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1625)


def test_order_of_dop853_is_eight_on_a_smooth_phase():
    """Fixed steps (rtol so loose that h = h_max always): the error at t = 12 falls like
    h^8, against a run with h = 0.01."""
    model = _fast_belt_model_a()

    def final(h):
        options = IntegratorOptions(rtol=0.5, atol=0.5, h_max=h, method="DOP853")
        run = simulate(model, [0.0, 0.0], 12.0, options=options, log_events=False)
        assert run.n_events == 0 and run.n_rejected == 0
        return run.final_y

    reference = final(0.01)
    # steps where the error (1e-10 .. 1e-12) stands well above round-off
    steps = np.array([0.36, 0.27, 0.2])
    errors = np.array([np.abs(final(h) - reference).max() for h in steps])
    slopes = np.log(errors[:-1] / errors[1:]) / np.log(steps[:-1] / steps[1:])
    assert np.all(slopes > 7.0) and np.all(slopes < 9.5), (errors, slopes)


def test_dop853_agrees_with_scipy_dop853_on_a_smooth_phase():
    """Model A (law II, forced) slipping below a fast belt: the engine's samples against
    solve_ivp's DOP853 on the engine's own vector field."""
    model = _fast_belt_model_a()
    mdl = kernel_model(model)
    modes = np.array([-1])
    f, z, lam = np.empty(1), np.empty(1), np.empty(1)

    def rhs(t, y):
        forces(mdl, t, np.asarray(y), modes, stuck_mask(modes), f, z, lam)
        return [y[1], f[0]]

    y0 = [0.0, 0.0]
    run = simulate(
        model, y0, 20.0, options=IntegratorOptions(**TIGHT, method="DOP853"), sample_rate=2.0
    )
    assert run.n_events == 0
    ref = solve_ivp(rhs, (0.0, 20.0), y0, method="DOP853", rtol=1e-13, atol=1e-15, t_eval=run.t)
    assert np.abs(ref.y.T - run.y).max() < 1e-9


@pytest.mark.parametrize("eta", [2.1625, 1.6])
def test_dop853_and_dp54_agree_on_events_and_states_at_tight_tolerance(eta):
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=eta)
    runs = [
        simulate(model, [0.0, 1.0], 60.0, options=IntegratorOptions(**TIGHT, method=method),
                 sample_rate=4.0)
        for method in ("DP54", "DOP853")
    ]  # fmt: skip
    dp, dop = runs
    assert len(dp.events) == len(dop.events) > 10
    assert np.array_equal(dp.events.contact, dop.events.contact)
    assert np.array_equal(dp.events.mode_to, dop.events.mode_to)
    assert np.abs(dp.events.t - dop.events.t).max() < 1e-9
    assert np.abs(dp.y - dop.y).max() < 1e-8
    # DOP853 needs far fewer steps for it
    assert dop.n_steps < dp.n_steps / 2


@pytest.mark.parametrize("name", bundled_scenes())
def test_bundled_scenes_give_the_same_events_and_sections_with_both_methods(name):
    scene = load_scene(name)
    model = scene.build_model()
    arguments = scene.section.engine_arguments(model)
    runs = []
    for method in ("DP54", "DOP853"):
        options = IntegratorOptions(**{**scene.integrator, "method": method})
        runs.append(simulate(model, scene.y0, 30.0, options=options, **arguments))
    dp, dop = runs
    assert np.array_equal(dp.events.contact, dop.events.contact)
    assert np.array_equal(dp.events.mode_to, dop.events.mode_to)
    assert dp.section_t.size == dop.section_t.size
    if dp.events.t.size:
        assert np.abs(dp.events.t - dop.events.t).max() < 1e-6
    assert np.abs(dp.final_y - dop.final_y).max() < 1e-6 * max(1.0, np.abs(dp.final_y).max())


def test_an_unknown_method_is_a_clear_error_listing_the_choices():
    with pytest.raises(InputError, match=r"DP54.*DOP853"):
        IntegratorOptions(method="RK4")
    assert set(METHODS) == {"DP54", "DOP853"}


def test_the_scene_key_selects_the_method_and_refuses_unknown_ones():
    text = (
        __import__("importlib.resources").resources.files("chaosmeas") / "scenes" / "model_a.toml"
    ).read_text()
    scene = loads_scene(text + '\n[integrator]\nmethod = "DOP853"\n')
    assert scene.integrator_options().method == "DOP853"
    with pytest.raises(SceneError, match="DP54"):
        loads_scene(text + '\n[integrator]\nmethod = "RK45"\n')


def test_cli_integrator_option(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", "model_a", "--duration", "20", "--integrator", "DOP853",
                 "--out", str(out)]) == 0  # fmt: skip
    assert out.exists()
    capsys.readouterr()
    assert main(["simulate", "model_a", "--duration", "20", "--integrator", "RK4",
                 "--out", str(out)]) == 2  # fmt: skip
    assert "DOP853" in capsys.readouterr().err


def test_every_compiled_function_of_the_engine_is_guarded_against_stale_callers():
    """numba stamps a cache with its own file only: a callee such as
    observe.record_interval, cached with an older integrator.dense_value, would run the
    5-row interpolant on DOP853's 8 rows (sample errors of 1e-8 were measured so). Every
    compiled function of the engine's modules carries the sources fingerprint."""
    from pathlib import Path

    from chaosmeas.sim import bernstein, dop853, dynamics, engine, events, integrator, observe
    from chaosmeas.sim.models import friction

    guarded = 0
    for module in (engine, dynamics, events, integrator, dop853, bernstein, observe, friction):
        for value in vars(module).values():
            cache_file = getattr(getattr(value, "_cache", None), "_cache_file", None)
            if getattr(value, "__module__", None) != module.__name__ or cache_file is None:
                continue
            assert Path(str(cache_file._index_path) + ".sources").exists(), value
            guarded += 1
    if guarded == 0:
        pytest.skip("numba keeps no on-disk cache here")
    assert guarded > 30


def test_lyapunov_takes_the_integrator_option(capsys):
    # the tangent runs inside the engine's step loop with the engine's method
    # (sim/tangent.py): both methods give lambda1, an unknown one is refused
    argv = ["lyapunov", "model_a", "--periods", "20", "--transient", "5", "--blocks", "2"]
    for method in ("DP54", "DOP853"):
        assert main([*argv, "--integrator", method]) == 0
        assert "lambda" in capsys.readouterr().out.lower()
    assert main([*argv, "--integrator", "RK4"]) == 2
    assert "RK4" in capsys.readouterr().err
