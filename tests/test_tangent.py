"""The tangent flow under the engine's error control (chaosmeas.sim.tangent)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from chaosmeas.errors import InputError, SimulationError
from chaosmeas.sim.breakaway_map import breakaway_state
from chaosmeas.sim.dynamics import kernel_model, new_phase, stuck_mask, update_phase
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.lyapunov import lyapunov_spectrum
from chaosmeas.sim.models.friction import PAPER_LAW_II
from chaosmeas.sim.models.paper import model_a, model_b
from chaosmeas.sim.tangent import phase_jacobian, state_run, tangent_run
from chaosmeas.sim.variational import jacobian


def _model_a(eta: float = 2.1):
    return model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=eta)


def _model_b(D: float = 0.04):
    return model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, D, 1.0, PAPER_LAW_II)


METHODS = ("DP54", "DOP853")


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("model", "y0", "t_end"),
    [(_model_a(), [0.0, 1.0], 60.0), (_model_b(), [0.0, 1.0, 0.0, 1.0], 80.0)],
)
def test_the_state_takes_exactly_the_engines_steps(model, y0, t_end, method):
    options = IntegratorOptions(method=method)
    run = tangent_run(model, y0, t_end, [t_end / 2, t_end], options=options)
    engine = simulate(model, y0, t_end, options=options)
    assert engine.n_events > 10  # sticks, breakaways (and reversals) on the way
    np.testing.assert_array_equal(run.final_y, engine.final_y)
    assert (run.n_steps, run.n_rejected, run.n_events) == (
        engine.n_steps,
        engine.n_rejected,
        engine.n_events,
    )
    np.testing.assert_array_equal(run.final_modes, engine.final_modes)


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("model", "y0", "t_end", "section"),
    [
        # stroboscopic points after 3 dropped forcing periods, up to a target and to t_end
        (_model_a(), [0.0, 1.0], 300.0, {"section_phase": 0.7, "transient": 3}),
        (_model_a(), [0.0, 1.0], 300.0, {"section_phase": 0.7, "section_target": 20}),
        # the event section of mass 2 past the engine's first buffer (256 rows): the engine
        # grows it and resumes, the tangent driver's holds the target's rows from the start
        (_model_b(), [0.0, 1.0, 0.0, 1.0], 5000.0, {"transient": 5, "section_target": 300}),
        (_model_b(), [0.0, 1.0, 0.0, 1.0], 400.0, {"event_section_contact": 0}),
    ],
)
def test_the_state_run_is_the_engines_run_bit_for_bit(model, y0, t_end, section, method):
    """state_run (the tangent driver without columns) gives simulate's final state and
    section points exactly: a Lyapunov run's warm-up and probe take it instead of the
    engine (one compiled kernel, issue 16)."""
    options = IntegratorOptions(method=method)
    engine = simulate(model, y0, t_end, options=options, log_events=False, **section)
    run = state_run(model, y0, t_end, options=options, **section)
    assert engine.section_t.size >= 20
    np.testing.assert_array_equal(run.section_t, engine.section_t)
    np.testing.assert_array_equal(run.section_y, engine.section_y)
    np.testing.assert_array_equal(run.final_y, engine.final_y)
    np.testing.assert_array_equal(run.final_modes, engine.final_modes)
    assert (run.final_t, run.status, run.section_kind, run.section_contact) == (
        engine.final_t,
        engine.status,
        engine.section_kind,
        engine.section_contact,
    )
    assert (run.n_steps, run.n_rejected, run.n_events) == (
        engine.n_steps,
        engine.n_rejected,
        engine.n_events,
    )


def test_a_state_run_keeps_no_event_log_and_leaves_failures_to_the_engine():
    with pytest.raises(InputError, match="no event log"):
        state_run(_model_a(), [0.0, 1.0], 10.0, log_events=True)
    with pytest.raises(SimulationError, match="max_steps"):
        state_run(_model_a(), [0.3, -0.4], 50.0, options=IntegratorOptions(max_steps=10))


@pytest.mark.parametrize(
    ("model", "y", "modes"),
    [
        (_model_a(), [0.3, -0.4], [-1]),
        (_model_a(), [0.3, 1.4], [1]),
        (_model_b(0.05), [0.2, 0.3, -0.5, 1.7], [-1, 1]),
        (_model_b(0.05), [0.2, 0.3, -0.5, 1.0], [-1, 0]),
        (_model_b(0.05), [0.2, 1.0, -0.5, 0.4], [0, -1]),
    ],
)
def test_phase_jacobian_is_the_variational_jacobian(model, y, modes):
    mdl = kernel_model(model)
    modes = np.array(modes, dtype=np.int64)
    y = np.array(y, dtype=float)
    phase = new_phase(model.n_dof, model.n_contacts)
    update_phase(mdl, phase, modes, stuck_mask(modes), True)
    jac = np.empty((model.n_state, model.n_state))
    phase_jacobian(
        mdl.contacts, mdl.friction_params, mdl.friction_code, mdl.v0, mdl.velocity_scale,
        phase.lin, phase.slip_dir, modes, y, jac,
    )  # fmt: skip
    np.testing.assert_allclose(jac, jacobian(model, y, modes), rtol=1e-12, atol=1e-13)


def _periodic_a_start():
    model = _model_a()
    warm = simulate(model, [0.0, 1.0], 100 * 2 * math.pi / 2.1)
    t0 = float(warm.events.breakaways(0)[-1])
    return model, breakaway_state(model, t0), t0


@pytest.mark.parametrize(
    ("method", "rtols", "first_bound", "fall"),
    [("DP54", (1e-5, 1e-7, 1e-9), 1e-4, 20.0), ("DOP853", (1e-7, 1e-9, 1e-11), 1e-6, 10.0)],
)
@pytest.mark.parametrize("tangent_error", [False, True])
def test_lambda1_error_falls_with_rtol(tangent_error, method, rtols, first_bound, fall):
    """The tangent carries the engine's accuracy: on model A's periodic orbit (eta 2.1)
    lambda1's error against the tightest run falls about as rtol does (measured, see
    benchmarks/work_precision_lyapunov.py: DP54 1e-6 at rtol 1e-6, 1e-10 at 1e-10).
    DOP853 is checked at rtol 1e-7, 1e-9 and 1e-11, two decades apart: single rtols land
    lucky or unlucky by 2x (measured over these 20 periods with the state-only control:
    1.7e-6 at rtol 1e-5, 6.0e-7 at 1e-6, 1.3e-7 at 1e-7, 8.7e-10 at 1e-8, 1.9e-9 at 1e-9,
    2.8e-10 at 1e-10, 1.0e-11 at 1e-11)."""
    model, y0, t0 = _periodic_a_start()

    def lambda1(rtol):
        options = IntegratorOptions(rtol=rtol, atol=rtol / 100, event_tol=rtol / 10, method=method)
        return lyapunov_spectrum(
            model, y0, periods=20, transient_periods=0, t0=t0, options=options, n_blocks=2,
            tangent_error=tangent_error,
        ).lambda1  # fmt: skip

    reference = lambda1(1e-12)
    errors = [abs(lambda1(rtol) - reference) for rtol in rtols]
    assert errors[0] < first_bound
    assert errors[1] < errors[0] / fall
    assert errors[2] < errors[1] / fall


@pytest.mark.parametrize(("method", "rtol"), [("DP54", 1e-8), ("DOP853", 3e-8)])
def test_tangent_error_control_costs_steps_and_agrees(method, rtol):
    """The two controls agree to the tangent's error under the state-only one: DOP853's
    larger steps leave it larger (measured log R_00 8.6e-9 relative apart over these 30
    time units, DP54 2.0e-9)."""
    model, y0, t0 = _periodic_a_start()
    options = IntegratorOptions(method=method)
    runs = [
        tangent_run(model, y0, t0 + 30.0, [t0 + 30.0], t0=t0, tangent_error=flag, options=options)
        for flag in (False, True)
    ]
    assert runs[1].n_steps > runs[0].n_steps
    np.testing.assert_allclose(runs[0].log_r, runs[1].log_r, rtol=rtol, atol=1e-9)


def test_dop853_and_dp54_give_the_same_lambda1_on_the_periodic_orbit():
    """Model A at eta = 2.1 (periodic): the two methods' tangents agree to their accuracy
    at the default tolerances (measured 2.1e-10 apart over these 60 periods; errors of
    1e-10 (DP54) and 4e-10 (DOP853) at rtol 1e-10 in benchmarks/work_precision_lyapunov.py),
    far inside the stated uncertainty (0.024 here)."""
    model, y0, t0 = _periodic_a_start()
    spectra = [
        lyapunov_spectrum(
            model,
            y0,
            periods=60,
            transient_periods=0,
            t0=t0,
            n_blocks=4,
            options=IntegratorOptions(method=method),
        )
        for method in METHODS
    ]
    assert spectra[0].lambda1 < 0
    assert abs(spectra[0].lambda1 - spectra[1].lambda1) < 1e-8
    assert abs(spectra[0].lambda1 - spectra[1].lambda1) < 1e-3 * min(s.uncertainty for s in spectra)
    assert [s.classification for s in spectra] == ["periodic", "periodic"]
    assert all(math.isinf(s.exponents[1]) for s in spectra)


def test_dop853_and_dp54_agree_on_the_chaotic_model_b_within_their_errors():
    """Model B at D = 0.04 is chaotic (lambda1 ~ +0.018): the two methods take different
    steps, so their trajectories part after a few Lyapunov times and the finite-time
    exponents differ as two realisations do; they agree within the stated uncertainties
    and both classify the orbit as chaotic, with the trivial exponent near 0."""
    model = _model_b(0.04)
    spectra = [
        lyapunov_spectrum(
            model,
            [0.0, 1.0, 0.0, 1.0],
            periods=600,
            transient_periods=100,
            options=IntegratorOptions(method=method),
        )
        for method in METHODS
    ]
    assert [s.classification for s in spectra] == ["chaotic", "chaotic"]
    assert abs(spectra[0].lambda1 - spectra[1].lambda1) <= (
        spectra[0].uncertainty + spectra[1].uncertainty
    )
    for s in spectra:
        assert abs(s.exponents[0]) < 1e-3
        assert 0.01 < s.lambda1 < 0.03


def test_sample_times_outside_the_run_are_refused():
    with pytest.raises(InputError, match="sample times"):
        tangent_run(_model_a(), [0.0, 1.0], 10.0, [5.0, 12.0])
    with pytest.raises(InputError, match="sample times"):
        tangent_run(_model_a(), [0.0, 1.0], 10.0, [6.0, 5.0])


def test_tangent_of_a_slip_phase_is_the_derivative_of_the_engines_flow():
    """From identity, Gram-Schmidt keeps column 0 along Phi e_0 and the R_ii multiply to
    |det Phi|: over a slip phase of model A (no event) exp(log R_00) = |d y(t)/d x1(0)|
    and exp(sum log R_ii) = |det d y(t)/d y(0)|, against central differences of simulate."""
    model = _model_a()
    y0 = np.array([0.3, -0.4])
    first_event = float(simulate(model, y0, 20.0).events.t[0])
    t_end = 0.9 * first_event
    run = tangent_run(model, y0, t_end, [t_end])
    assert run.n_events == 0 and t_end > 1.0
    eps = 1e-6
    phi = np.empty((2, 2))
    for c in range(2):
        step = np.zeros(2)
        step[c] = eps
        up = simulate(model, y0 + step, t_end).final_y
        down = simulate(model, y0 - step, t_end).final_y
        phi[:, c] = (up - down) / (2 * eps)
    assert math.exp(run.log_r[-1, 0]) == pytest.approx(np.linalg.norm(phi[:, 0]), rel=1e-6)
    assert math.exp(run.log_r[-1].sum()) == pytest.approx(abs(np.linalg.det(phi)), rel=1e-5)


def test_a_run_too_short_for_its_blocks_is_refused():
    with pytest.raises(InputError, match="too short"):
        lyapunov_spectrum(_model_a(), [0.0, 1.0], periods=0.01, transient_periods=0)


def test_a_stopped_run_reports_the_engines_message():
    with pytest.raises(SimulationError, match="max_steps"):
        tangent_run(_model_a(), [0.3, -0.4], 50.0, [50.0], options=IntegratorOptions(max_steps=10))
