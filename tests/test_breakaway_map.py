"""Model A's breakaway maps: the exact one (engine) and the paper's eq. (19) for law I."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from chaosmeas.errors import InputError
from chaosmeas.sim.breakaway_map import (
    Eq19Parameters,
    breakaway_return,
    check_eq19,
    eq19_exponent,
    eq19_iterates,
    eq19_parameters,
)
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.models.friction import PAPER_LAW_II, LawI
from chaosmeas.sim.models.paper import model_a

TIGHT = IntegratorOptions(rtol=1e-12, atol=1e-14, event_tol=1e-13)
LAW_I = LawI(mu0=0.4, mu=0.23)  # figure 3c


def test_eq19_without_excitation_is_the_law_I_limit_cycle():
    """U_0 = 0: eq. (19) has no approximation left; its cycle, stick 2 X_0 plus slip
    pi + 2 arctan(1/X_0) (eq. 18, figure 4), must be the engine's limit-cycle period."""
    model = model_a(1.0, 10.0, 1.0, LAW_I)  # autonomous: no [excitation]
    run = simulate(model, [0.0, 1.0], 200.0, options=TIGHT)
    period_engine = np.diff(run.events.breakaways(0))[-5:]
    x0 = (0.4 - 0.23) * 10.0
    taus, xs, _ = eq19_iterates(Eq19Parameters(X0=x0, U0=0.0, eta=2.0), 0.0, 5)
    np.testing.assert_allclose(np.diff(taus), period_engine, rtol=1e-9)
    np.testing.assert_allclose(xs, x0)


def test_eq19_slopes_are_the_derivative_of_the_map():
    params = Eq19Parameters(X0=1.7, U0=0.3, eta=2.1)
    taus, _, logs = eq19_iterates(params, 0.4, 6)
    step = 1e-6
    for tau, log_slope in zip(taus[:-1], logs):
        up = eq19_iterates(params, tau + step, 1)[0][1]
        down = eq19_iterates(params, tau - step, 1)[0][1]
        assert math.log(abs(up - down) / (2 * step)) == pytest.approx(log_slope, abs=1e-6)


@pytest.mark.parametrize("method", ["DP54", "DOP853"])
def test_eq19_error_against_the_full_simulation_is_first_order_in_u0(method):
    """eq. (19) drops the forced slip response (order u0): halving u0 halves the error
    of the next breakaway time against the exact map (of either engine method)."""
    phases = np.linspace(0.0, 2 * math.pi / 2.1, 5)[:-1]
    tight = dataclasses.replace(TIGHT, method=method)
    errors = []
    for u0 in (0.1, 0.05):
        model = model_a(1.0, 10.0, 1.0, LAW_I, u0=u0, eta=2.1)
        params = eq19_parameters(model)
        diff = [
            breakaway_return(model, t, tight) - eq19_iterates(params, t, 1)[0][1] for t in phases
        ]
        errors.append(np.max(np.abs(diff)))
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.15)


def test_exact_map_commutes_with_the_forcing_period():
    # F(t + T) = F(t) + T: the engine takes the forcing phase from absolute time
    model = model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.5, eta=2.1625)
    period = 2 * math.pi / model.eta
    t = 0.37
    assert breakaway_return(model, t + 50 * period, TIGHT) - 50 * period == pytest.approx(
        breakaway_return(model, t, TIGHT), abs=1e-8
    )


def test_eq19_refuses_the_resonance_instead_of_returning_nan():
    model = model_a(1.0, 10.0, 1.0, LAW_I, u0=0.05, eta=1.0)
    with pytest.raises(InputError, match="resonance"):
        eq19_exponent(model, n_iterations=10)


def test_eq19_refuses_where_its_assumptions_fail():
    with pytest.raises(InputError, match="u0"):
        check_eq19(Eq19Parameters(X0=1.7, U0=0.5, eta=1.2))
    with pytest.raises(InputError, match="law I"):
        eq19_parameters(model_a(1.0, 10.0, 1.0, PAPER_LAW_II, u0=0.05, eta=2.1))
