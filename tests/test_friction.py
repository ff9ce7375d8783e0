"""Friction characteristics of figure 3 (Popp & Stelter 1990, eq. 2 and laws I/II)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chaosmeas.errors import SceneError
from chaosmeas.sim.models.friction import (
    PAPER_LAW_II,
    LawI,
    LawII,
    friction_coefficient,
    friction_derivative,
    friction_force,
    mu_slip_bounds,
)


def test_law_ii_is_continuous_at_zero_and_falls_then_rises():
    """Law II starts at mu0 for v_r -> 0, falls (the negative damping of the stick-slip
    mechanism) and rises again through alpha v_r^2 past its minimum sqrt-ish speed."""
    law = PAPER_LAW_II
    small = friction_coefficient(law, np.array([1e-12, -1e-12]))
    np.testing.assert_allclose(small, law.mu0, rtol=1e-10)
    speeds = np.linspace(0.01, 20.0, 2000)
    mu = friction_coefficient(law, speeds)
    i_min = int(np.argmin(mu))
    assert 0 < i_min < speeds.size - 1
    assert np.all(np.diff(mu[: i_min + 1]) < 0) and np.all(np.diff(mu[i_min:]) > 0)
    # the minimum of (mu0-mu1)/(1+lam s) + alpha s^2 solves 2 alpha s (1+lam s)^2 = (mu0-mu1) lam
    s = speeds[i_min]
    residual = 2 * law.alpha * s * (1 + law.lam * s) ** 2 - (law.mu0 - law.mu1) * law.lam
    assert abs(residual) < 0.02 * (law.mu0 - law.mu1) * law.lam


def test_law_i_jumps_from_static_to_kinetic():
    law = LawI(mu0=0.4, mu=0.23)
    assert friction_coefficient(law, 0.0) == 0.4
    np.testing.assert_array_equal(friction_coefficient(law, np.array([-3.0, 1e-15, 7.0])), 0.23)


def test_friction_force_opposes_relative_velocity_and_is_a_reaction_at_rest():
    """Eq. (2): F_R = -mu F_N sgn(v_r); the belt drags a slower block forward (v_r < 0)."""
    law = PAPER_LAW_II
    forces = friction_force(law, np.array([-0.5, 0.5]), normal_force=10.0)
    assert forces[0] > 0 > forces[1]
    np.testing.assert_allclose(forces[0], -forces[1])
    assert np.isnan(friction_force(law, 0.0, 10.0))


@settings(max_examples=60, deadline=None)
@given(v=st.floats(min_value=1e-3, max_value=30.0), negative=st.booleans())
def test_derivative_matches_finite_difference(v, negative):
    law = LawII(mu0=0.4, mu1=0.1, lam=99.4, alpha=0.7)
    v = -v if negative else v
    h = 1e-6 * max(abs(v), 1e-2)
    numeric = (friction_coefficient(law, v + h) - friction_coefficient(law, v - h)) / (2 * h)
    analytic = friction_derivative(law, v)
    assert analytic == pytest.approx(numeric, rel=1e-5, abs=1e-7)


@pytest.mark.parametrize(
    ("build", "key"),
    [
        (lambda: LawI(mu0=0.2, mu=0.3), "'mu'"),
        (lambda: LawI(mu0=-0.1, mu=0.0), "'mu0'"),
        (lambda: LawII(mu0=0.4, mu1=0.5, lam=1.0, alpha=0.0), "'mu1'"),
        (lambda: LawII(mu0=0.4, mu1=0.1, lam=-1.0, alpha=0.0), "'lambda'"),
        (lambda: LawII(mu0=0.4, mu1=0.1, lam=1.0, alpha=float("nan")), "'alpha'"),
    ],
)
def test_invalid_laws_name_the_key(build, key):
    with pytest.raises(SceneError, match=key):
        build()


@settings(max_examples=100, deadline=None)
@given(
    st.floats(0.0, 100.0),
    st.floats(0.0, 1.0),
    st.floats(-0.004, 3.0),
    st.floats(0.0, 3.0),
)
def test_slip_branch_derivative_bounds_hold_on_the_interval(lam, alpha, lo, width):
    """mu_slip_bounds (used to bound a stuck contact's reaction along a step) bounds
    |mu'| and |mu''| of law II's slip branch at every speed of [lo, hi], also slightly
    below 0 (the analytic continuation); law I has none; at or beyond law II's pole
    (1 + lambda lo <= 0) the bounds are infinite."""
    law = LawII(0.4, 0.1, lam, alpha)
    hi = lo + width
    m1, m2 = mu_slip_bounds(law.code, law.params, lo, hi)
    if 1.0 + lam * lo <= 0.0:
        assert m1 == m2 == np.inf
        return
    speed = np.linspace(lo, hi, 2001)
    drop = law.mu0 - law.mu1
    d1 = -drop * lam / (1.0 + lam * speed) ** 2 + 2.0 * alpha * speed
    d2 = 2.0 * drop * lam**2 / (1.0 + lam * speed) ** 3 + 2.0 * alpha
    assert np.abs(d1).max() <= m1 * (1 + 1e-12)
    assert np.abs(d2).max() <= m2 * (1 + 1e-12)
    # and the first is the engine's own derivative of the branch
    np.testing.assert_allclose(friction_derivative(law, speed[speed > 0]), d1[speed > 0],
                               rtol=1e-12, atol=1e-15)  # fmt: skip
    assert mu_slip_bounds(LawI(0.4, 0.2).code, LawI(0.4, 0.2).params, lo, hi) == (0.0, 0.0)
    if lam > 0.0:
        assert mu_slip_bounds(law.code, law.params, -2.0 / lam, hi) == (np.inf, np.inf)
