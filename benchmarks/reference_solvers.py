"""Comparison methods for the simulator's work-precision diagram (benchmark-only code).

Three ways of integrating model A (Popp & Stelter 1990, eq. 9 with the sign of eqs. 1-2,
as in :mod:`chaosmeas.sim.models.paper`) that do *not* use the project's engine:

* :func:`rk4_event_bisection` -- classical fixed-step Runge-Kutta 4, the switching
  function tested at step ends and its root found by bisection on a shortened RK4 step
  (the textbook way of handling a discontinuous right-hand side);
* :func:`scipy_event_driven` -- ``scipy.integrate.solve_ivp`` restarted at every
  stick/slip transition, events located on the solver's dense output (terminal events);
* :func:`scipy_smoothed` -- the common shortcut of replacing sgn(v_r) in eq. (2) by
  (2/pi) arctan(eps v_r) or tanh(eps v_r): one smooth, stiff ODE for any scipy solver,
  with no events at all -- and a model error that no tolerance removes.

The model equations are written out here again from the paper (not taken from the
engine), so that agreement between the two is a real check. Model A in the shifted
coordinates x1 = x - x_s, x2 = dx1/dtau:

    slip:  x1' = x2,  x2' = -x1 - 2 zeta x2 + F_R(v_r) - F_R(-v0) + u0 cos(eta tau),
           F_R(v_r) = -mu(|v_r|) F_N sgn(v_r),  v_r = omega0 x2 - v0;
    stick: x2 = v0/omega0, held by the reaction lambda = x1 + 2 zeta x2 + F_R(-v0)
           - u0 cos(eta tau), which must satisfy |lambda| <= mu0 F_N (eq. 4).

Modes: -1 slip with v_r < 0, 0 stick, +1 slip with v_r > 0. Inside a slip mode mu is
evaluated on that branch, mu(s v_r), so a step that overshoots v_r = 0 sees a smooth field.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.integrate import BDF, DOP853, LSODA, RK45, Radau, solve_ivp

from chaosmeas.sim.models.friction import LawI
from chaosmeas.sim.models.paper import StickSlipModel

SMOOTH_SOLVERS = {"RK45": RK45, "DOP853": DOP853, "Radau": Radau, "BDF": BDF, "LSODA": LSODA}

# a start within this (relative) distance of belt speed is a start at belt speed
BELT_MATCH = 1e-12


@dataclass(frozen=True)
class ModelA:
    """Model A's numbers, read off a :class:`StickSlipModel` built by ``model_a``."""

    u0: float
    eta: float
    omega0: float
    v0: float
    load: float  # F_N / c
    zeta: float
    mu_params: np.ndarray  # mu0, mu1, lambda, alpha (law I: mu0, mu, 0, 0 with lam = 0)

    @classmethod
    def from_model(cls, model: StickSlipModel) -> ModelA:
        if model.name != "A" or not model.forced:
            raise ValueError("the reference solvers implement the forced model A only")
        law = model.friction
        if isinstance(law, LawI):
            # law I as law II with mu1 = mu and no velocity dependence
            params = np.array([law.mu0, law.mu, 0.0, 0.0])
        else:
            params = np.array([law.mu0, law.mu1, law.lam, law.alpha])
        return cls(
            u0=float(model.forcing[0]),
            eta=float(model.eta),
            omega0=float(model.velocity_scale),
            v0=float(model.v0),
            load=float(model.normal_load[0]),
            zeta=float(model.damping[0, 0]) / 2.0,
            mu_params=params,
        )

    @property
    def w_belt(self) -> float:
        return self.v0 / self.omega0

    @property
    def bound(self) -> float:
        return self.mu_params[0] * self.load

    @property
    def offset(self) -> float:
        """F_R(-v0) = +mu(v0) F_N: the friction of the sliding equilibrium."""
        return _mu(self.mu_params, abs(self.v0)) * self.load

    def packed(self) -> np.ndarray:
        """Parameters as one float array for the compiled RK4 kernel."""
        return np.array(
            [self.u0, self.eta, self.omega0, self.v0, self.load, self.zeta, self.offset,
             *self.mu_params],
        )  # fmt: skip

    def reaction(self, t: float, x1: float) -> float:
        """lambda of a stuck block at (t, x1)."""
        return x1 + 2.0 * self.zeta * self.w_belt + self.offset - self.u0 * math.cos(self.eta * t)

    def initial_mode(self, t: float, y: np.ndarray) -> tuple[int, np.ndarray]:
        """Mode of a start state (stick if at belt speed and the bound holds)."""
        y = np.array(y, dtype=float)
        w = self.w_belt
        if abs(y[1] - w) <= BELT_MATCH * max(1.0, abs(w)):
            y[1] = w
            lam = self.reaction(t, y[0])
            if abs(lam) <= self.bound * (1 + 1e-12):
                return 0, y
            return (-1 if lam > 0 else 1), y
        return (1 if y[1] > w else -1), y


@njit(cache=True)
def _mu(p, speed):
    """Law II mu on a slip branch, speed = s v_r (law I has lambda = alpha = 0, mu1 = mu)."""
    return (p[0] - p[1]) / (1.0 + p[2] * speed) + p[1] + p[3] * speed * speed


@njit(cache=True)
def _dmu(p, speed):
    d = 1.0 + p[2] * speed
    return -(p[0] - p[1]) * p[2] / (d * d) + 2.0 * p[3] * speed


# ---------------------------------------------------------------------------------------
# fixed-step RK4 with event bisection (compiled)
# packed parameters: 0 u0, 1 eta, 2 omega0, 3 v0, 4 load, 5 zeta, 6 offset, 7.. mu params


@njit(cache=True)
def _field(q, t, x1, x2, mode, out):
    w = q[3] / q[2]
    if mode == 0:
        out[0] = w
        out[1] = 0.0
        return
    v_r = q[2] * x2 - q[3]
    friction = -mode * q[4] * _mu(q[7:], mode * v_r)
    out[0] = x2
    out[1] = -x1 - 2.0 * q[5] * x2 + friction - q[6] + q[0] * math.cos(q[1] * t)


@njit(cache=True)
def _switching(q, t, x1, x2, mode):
    """> 0 while the mode is valid; a crossing to <= 0 is a transition."""
    w = q[3] / q[2]
    if mode == 0:
        lam = x1 + 2.0 * q[5] * w + q[6] - q[0] * math.cos(q[1] * t)
        return q[7] * q[4] - abs(lam)
    return mode * (x2 - w)


@njit(cache=True)
def _rk4_step(q, t, y, h, mode, out, k1, k2, k3, k4):
    _field(q, t, y[0], y[1], mode, k1)
    _field(q, t + 0.5 * h, y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1], mode, k2)
    _field(q, t + 0.5 * h, y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1], mode, k3)
    _field(q, t + h, y[0] + h * k3[0], y[1] + h * k3[1], mode, k4)
    for i in range(2):
        out[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


@njit(cache=True)
def _rk4_kernel(q, t0, y0, mode0, t_end, h, phase, n_sections, sec_y, ev_t, ev_from, ev_to):
    """Returns (number of section points, number of events); buffers filled in place."""
    w = q[3] / q[2]
    bound = q[7] * q[4]
    eta = q[1]
    y = y0.copy()
    y_new = np.empty(2)
    y_mid = np.empty(2)
    k1 = np.empty(2)
    k2 = np.empty(2)
    k3 = np.empty(2)
    k4 = np.empty(2)
    mode = mode0
    t = t0
    m = math.floor((eta * t0 - phase) / (2.0 * math.pi) + 1e-9) + 1
    n_sec = 0
    n_ev = 0
    while t < t_end and n_sec < n_sections:
        t_sec = (phase + 2.0 * math.pi * m) / eta
        step = min(h, t_sec - t, t_end - t)
        lands = step == t_sec - t
        _rk4_step(q, t, y, step, mode, y_new, k1, k2, k3, k4)
        g0 = _switching(q, t, y[0], y[1], mode)
        g1 = _switching(q, t + step, y_new[0], y_new[1], mode)
        if not (g0 > 0.0 and g1 <= 0.0):
            t = t_sec if lands else t + step
            y[0] = y_new[0]
            y[1] = y_new[1]
            if mode == 0:
                y[1] = w
            if lands:
                sec_y[n_sec, 0] = y[0]
                sec_y[n_sec, 1] = y[1]
                n_sec += 1
                m += 1
            continue
        # bisection on the length of a single RK4 step from t (the classical recipe)
        lo = 0.0
        hi = step
        for _ in range(200):
            if hi - lo <= 1e-15 * max(1.0, abs(t)):
                break
            mid = 0.5 * (lo + hi)
            _rk4_step(q, t, y, mid, mode, y_mid, k1, k2, k3, k4)
            if _switching(q, t + mid, y_mid[0], y_mid[1], mode) > 0.0:
                lo = mid
            else:
                hi = mid
        _rk4_step(q, t, y, hi, mode, y_new, k1, k2, k3, k4)
        t = t + hi
        y[0] = y_new[0]
        y[1] = y_new[1]
        before = mode
        if mode != 0:
            y[1] = w
            lam = y[0] + 2.0 * q[5] * w + q[6] - q[0] * math.cos(eta * t)
            if abs(lam) <= bound:
                mode = 0
            else:
                mode = -1 if lam > 0.0 else 1
        else:
            lam = y[0] + 2.0 * q[5] * w + q[6] - q[0] * math.cos(eta * t)
            mode = -1 if lam > 0.0 else 1
        if n_ev < ev_t.size:
            ev_t[n_ev] = t
            ev_from[n_ev] = before
            ev_to[n_ev] = mode
        n_ev += 1
    return n_sec, n_ev


@dataclass(frozen=True)
class Run:
    """What a comparison run produced: section points, transitions, cost."""

    section_y: np.ndarray
    event_t: np.ndarray
    event_from: np.ndarray
    event_to: np.ndarray
    n_rhs: int
    seconds: float
    finished: bool = True


def rk4_event_bisection(
    model: StickSlipModel, t0: float, y0, t_end: float, h: float, phase: float = 0.0
) -> Run:
    """Fixed-step RK4 with step ``h``; stroboscopic points at eta t = phase + 2 pi m > t0."""
    a = ModelA.from_model(model)
    mode, y = a.initial_mode(t0, y0)
    n_sections = int((t_end - t0) * a.eta / (2 * math.pi)) + 2
    sec_y = np.zeros((n_sections, 2))
    n_buf = 64 * n_sections + 64
    ev_t = np.zeros(n_buf)
    ev_from = np.zeros(n_buf, dtype=np.int64)
    ev_to = np.zeros(n_buf, dtype=np.int64)
    start = time.perf_counter()
    n_sec, n_ev = _rk4_kernel(
        a.packed(), float(t0), y, mode, float(t_end), float(h), float(phase), n_sections,
        sec_y, ev_t, ev_from, ev_to,
    )  # fmt: skip
    seconds = time.perf_counter() - start
    n_ev = min(n_ev, n_buf)
    steps = (t_end - t0) / h
    return Run(sec_y[:n_sec], ev_t[:n_ev], ev_from[:n_ev], ev_to[:n_ev], int(4 * steps), seconds)


# ---------------------------------------------------------------------------------------
# scipy solve_ivp, event-driven (one solve per mode phase)


class _Budget(Exception):
    """Raised from inside a right-hand side when a run exceeds its wall-clock budget."""


def scipy_event_driven(
    model: StickSlipModel,
    t0: float,
    y0,
    t_end: float,
    *,
    method: str = "DOP853",
    rtol: float = 1e-10,
    atol: float = 1e-12,
    phase: float = 0.0,
    budget_s: float = math.inf,
) -> Run:
    """solve_ivp restarted at each transition; terminal events on the dense output.

    The step is capped at 1/8 forcing period (as in the engine) because solve_ivp tests
    events only at step ends: a stick phase is a straight line for the solver, its steps
    would otherwise grow past the cos(eta t) in the reaction and miss a breakaway
    (two sign changes inside one step, scipy issue 9228).
    """
    a = ModelA.from_model(model)
    mode, y = a.initial_mode(t0, y0)
    w, bound, eta = a.w_belt, a.bound, a.eta
    q = a.packed()
    m0 = math.floor((eta * t0 - phase) / (2 * math.pi) + 1e-9) + 1
    m1 = math.floor((eta * t_end - phase) / (2 * math.pi) + 1e-9)
    sections = (phase + 2 * math.pi * np.arange(m0, m1 + 1)) / eta
    max_step = 2 * math.pi / eta / 8
    out = np.empty(2)
    calls = [0]
    deadline = time.perf_counter() + budget_s

    def field(current_mode):
        def rhs(t, state):
            calls[0] += 1
            if calls[0] % 1000 == 0 and time.perf_counter() > deadline:
                raise _Budget
            _field(q, t, state[0], state[1], current_mode, out)
            return out.copy()

        def event(t, state):
            return _switching(q, t, state[0], state[1], current_mode)

        event.terminal = True
        event.direction = -1
        return rhs, event

    points, ev_t, ev_from, ev_to = [], [], [], []
    t = float(t0)
    start = time.perf_counter()
    finished = True
    try:
        while t < t_end:
            rhs, event = field(mode)
            wanted = sections[(sections > t) & (sections <= t_end)]
            sol = solve_ivp(
                rhs, (t, t_end), y, method=method, t_eval=wanted, events=event,
                rtol=rtol, atol=atol, max_step=max_step,
            )  # fmt: skip
            if sol.status < 0:
                raise RuntimeError(f"solve_ivp failed: {sol.message}")
            # t_eval with no point in the span gives an empty list, not an array
            found = np.asarray(sol.y, dtype=float).reshape(2, -1)
            if found.shape[1]:
                points.append(found.T.copy())
            if sol.status == 0:
                break
            t = float(sol.t_events[0][0])
            y = np.array(sol.y_events[0][0], dtype=float)
            before = mode
            y[1] = w
            lam = a.reaction(t, y[0])
            if before != 0 and abs(lam) <= bound:
                mode = 0
            else:
                mode = -1 if lam > 0 else 1
            ev_t.append(t)
            ev_from.append(before)
            ev_to.append(mode)
    except _Budget:
        finished = False
    seconds = time.perf_counter() - start
    section_y = np.vstack(points) if points else np.empty((0, 2))
    if mode == 0 and section_y.size:
        section_y[:, 1] = np.where(np.abs(section_y[:, 1] - w) < 1e-9, w, section_y[:, 1])
    return Run(
        section_y, np.array(ev_t), np.array(ev_from), np.array(ev_to), calls[0], seconds, finished
    )


# ---------------------------------------------------------------------------------------
# smoothed friction: one smooth stiff ODE


def scipy_smoothed(
    model: StickSlipModel,
    t0: float,
    y0,
    t_end: float,
    *,
    eps: float,
    method: str = "Radau",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    smoothing: str = "arctan",
    phase: float = 0.0,
    budget_s: float = math.inf,
) -> Run:
    """Model A with sgn(v_r) -> (2/pi) arctan(eps v_r) (or tanh(eps v_r)), no events.

    mu is evaluated at |v_r| (its kink at 0 is multiplied by a factor that vanishes
    there). Stiff methods get the analytic Jacobian. Section points from t_eval.
    ``finished`` is False when the wall-clock budget ran out (then the points are partial).
    """
    a = ModelA.from_model(model)
    p, load, omega0, v0 = a.mu_params, a.load, a.omega0, a.v0
    u0, eta, zeta, offset = a.u0, a.eta, a.zeta, a.offset
    if smoothing == "arctan":

        def sgn(v):
            return (2 / math.pi) * math.atan(eps * v)

        def dsgn(v):
            return (2 / math.pi) * eps / (1 + (eps * v) ** 2)
    elif smoothing == "tanh":

        def sgn(v):
            return math.tanh(eps * v)

        def dsgn(v):
            return eps / math.cosh(min(eps * abs(v), 350.0)) ** 2
    else:
        raise ValueError(f"smoothing {smoothing!r}: choose 'arctan' or 'tanh'")

    calls = [0]
    deadline = time.perf_counter() + budget_s

    def rhs(t, state):
        calls[0] += 1
        if calls[0] % 1000 == 0 and time.perf_counter() > deadline:
            raise _Budget
        x1, x2 = state
        v_r = omega0 * x2 - v0
        friction = -_mu(p, abs(v_r)) * load * sgn(v_r)
        return np.array([x2, -x1 - 2 * zeta * x2 + friction - offset + u0 * math.cos(eta * t)])

    def jac(t, state):
        v_r = omega0 * state[1] - v0
        dfriction = -load * (
            _dmu(p, abs(v_r)) * math.copysign(1.0, v_r) * sgn(v_r) + _mu(p, abs(v_r)) * dsgn(v_r)
        )
        return np.array([[0.0, 1.0], [-1.0, -2 * zeta + omega0 * dfriction]])

    m0 = math.floor((eta * t0 - phase) / (2 * math.pi) + 1e-9) + 1
    m1 = math.floor((eta * t_end - phase) / (2 * math.pi) + 1e-9)
    sections = (phase + 2 * math.pi * np.arange(m0, m1 + 1)) / eta
    kwargs = {"jac": jac} if method in ("Radau", "BDF", "LSODA") else {}
    # stepped by hand (as solve_ivp does inside) so that a run stopped by its budget keeps
    # the section points it reached: the model-error floor is visible in a partial run too
    solver = SMOOTH_SOLVERS[method](
        rhs, t0, np.asarray(y0, dtype=float), t_end, rtol=rtol, atol=atol,
        max_step=2 * math.pi / eta / 8, **kwargs,
    )  # fmt: skip
    points = []
    next_index = 0
    start = time.perf_counter()
    finished = True
    try:
        while solver.status == "running":
            t_old = solver.t
            if solver.step() is not None or solver.status == "failed":
                finished = False
                break
            stop = np.searchsorted(sections, solver.t, side="right")
            if stop > next_index:
                dense = solver.dense_output()
                for t_sec in sections[next_index:stop]:
                    if t_sec > t_old or next_index == 0:
                        points.append(dense(t_sec))
                next_index = stop
    except _Budget:
        finished = False
    seconds = time.perf_counter() - start
    section_y = np.array(points).reshape(-1, 2)
    empty = np.empty(0)
    return Run(section_y, empty, empty.astype(int), empty.astype(int), calls[0], seconds, finished)
