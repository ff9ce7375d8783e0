"""Lyapunov exponents of the stick-slip models: variational equations, saltation matrices,
Benettin spectrum, and the two independent checks of issue 5."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from chaosmeas.sim.breakaway_map import breakaway_state, exact_map_exponent
from chaosmeas.sim.engine import IntegratorOptions, contact_reactions, simulate
from chaosmeas.sim.lyapunov import lyapunov_spectrum
from chaosmeas.sim.models.friction import PAPER_LAW_II, LawI
from chaosmeas.sim.models.paper import model_a, model_b
from chaosmeas.sim.variational import jacobian, saltation_matrix, vector_field

TIGHT = IntegratorOptions(rtol=1e-12, atol=1e-14, event_tol=1e-13)


def _model_a(eta: float):
    return model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=eta)


def _model_b(D: float):
    return model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, D, 1.0, PAPER_LAW_II)


# ---------------------------------------------------------------------------------------
# variational equations


@pytest.mark.parametrize(
    ("model", "y", "modes"),
    [
        (_model_a(2.1), [0.3, -0.4], [-1]),
        (_model_b(0.05), [0.2, 0.3, -0.5, 1.7], [-1, 1]),
        (_model_b(0.05), [0.2, 0.3, -0.5, 1.0], [-1, 0]),
    ],
)
def test_jacobian_matches_finite_differences_of_the_vector_field(model, y, modes):
    y = np.array(y, dtype=float)
    jac = jacobian(model, y, modes)
    step = 1e-6
    numeric = np.empty_like(jac)
    for c in range(y.size):
        up, down = y.copy(), y.copy()
        up[c] += step
        down[c] -= step
        numeric[:, c] = (
            vector_field(model, 0.7, up, modes) - vector_field(model, 0.7, down, modes)
        ) / (2 * step)
    np.testing.assert_allclose(jac, numeric, atol=1e-7)


def test_falling_friction_gives_negative_damping_in_the_jacobian():
    # sliding equilibrium of model A: the belt slides under the resting block, v_r = -v0;
    # law II falls there, so d x2'/d x2 > 0 (eigenvalues with positive real part)
    jac = jacobian(_model_a(2.1), [0.0, 0.0], [-1])
    assert jac[1, 1] > 0
    assert np.all(np.linalg.eigvals(jac).real > 0)


def test_stick_saltation_projects_onto_the_constraint():
    # slip -> stick of model A at belt speed (x2 = v0/omega0, reaction within mu0 F_N):
    # the stick field keeps x2 fixed (n^T f+ = 0), so n^T S = 0 and S has rank 1, the
    # velocity direction is lost
    model = _model_a(2.1)
    y = np.array([0.0, model.belt_velocity])
    assert abs(contact_reactions(model, 0.0, y, [0])[0]) < model.static_bound[0]
    sal = saltation_matrix(model, 0.0, y, [-1], [0])
    np.testing.assert_allclose(np.array([0.0, 1.0]) @ sal, 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(sal, tol=1e-9) == 1


def _slip_tangent(model, t_a, y_a, t_b, mode):
    """d y(t_b) / d y(t_a) in one slip mode, by scipy's solve_ivp on the variational
    equations built from :func:`jacobian` (an integrator independent of the engine)."""
    from scipy.integrate import solve_ivp

    n = y_a.size

    def rhs(t, z):
        y = z[:n]
        phi = z[n:].reshape(n, n)
        return np.concatenate(
            [vector_field(model, t, y, [mode]), (jacobian(model, y, [mode]) @ phi).ravel()]
        )

    z0 = np.concatenate([y_a, np.eye(n).ravel()])
    sol = solve_ivp(rhs, (t_a, t_b), z0, rtol=1e-11, atol=1e-13, method="DOP853")
    return sol.y[n:, -1].reshape(n, n)


def test_breakaway_saltation_with_moving_surface_matches_the_engine_flow():
    """Stick -> slip of the forced model A with law I (mu jumps from mu0 to mu, so
    f+ != f-). The surface |lambda(t, y)| = mu0 F_N moves with the forcing: S needs the
    dh/dt term. Check d y(t_e)/d x1(t_s) across the breakaway against central
    differences of the event-driven engine's flow."""
    model = model_a(1.0, 10.0, 1.0, LawI(mu0=0.4, mu=0.23), u0=0.5, eta=2.1)
    t_b = 1.234
    y_b = breakaway_state(model, t_b)
    np.testing.assert_allclose(
        contact_reactions(model, t_b, y_b, [0]), model.static_bound, rtol=1e-12
    )
    t_s, t_e = t_b - 0.05, t_b + 0.4
    y_s = y_b - np.array([0.05 * model.belt_velocity, 0.0])  # stuck, moving with the belt
    eps = 1e-6
    ends = [
        simulate(model, y_s + np.array([d, 0.0]), t_e, t0=t_s, options=TIGHT).final_y
        for d in (eps, -eps)
    ]
    numeric = (ends[0] - ends[1]) / (2 * eps)
    sal = saltation_matrix(model, t_b, y_b, [0], [-1])
    phi = _slip_tangent(model, t_b, y_b, t_e, -1)
    # in stick the x1 perturbation is carried unchanged up to the breakaway
    np.testing.assert_allclose(phi @ sal @ np.array([1.0, 0.0]), numeric, rtol=1e-5)
    # without dh/dt the same comparison fails: the test sees the moving surface
    f_minus = vector_field(model, t_b, y_b, [0])
    f_plus = vector_field(model, t_b, y_b, [-1])
    normal = np.array([-1.0, 0.0])  # h = mu0 F_N - lambda, d lambda / d x1 = 1
    static = np.eye(2) + np.outer(f_plus - f_minus, normal) / (normal @ f_minus)
    wrong = phi @ static @ np.array([1.0, 0.0])
    assert np.max(np.abs(wrong - numeric)) > 1e3 * np.max(np.abs(phi @ sal[:, 0] - numeric))


# ---------------------------------------------------------------------------------------
# check (1): model A's exact breakaway map


@pytest.mark.parametrize("method", ["DP54", "DOP853"])
@pytest.mark.parametrize("eta", [0.93, 2.1])
def test_saltation_lambda1_equals_exact_breakaway_map_exponent(eta, method):
    """Every cycle of model A sticks (checked below), so the dynamics are the 1-D map of
    the breakaway time. Between two breakaways t_0 and t_N the tangent vector (along x1,
    the only direction left after a stick) grows by prod F'(t_j) * c_N / c_0, where
    c = |d lambda/dt| = |w_belt + u0 eta sin(eta t)| converts a shift of the breakaway time
    into a shift of x1. So lambda1 * T = sum log|F'| + log(c_N / c_0) exactly. With either
    engine method (map and tangent alike)."""
    model = _model_a(eta)
    period = 2 * math.pi / eta
    tight = dataclasses.replace(TIGHT, method=method)
    warm = simulate(model, [0.0, 1.0], 600 * period, options=tight)
    stuck_per_cycle = np.diff(warm.events.stick_onsets(0))
    breakaways = warm.events.breakaways(0)
    assert stuck_per_cycle.size > 100 and breakaways.size > 100  # it keeps sticking
    t0 = float(breakaways[-1])
    exact = exact_map_exponent(model, t0, 60, options=tight)
    t_n = exact.times[-1]
    spectrum = lyapunov_spectrum(
        model, breakaway_state(model, t0), periods=(t_n - t0) / period, transient_periods=0,
        options=tight, t0=t0, n_blocks=4,
    )  # fmt: skip
    assert math.isinf(spectrum.exponents[1]) and spectrum.exponents[1] < 0

    def c(t):
        return abs(model.belt_velocity + 0.5 * eta * math.sin(eta * t))

    expected = exact.log_slopes.sum() + math.log(c(t_n) / c(t0))
    # measured: 1.7e-7 relative at both eta (the finite differences of F' are the floor,
    # see docs/accuracy_vs_time.md, Lyapunov section)
    assert spectrum.lambda1 * spectrum.duration == pytest.approx(expected, rel=2e-6)


# ---------------------------------------------------------------------------------------
# spectrum properties


def test_minus_infinity_is_reported_as_null_with_a_note():
    spectrum = lyapunov_spectrum(_model_a(2.1), [0.0, 1.0], periods=40, transient_periods=20)
    data = json.loads(json.dumps(spectrum.to_dict()))
    assert data["exponents"][1] is None
    assert data["unit"] == "per unit nondimensional time"
    assert any("minus infinity" in note for note in data["notes"])
    assert data["lambda1"] == pytest.approx(spectrum.exponents[0])


def test_autonomous_model_b_has_a_trivial_zero_exponent_and_the_rest_is_lambda1():
    spectrum = lyapunov_spectrum(_model_b(0.1), [0.0, 1.0, 0.0, 1.0], periods=200,
                                 transient_periods=200)  # fmt: skip
    trivial = spectrum.exponents[0]
    assert abs(trivial) < 1e-3  # log|f(end)|/|f(start)| / T: bounded/T
    assert spectrum.lambda1 == spectrum.exponents[1] < 0
    assert spectrum.classification == "periodic"
    assert sum(math.isinf(e) for e in spectrum.exponents) >= 1


# ---------------------------------------------------------------------------------------
# check (2): divergence of two nearby trajectories


def test_divergence_of_nearby_trajectories_agrees_with_lambda1_on_a_chaotic_orbit():
    """Model B at D = 0.04 is chaotic (lambda1 ~ +0.018 in benchmarks/lyapunov_scan.py at
    transients of 300..10000 periods, both tolerances). Pairs of trajectories started
    1e-9 apart and integrated separately by the engine separate as exp(lambda1 t): the
    mean log distance over pairs, fitted where it lies between 1e-7 (above integration
    error) and 1e-3 (well below the attractor's size), has slope lambda1 within the two
    estimates' errors. lambda1 over 1200 periods (0.0178 +- 0.0025 on main, 0.0190 +-
    0.0031 with the bounded stuck releases): over 300 periods its estimate depends on the
    orbit's realisation by about its uncertainty (0.0169 +- 0.0056 on main, 0.0151 +-
    0.0042 once release times moved by 4e-14, which the chaos amplifies), while the pairs'
    slope stays at 0.024."""
    model = _model_b(0.04)
    spectrum = lyapunov_spectrum(model, [0.0, 1.0, 0.0, 1.0], periods=1200,
                                 transient_periods=100, options=TIGHT)  # fmt: skip
    assert spectrum.classification == "chaotic"
    warm = simulate(model, [0.0, 1.0, 0.0, 1.0], 200 * 2 * math.pi, options=TIGHT)
    y, t0 = warm.final_y, warm.final_t
    span, logs, slopes = 700.0, [], []
    for _ in range(8):
        a = simulate(model, y, t0 + span, t0=t0, options=TIGHT, sample_rate=1.0)
        b = simulate(model, y + np.array([1e-9, 0, 0, 0]), t0 + span, t0=t0, options=TIGHT,
                     sample_rate=1.0)  # fmt: skip
        log_d = np.log(np.linalg.norm(a.y - b.y, axis=1))
        t = a.t - t0
        fit = (log_d > math.log(1e-7)) & (log_d < math.log(1e-3))
        slopes.append(np.polyfit(t[fit], log_d[fit], 1)[0])
        logs.append(log_d)
        y, t0 = a.final_y, a.final_t
    mean = np.mean(logs, axis=0)
    fit = (mean > math.log(1e-7)) & (mean < math.log(1e-3))
    assert fit.sum() > 200  # a long linear stretch: this is exponential separation
    slope = np.polyfit(t[fit], mean[fit], 1)[0]
    pair_error = 2 * np.std(slopes, ddof=1) / math.sqrt(len(slopes))
    assert slope > 0
    assert abs(slope - spectrum.lambda1) <= spectrum.uncertainty + pair_error


# ---------------------------------------------------------------------------------------
# command line


def test_cli_json_carries_null_for_minus_infinity_and_refuses_eq19_at_resonance(tmp_path, capsys):
    from chaosmeas.cli import main

    out = tmp_path / "lyap.json"
    code = main(["lyapunov", "model_a", "--periods", "30", "--transient", "30",
                 "--json", str(out)])  # fmt: skip
    assert code == 0
    data = json.loads(out.read_text())
    assert data["exponents"][1] is None and data["lambda1"] == data["exponents"][0]
    assert data["classification"] in ("periodic", "quasi-periodic", "chaotic")
    assert data["unit"] == "per unit nondimensional time"
    capsys.readouterr()
    scene = tmp_path / "law1.toml"
    scene.write_text(
        'model = "A"\n[friction]\nlaw = "I"\nmu0 = 0.4\nmu = 0.23\n'
        "[parameters]\nv0 = 1.0\nFN_over_c = 10.0\nomega0 = 1.0\n"
        "[excitation]\nu0 = 0.05\neta = 1.0\n[initial]\nx1 = 0.0\nx2 = 1.0\n"
    )
    assert main(["lyapunov", str(scene), "--method", "eq19"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "resonance" in err[0]
