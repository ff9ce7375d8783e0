"""Modal surrogates of beam C and plate D: modes, orthonormality, stick constraint."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import simpson

from chaosmeas.errors import InputError
from chaosmeas.sim.engine import contact_reactions, simulate
from chaosmeas.sim.models.continuous import (
    Plate,
    SteelBeam,
    beam_c,
    beam_deflection,
    cantilever_beta_l,
    cantilever_mode_shape,
    plate_d,
    plate_modes,
)
from chaosmeas.sim.observe import stick_intervals

# ---------------------------------------------------------------------------------------
# cantilever


def test_cantilever_roots_are_the_textbook_values():
    # beta_n L of a clamped-free Euler-Bernoulli beam (e.g. Meirovitch; Blevins table 8-1)
    np.testing.assert_allclose(cantilever_beta_l(3), [1.8751, 4.6941, 7.8548], atol=5e-5)
    for b in cantilever_beta_l(6):
        assert abs(math.cos(b) * math.cosh(b) + 1.0) < 1e-9 * math.cosh(b)


def test_beam_modes_are_mass_orthonormal_and_satisfy_the_boundary_conditions():
    beam = SteelBeam()
    x = np.linspace(0.0, beam.length, 20001)
    phi = beam.mode_shapes(x, 5)
    gram = np.array([[simpson(beam.mass_per_length * a * b, x=x) for b in phi] for a in phi])
    np.testing.assert_allclose(gram, np.eye(5), atol=1e-8)
    for b in cantilever_beta_l(5):
        # clamped: W(0) = W'(0) = 0; free: bending moment W''(1) = 0
        assert abs(cantilever_mode_shape(b, np.array(0.0))) < 1e-12
        assert abs(cantilever_mode_shape(b, np.array(0.0), 1)) < 1e-12
        assert abs(cantilever_mode_shape(b, np.array(1.0), 2)) < 1e-9 * b * b


def test_beam_rayleigh_quotient_equals_the_modal_stiffness():
    # omega^2 = int EI phi''^2 dx / int rho A phi^2 dx holds exactly for an eigenfunction
    beam = SteelBeam()
    xi = np.linspace(0.0, 1.0, 20001)
    omega = beam.angular_frequencies(3)
    for b, w in zip(cantilever_beta_l(3), omega):
        curvature = cantilever_mode_shape(b, xi, 2) / beam.length**2
        shape = cantilever_mode_shape(b, xi)
        strain = simpson(beam.bending_stiffness * curvature**2, x=xi * beam.length)
        kinetic = simpson(beam.mass_per_length * shape**2, x=xi * beam.length)
        assert strain / kinetic == pytest.approx(w * w, rel=1e-7)


def test_beam_model_matrices_are_the_modal_ones():
    beam = SteelBeam()
    model = beam_c(35.0, 0.014, beam=beam)
    omega = beam.angular_frequencies(3)
    np.testing.assert_allclose(np.diag(model.stiffness), omega**2)
    np.testing.assert_allclose(np.diag(model.damping), 2 * beam.damping_ratio * omega)
    np.testing.assert_allclose(
        model.contacts[0], beam.mode_shapes([beam.contact_position], 3)[:, 0]
    )
    # a static modal deflection q = K^-1 G^T F gives the beam's flexibility at x_c; three
    # modes already hold most of the exact static compliance of a cantilever,
    # x^2 (3 L - x) / (6 E I) at x = L (load and deflection at x_c = L)
    tip = SteelBeam(contact_position=beam.length, measurement_position=beam.length)
    modal = beam_c(35.0, 0.014, beam=tip, n_modes=6)
    g = modal.contacts[0]
    compliance = g @ np.linalg.solve(modal.stiffness, g)
    exact = tip.length**3 / (3.0 * tip.bending_stiffness)
    assert compliance == pytest.approx(exact, rel=1e-3)
    assert compliance < exact  # truncation always stiffens


def test_bad_beam_input_is_refused_with_the_fix():
    with pytest.raises(InputError, match="0 < x <= L"):
        SteelBeam(contact_position=0.7)
    with pytest.raises(InputError, match="v0"):
        beam_c(35.0, 0.0)


def test_stick_holds_the_contact_at_belt_speed_within_the_static_bound():
    """One constraint G p = v0 across all modes; its multiplier stays within mu0 F_N."""
    v0 = 0.014
    model = beam_c(35.0, v0)
    g = model.contacts[0]
    y0 = np.zeros(model.n_state)
    y0[1::2] = v0 * g / (g @ g)
    run = simulate(model, y0, 0.4, sample_rate=20000.0)
    sticks = stick_intervals(run.events, 0, 0.0, run.final_t, run.initial_modes[0])
    assert len(sticks) > 5  # the regular scene is a stick-slip cycle
    inside = np.zeros(run.t.size, dtype=bool)
    for start, end in sticks:
        inside |= (run.t > start + 1e-6) & (run.t < end - 1e-6)
    assert inside.sum() > 100
    contact_velocity = run.y[inside][:, 1::2] @ g
    assert np.max(np.abs(contact_velocity - v0)) < 1e-10
    # while stuck every mode moves, so the constraint is not a trivial one-dof stick
    modal_velocity = run.y[inside][:, 1::2]
    assert np.all(np.ptp(modal_velocity, axis=0) > 0)
    reactions = np.array(
        [contact_reactions(model, t, y, [0])[0] for t, y in zip(run.t[inside], run.y[inside])]
    )
    assert np.max(np.abs(reactions)) <= model.static_bound[0] * (1 + 1e-9)
    # and the slip phases between them really slip
    w = run.y[~inside][:, 1::2] @ g
    assert np.max(np.abs(w - v0)) > 0.1 * v0


def test_beam_deflection_is_the_modal_sum():
    model = beam_c(35.0, 0.014)
    rng = np.random.default_rng(0)
    y = rng.normal(size=(4, model.n_state))
    beam = SteelBeam()
    shapes = beam.mode_shapes([0.3], 3)[:, 0]
    np.testing.assert_allclose(beam_deflection(model, y, 0.3), y[:, 0::2] @ shapes)


# ---------------------------------------------------------------------------------------
# plate


def _plate_energies(plate, mode):
    """Kinetic (per omega^2) and strain energy of W = R cos(n theta), Kirchhoff theory."""
    r = np.linspace(plate.hub_radius, plate.radius, 40001)
    n = mode.n
    R, dR, d2R = (mode.radial(plate, r, k) for k in range(3))
    cos2 = 2 * math.pi if n == 0 else math.pi
    sin2 = 0.0 if n == 0 else math.pi
    nu = plate.poisson_ratio
    laplacian = d2R + dR / r - n * n * R / r**2
    # D/2 int [(lap W)^2 - 2 (1-nu)(W_rr (W_r/r + W_tt/r^2) - (d/dr (W_t / r))^2)] dA
    gauss = d2R * (dR / r - n * n * R / r**2)
    twist = n * n * (dR / r - R / r**2) ** 2
    strain = plate.flexural_rigidity * (
        cos2 * simpson((laplacian**2 - 2 * (1 - nu) * gauss) * r, x=r)
        + sin2 * simpson(2 * (1 - nu) * twist * r, x=r)
    )
    kinetic = plate.mass_per_area * cos2 * simpson(R**2 * r, x=r)
    return kinetic, strain


def test_plate_modes_are_orthonormal_and_their_rayleigh_quotient_is_omega_squared():
    plate = Plate()
    modes = plate_modes(plate)
    for mode in modes:
        kinetic, strain = _plate_energies(plate, mode)
        assert kinetic == pytest.approx(1.0, rel=1e-6)
        assert strain / kinetic == pytest.approx(mode.angular_frequency**2, rel=1e-5)
        # clamped hub
        assert abs(mode.radial(plate, plate.hub_radius)) < 1e-8 * abs(
            mode.radial(plate, plate.radius)
        )
    # modes with the same n are orthogonal through the radial integral alone
    r = np.linspace(plate.hub_radius, plate.radius, 40001)
    by_n = {}
    for mode in modes:
        by_n.setdefault(mode.n, []).append(mode)
    pairs = [group for group in by_n.values() if len(group) == 2]
    assert pairs
    for first, second in pairs:
        product = first.radial(plate, r) * second.radial(plate, r) * r
        angular = 2 * math.pi if first.n == 0 else math.pi
        assert abs(plate.mass_per_area * angular * simpson(product, x=r)) < 1e-6


def test_plate_frequency_parameters_reproduce_the_literature_limits():
    # a vanishing hub: the centre-clamped plate's fundamental lambda^2 = 3.75 (nu = 0.3,
    # Southwell 1922), and n = 2 modes no longer feel the clamp: the free plate's 5.358
    # (Leissa 1969, table 2.10, nu = 0.3)
    plate = Plate(hub_radius=1.5e-4, poisson_ratio=0.3)
    parameters = {(m.n, m.s): m.frequency_parameter for m in plate_modes(plate)}
    assert parameters[(0, 0)] == pytest.approx(3.75, rel=2e-3)
    assert parameters[(2, 0)] == pytest.approx(5.358, rel=2e-3)


def test_plate_model_couples_every_mode_at_the_rim():
    plate = Plate()
    model = plate_d(30.0, 0.05, plate=plate)
    modes = plate_modes(plate)[:4]
    np.testing.assert_allclose(
        np.sqrt(np.diag(model.stiffness)), [m.angular_frequency for m in modes]
    )
    assert np.all(np.abs(model.contacts[0]) > 0)
