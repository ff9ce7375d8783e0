"""One-dimensional maps of model A's breakaway phase.

Every stick collapses the velocity direction (x2 = v0/omega0 on the belt), and the block
breaks away when the reaction friction reaches the static bound, which fixes x1 by the
forcing phase alone (eq. 16: x_A = x_0 + u0 cos(Omega t_A), here in the shifted
coordinates of eq. 9). So whenever the motion keeps sticking, model A is exactly a
one-dimensional map of the breakaway time, t_{j+1} = F(t_j), with F(t + T) = F(t) + T
for the forcing period T = 2 pi/eta. Two versions:

* :func:`breakaway_return` - the exact map, by simulating model A (either friction law)
  from one breakaway to the next with the event-driven engine; its derivative by central
  finite differences gives a Lyapunov exponent independent of the saltation matrices;
* :func:`eq19_iterates` - the paper's approximate map, eq. (19), for law I when the
  excitation's effect on the slip phase is negligible (u0 small against x_A - x_s and
  v0/omega0): X_{j+1} + X_j = tau_{j+1} - tau_j - pi - 2 phi_j, tan phi_j = 1/X_j,
  X_{j+1} = X_0 + U_0 cos(eta tau_{j+1}), with X = (x_A - x_s) omega0/v0 (eq. 20).

The Lyapunov exponent of either map per unit model time is
sum_j log|F'(t_j)| / (t_N - t_0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from chaosmeas.errors import InputError, SimulationError
from chaosmeas.sim.engine import IntegratorOptions, simulate
from chaosmeas.sim.models.friction import LawI
from chaosmeas.sim.models.paper import StickSlipModel

# the next breakaway is searched after this many model-time units (the one at the start
# itself may be logged as an immediate release)
_MIN_CYCLE = 1e-6
# refuse eq. (19) when the neglected forced slip response exceeds this fraction of the
# slip amplitude or of v0/omega0 (see eq19_validity)
EQ19_MAX_RATIO = 0.25


@dataclass(frozen=True)
class MapExponent:
    """Lyapunov exponent of a 1-D breakaway map along an orbit.

    ``times`` are the breakaway times t_0..t_N (model time), ``log_slopes`` log|F'(t_j)|
    for j < N; ``exponent`` = sum(log_slopes) / (t_N - t_0), per unit model time.
    """

    times: np.ndarray
    log_slopes: np.ndarray
    exponent: float
    method: str


def _check_model_a(model: StickSlipModel) -> None:
    if model.name != "A" or not model.forced:
        raise InputError(
            f"the breakaway map needs the forced model A (got model {model.name!r}"
            f"{'' if model.forced else ' without excitation'}); use the saltation method"
        )


def breakaway_state(model: StickSlipModel, t_break: float) -> np.ndarray:
    """State (x1, x2) of model A at a breakaway at time t_break.

    The block moves with the belt (x2 = v0/omega0) and the reaction friction
    lambda = x1 + 2 zeta x2 + F_off - u0 cos(eta t) equals +mu0 F_N/c (the spring pulls
    the block back against the belt, so it falls behind it: mode -1).
    """
    _check_model_a(model)
    w = model.belt_velocity
    c = float(model.damping[0, 0])
    stiffness = float(model.stiffness[0, 0])
    drive = float(model.forcing[0]) * math.cos(model.eta * t_break)
    x1 = (model.static_bound[0] - c * w - model.friction_offset_force[0] + drive) / stiffness
    return np.array([x1, w])


def breakaway_return(
    model: StickSlipModel, t_break: float, options: IntegratorOptions | None = None
) -> float:
    """Exact return map F: the next breakaway time after a breakaway at t_break."""
    y = breakaway_state(model, t_break)
    period = 2.0 * math.pi / model.eta
    t_limit = t_break + 200.0 * period + 100.0
    run = simulate(
        model, y, t_limit, t0=t_break, options=options, event_section_contact=0,
        log_events=False, section_target=2,
    )  # fmt: skip
    later = run.section_t[run.section_t > t_break + _MIN_CYCLE]
    if later.size == 0:
        raise SimulationError(
            f"no breakaway within {t_limit - t_break:.4g} time units after t = {t_break:.9g}: "
            "the block no longer sticks, so the motion is not a breakaway map"
        )
    return float(later[0])


def exact_map_exponent(
    model: StickSlipModel,
    t_break: float,
    n_iterations: int,
    *,
    options: IntegratorOptions | None = None,
    step: float = 1e-5,
) -> MapExponent:
    """Lyapunov exponent of the exact breakaway map from a breakaway at t_break.

    F'(t_j) by central differences (F(t_j + step) - F(t_j - step)) / (2 step); each
    F is a full event-driven simulation of one stick-slip cycle, so use tight tolerances
    (the default rtol 1e-10 gives F to ~1e-10 and F' to ~1e-5 relative for step 1e-5).
    """
    if n_iterations < 1:
        raise InputError(f"n_iterations = {n_iterations}: need at least one iteration")
    times = np.empty(n_iterations + 1)
    logs = np.empty(n_iterations)
    times[0] = t_break
    for j in range(n_iterations):
        t = times[j]
        times[j + 1] = breakaway_return(model, t, options)
        up = breakaway_return(model, t + step, options)
        down = breakaway_return(model, t - step, options)
        logs[j] = math.log(abs(up - down) / (2.0 * step))
    return MapExponent(
        times=times,
        log_slopes=logs,
        exponent=float(logs.sum() / (times[-1] - times[0])),
        method="exact breakaway map, finite differences",
    )


# ---------------------------------------------------------------------------------------
# eq. (19), law I


@dataclass(frozen=True)
class Eq19Parameters:
    """Non-dimensional parameters of eq. (19)-(20): X_0, U_0, eta."""

    X0: float
    U0: float
    eta: float


def eq19_parameters(model: StickSlipModel) -> Eq19Parameters:
    """X_0 = (x_0 - x_s) omega0/v0 = (mu0 - mu) F_N/c omega0/v0 and U_0 = u0 omega0/v0.

    In model A's time tau = omega0 t and state units, v0/omega0 is the belt velocity
    w_belt, so X_0 = (mu0 - mu) (F_N/c) / w_belt and U_0 = u0 / w_belt.
    """
    _check_model_a(model)
    if not isinstance(model.friction, LawI):
        raise InputError(
            "eq. (19) holds for friction law I (constant kinetic mu); this scene uses "
            f"{type(model.friction).__name__}: use the saltation method instead"
        )
    if float(model.damping[0, 0]) != 0.0:
        raise InputError("eq. (19) assumes no viscous damping; remove [damping] or use saltation")
    w = model.belt_velocity
    if w <= 0:
        raise InputError("eq. (19) needs a belt moving forward (v0 > 0)")
    law = model.friction
    x0_minus_xs = (law.mu0 - law.mu) * model.normal_load[0]
    return Eq19Parameters(
        X0=float(x0_minus_xs / w), U0=float(model.forcing[0] / w), eta=float(model.eta)
    )


def eq19_validity(params: Eq19Parameters) -> float:
    """Size of what eq. (19) neglects, relative to what it keeps.

    In slip the excitation drives a forced response u0 V cos(Omega t), V = 1/(1 - eta^2)
    (eq. 13-14), with velocity amplitude eta |V| u0; eq. (19) drops both. That is fair
    when they are small against the slip amplitude (X >= X_0 - U_0, eq. 21) and the belt
    speed (1 in these units). Returns max(1, eta) |V| U_0 / min(X_0 - U_0, 1): infinite
    at the resonance eta = 1, where :func:`check_eq19` refuses. Measured (tests): the map's
    breakaway times then differ from the full simulation's by about 3 times this ratio,
    to first order in U_0.
    """
    detuning = abs(1.0 - params.eta**2)
    scale = min(params.X0 - params.U0, 1.0)
    if scale <= 0.0 or detuning == 0.0:
        return math.inf
    return max(1.0, params.eta) * params.U0 / detuning / scale


def check_eq19(params: Eq19Parameters, max_ratio: float = EQ19_MAX_RATIO) -> float:
    """Raise InputError unless eq. (19)'s assumptions hold (ratio <= max_ratio)."""
    ratio = eq19_validity(params)
    if abs(1.0 - params.eta**2) == 0.0:
        raise InputError(
            "eta = 1 is the resonance of the slipping oscillator: the forced slip response "
            "V u0 with V = 1/(1 - eta^2) (eq. 14) is unbounded, which eq. (19) neglects; "
            "use the full simulation (method 'saltation')"
        )
    if params.X0 - params.U0 <= 0.0:
        raise InputError(
            f"U_0 = {params.U0:.4g} >= X_0 = {params.X0:.4g}: the excitation reaches the "
            "stick bound itself (eq. 21); eq. (19) does not apply, use 'saltation'"
        )
    if ratio > max_ratio:
        raise InputError(
            f"eq. (19) neglects a forced slip response of {ratio:.3g} times the slip "
            f"amplitude/belt speed (allowed {max_ratio}); lower u0, move eta away from 1, "
            "or use the full simulation (method 'saltation')"
        )
    return ratio


@njit(cache=True)
def _eq19_orbit(x0, u0, eta, tau0, n, taus, logs):
    """Iterate eq. (19) from a breakaway at tau0; taus[0..n], logs[0..n-1] = log|F'|."""
    lipschitz = 1.0 + u0 * eta
    taus[0] = tau0
    for j in range(n):
        tau = taus[j]
        x = x0 + u0 * math.cos(eta * tau)
        dx = -u0 * eta * math.sin(eta * tau)
        # slip A -> B of eq. (18): duration pi + 2 phi, tan phi = 1/X
        tau_b = tau + math.pi + 2.0 * math.atan(1.0 / x)
        # stick from B: breakaway at the first root u = s - tau_b > 0 of
        # g(u) = X_0 + U_0 cos(eta (tau_b + u)) + X_j - u  (> 0 while stuck). Working in
        # the local u keeps g free of the cancellation of large absolute times.
        u = 0.0
        g = x0 + u0 * math.cos(eta * tau_b) + x
        # |g'| <= 1 + U_0 eta: stepping by g / L never jumps over a root
        for _ in range(100000):
            if g <= 1e-13:
                break
            u += g / lipschitz
            g = x0 + u0 * math.cos(eta * (tau_b + u)) + x - u
        # polish with Newton (g is within round-off of its root here)
        for _ in range(3):
            dg = -u0 * eta * math.sin(eta * (tau_b + u)) - 1.0
            u -= g / dg
            g = x0 + u0 * math.cos(eta * (tau_b + u)) + x - u
        s = tau_b + u
        taus[j + 1] = s
        # implicit differentiation of g(s; tau) = 0
        dtau_b = 1.0 - 2.0 * dx / (1.0 + x * x)
        dg_dtau = dx + dtau_b
        dg_ds = -u0 * eta * math.sin(eta * s) - 1.0
        logs[j] = math.log(abs(dg_dtau / dg_ds))


def eq19_iterates(
    params: Eq19Parameters, tau0: float, n_iterations: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Breakaway times tau_j, amplitudes X_j and log|F'(tau_j)| of eq. (19).

    F' follows from implicit differentiation of eqs. (18)-(19) (exact for the map).
    """
    if n_iterations < 1:
        raise InputError(f"n_iterations = {n_iterations}: need at least one iteration")
    taus = np.empty(n_iterations + 1)
    logs = np.empty(n_iterations)
    _eq19_orbit(params.X0, params.U0, params.eta, float(tau0), n_iterations, taus, logs)
    xs = params.X0 + params.U0 * np.cos(params.eta * taus)
    return taus, xs, logs


def eq19_exponent(
    model: StickSlipModel,
    *,
    n_iterations: int,
    transient_iterations: int = 0,
    tau0: float = 0.0,
    max_ratio: float = EQ19_MAX_RATIO,
) -> MapExponent:
    """Lyapunov exponent of model A with law I from the paper's map, eq. (19).

    Refuses (InputError) where the map's assumptions fail (:func:`check_eq19`).
    """
    params = eq19_parameters(model)
    check_eq19(params, max_ratio)
    if transient_iterations > 0:
        taus, _, _ = eq19_iterates(params, tau0, transient_iterations)
        tau0 = float(taus[-1])
    taus, _, logs = eq19_iterates(params, tau0, n_iterations)
    if not np.all(np.isfinite(logs)):
        raise SimulationError("eq. (19): a non-transversal breakaway (F' undefined) was hit")
    return MapExponent(
        times=taus,
        log_slopes=logs,
        exponent=float(logs.sum() / (taus[-1] - taus[0])),
        method="eq. (19) map",
    )


__all__ = [
    "EQ19_MAX_RATIO",
    "Eq19Parameters",
    "MapExponent",
    "breakaway_return",
    "breakaway_state",
    "check_eq19",
    "eq19_exponent",
    "eq19_iterates",
    "eq19_parameters",
    "eq19_validity",
    "exact_map_exponent",
]
