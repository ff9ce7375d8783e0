"""Model construction and the sign convention of eqs. (9)/(11) (Popp & Stelter 1990)."""

import numpy as np
import pytest

from chaosmeas.errors import SceneError
from chaosmeas.sim.dynamics import kernel_model
from chaosmeas.sim.dynamics import rhs as _rhs
from chaosmeas.sim.dynamics import stuck_mask as _stuck_mask
from chaosmeas.sim.models.friction import PAPER_LAW_II, LawI, friction_derivative
from chaosmeas.sim.models.paper import model_a, model_b, violin_model
from chaosmeas.sim.models.registry import replace_parameter


def _vector_field(model, y, modes, t=0.0):
    mdl = kernel_model(model)
    n, k = model.n_dof, model.n_contacts
    dy = np.empty(2 * n)
    modes = np.asarray(modes, dtype=np.int64)
    _rhs(mdl, t, np.asarray(y, float), modes, _stuck_mask(modes), np.empty(n), np.empty(k),
         np.empty(k), dy)  # fmt: skip
    return dy


def _jacobian(model, modes, eps=1e-7):
    n_state = model.n_state
    jac = np.empty((n_state, n_state))
    for i in range(n_state):
        e = np.zeros(n_state)
        e[i] = eps
        jac[:, i] = (_vector_field(model, e, modes) - _vector_field(model, -e, modes)) / (2 * eps)
    return jac


@pytest.mark.parametrize(
    "model",
    [
        model_a(1.0, 10.0, 1.0, PAPER_LAW_II),
        model_b(1.0, 20.0, 20.0, 2.0, 2.5, 1.0, 0.1, 1.0, PAPER_LAW_II),
    ],
    ids=["A", "B"],
)
def test_sliding_equilibrium_is_the_origin_and_unstable(model):
    """With the sign of eqs. (1)-(2), x = 0 (block at rest, belt sliding under it) is an
    equilibrium of the shifted equations and the falling characteristic makes it unstable.
    The printed sign of eqs. (9)/(11) would make the same equilibrium stable."""
    modes = -np.ones(model.n_contacts)
    np.testing.assert_allclose(_vector_field(model, np.zeros(model.n_state), modes), 0, atol=1e-12)
    eigenvalues = np.linalg.eigvals(_jacobian(model, modes))
    assert eigenvalues.real.max() > 0.01
    # linear theory: the friction slope enters as a damping -N omega mu'(-v0) per contact
    slope = model.velocity_scale * friction_derivative(model.friction, -model.v0)
    negative_damping = np.diag(model.normal_load * slope)
    minv = np.linalg.inv(model.mass)
    n = model.n_dof
    expected = np.zeros((2 * n, 2 * n))
    expected[0::2, 1::2] = np.eye(n)
    expected[1::2, 0::2] = -minv @ model.stiffness
    expected[1::2, 1::2] = -minv @ (model.damping - negative_damping)
    np.testing.assert_allclose(_jacobian(model, modes), expected, atol=1e-6)
    printed = expected.copy()
    printed[1::2, 1::2] = -minv @ (model.damping + negative_damping)
    assert np.linalg.eigvals(printed).real.max() < 0


def test_model_a_forcing_enters_as_u0_cos_eta_t():
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    t = 0.7
    dy = _vector_field(model, np.zeros(2), [-1], t=t)
    assert dy[1] == pytest.approx(0.5 * np.cos(2.1 * t), abs=1e-14)


def test_model_b_matrices_are_eq_11():
    m = model_b(1.0, 20.0, 20.0, kappa=2.0, gamma=2.5, delta=1.0, D=0.1, omega2=1.0,
                friction=PAPER_LAW_II)  # fmt: skip
    y = np.array([0.3, -0.2, -0.1, 0.4])
    dy = _vector_field(m, y, [-1, -1])
    x1, x2, x3, x4 = y
    fr = [m.friction_offset_force[0], 0.0]
    # friction bracket [F_R(v_r) - F_R(-v0)]/c2 per mass, computed from law II directly
    for j, v in enumerate((x2, x4)):
        v_r = m.velocity_scale * v - m.v0
        mu = (0.4 - 0.1) / (1 + 1.42 * abs(v_r)) + 0.1 + 0.01 * v_r**2
        fr[j] = mu * 20.0 - m.friction_offset_force[j]
    gamma, kappa, D, delta = 2.5, 2.0, 0.1, 1.0
    expected2 = (-(1 + kappa) * x1 - 2 * D * (1 + delta) * x2 + x3 + 2 * D * x4 + fr[0]) / gamma
    expected4 = x1 + 2 * D * x2 - x3 - 2 * D * x4 + fr[1]
    np.testing.assert_allclose(dy, [x2, expected2, x4, expected4], rtol=1e-12)


def test_violin_has_no_phase_variable_and_law_i_offset_is_x_s():
    model = violin_model(1.0, 10.0, 1.0, LawI(0.4, 0.23))
    assert not model.forced and model.eta is None
    np.testing.assert_allclose(model.friction_offset_force, [2.3])
    np.testing.assert_allclose(model.static_bound, [4.0])


def test_replace_parameter_rebuilds_and_rejects_unknown_names():
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1)
    other = replace_parameter(model, "eta", 1.3)
    assert other.eta == 1.3 and model.eta == 2.1
    assert replace_parameter(model, "lambda", 3.0).friction.lam == 3.0
    with pytest.raises(SceneError, match="'kappa'"):
        replace_parameter(model, "kappa", 1.0)
    with pytest.raises(SceneError, match="'omega0'"):
        model_a(1.0, 10.0, -1.0, PAPER_LAW_II)


def test_registry_names_every_model_and_sweeps_the_structures_too():
    """One registry (chaosmeas.sim.models.registry): every error lists all five models, and
    a beam or plate can be rebuilt with one parameter changed, like the paper's models."""
    from chaosmeas.sim.models.registry import model_names
    from chaosmeas.sim.scene import load_scene, loads_scene

    assert model_names() == ("violin", "A", "B", "beam_C", "plate_D")
    with pytest.raises(SceneError) as refused:
        loads_scene('model = "beam_c"\n')
    message = str(refused.value)
    assert "did you mean 'beam_C'" in message
    assert all(f'"{name}"' in message for name in model_names())
    with pytest.raises(SceneError, match='"plate_D"'):
        loads_scene("[friction]\n")
    beam = load_scene("beam_c_regular").build_model()
    heavier = replace_parameter(beam, "FN", 50.0)
    assert heavier.name == "beam_C" and heavier.parameters["FN"] == 50.0
    assert heavier.parameters["v0"] == beam.parameters["v0"]
    plate = replace_parameter(load_scene("plate_d_rim").build_model(), "mu0", 0.5)
    assert plate.friction.mu0 == 0.5
